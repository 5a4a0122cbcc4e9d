description: >
  The discrete canonical system tau ds/dt = -alpha_s s contracts with metric 1
  at rate alpha_s/tau on [0, 1] (alpha_s = 1, tau = 1): claimed rate 1.
system:
  states: [s]
  parameters: {alpha_s: 1.0, tau: 1.0}
  dynamics:
    s: "-alpha_s*s/tau"
region:
  box:
    s: [0.0, 1.0]
property: contraction
metric: [[1]]
rate: 1.0
