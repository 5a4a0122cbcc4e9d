description: >
  The same transformation system with the rate compositions use by default:
  the best constant metric with cond(M) <= 1e4 (docs/certify.md). Claim: rate
  37, which that metric reaches.
system:
  states: [y, z]
  parameters: {alpha_z: 100.0, beta_z: 25.0, tau: 1.0}
  dynamics:
    y: "z/tau"
    z: "(-alpha_z*beta_z*y - alpha_z*z)/tau"
region:
  box:
    y: [-1, 1]
    z: [-1, 1]
property: contraction
rate: 37.0
options: {cond_bound: 10000}
