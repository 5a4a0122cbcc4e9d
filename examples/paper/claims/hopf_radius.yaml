description: >
  The oscillator certificate that compositions used up to certificate version 2
  (docs/certify.md, "Oscillators"; version 3 uses hopf_inverse_square_radius.yaml):
  in polar coordinates the angle of the Andronov-Hopf oscillator is a clock
  (dtheta/dt = 1/tau depends on no state), so the direction transverse to its limit
  cycle is the radius, which contracts with metric 1 at 3 r_in**2 - gamma**2 = 0.92
  on the annulus 0.8 <= r <= 1.5 (gamma = 1), exactly (dmp.structure.hopf_radial_rate).
  No rate is claimed: 0.92 is the infimum over the annulus, attained at its edge
  r = 0.8, which interval arithmetic approaches but never reaches; the verifier
  reports the tightest rate it proves.
system:
  states: [r]
  parameters: {gamma: 1.0}
  dynamics:
    r: "r*(gamma**2 - r**2)"
region:
  box:
    r: [0.8, 1.5]
property: contraction
metric: [[1]]
