description: >
  The oscillator certificate that compositions use (docs/certify.md, "Oscillators"),
  in the radius coordinate v = 1/r**2: from dr/dt = r (gamma**2 - r**2),
  dv/dt = -2 r**-3 dr/dt = 2 - 2 gamma**2 v, linear, so with metric 1 on v the radius
  contracts at 2 gamma**2 = 2 exactly, on any annulus around the cycle; here
  0.3 <= r <= 1.5 (v from 1/2.25 to 1/0.09), where metric 1 on r proves nothing
  (3 r_in**2 - gamma**2 < 0). No radial metric does better: at r = gamma the flow
  vanishes, so every metric's rate there is -(d/dr of the flow) = 2 gamma**2.
system:
  states: [v]
  parameters: {gamma: 1.0}
  dynamics:
    v: "2 - 2*gamma**2*v"
region:
  box:
    v: [0.4444444444444444, 11.111111111111112]
property: contraction
metric: [[1]]
rate: 2
