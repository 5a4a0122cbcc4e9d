description: >
  Claim from DESIGN.md's general-system example (the project's summary of the
  paper's Andronov-Hopf result): in polar coordinates the metric
  diag(1/r**2, 1) proves transverse contraction at rate 0.4 on r in [0.5, 2].
  By hand: the generalized Jacobian is diag(-2 r**2, 0) and the transverse
  rate is 2 r**2 / (1 + (1 - r**2)**2), whose minimum 0.32 is at r = 0.5, so
  0.4 fails there.
system:
  states: [r, theta]
  parameters: {gamma: 1.0, tau: 1.0}
  dynamics:
    r: "r*(gamma**2 - r**2)"
    theta: "1/tau"
region:
  box:
    r: [0.5, 2.0]
    theta: [0, 6.283185307179586]
  periodic: [theta]
property: transverse_contraction
metric: [["1/r**2", 0], [0, 1]]
rate: 0.4
