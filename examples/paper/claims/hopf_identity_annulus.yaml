description: >
  The oscillator certificate that compositions use: the Andronov-Hopf
  oscillator is transversely contracting in the Cartesian identity metric,
  which is diag(1, r**2) in polar coordinates, on the annulus 0.8 <= r <= 1.5
  around its limit cycle (gamma = 1, tau = 1). No rate is claimed: the
  verifier reports the tightest one this metric proves.
system:
  states: [r, theta]
  parameters: {gamma: 1.0, tau: 1.0}
  dynamics:
    r: "r*(gamma**2 - r**2)"
    theta: "1/tau"
region:
  box:
    r: [0.8, 1.5]
    theta: [0, 6.283185307179586]
  periodic: [theta]
property: transverse_contraction
metric: [[1, 0], [0, "r**2"]]
