description: >
  The transformation system tau dy = z, tau dz = -alpha_z beta_z y - alpha_z z
  with beta_z = alpha_z/4 is critically damped: its double eigenvalue is
  -alpha_z/(2 tau) = -50. Claim: it contracts at that rate. A Jordan block is
  contracting at any rate below -Re(eigenvalue) with a constant metric whose
  condition number grows without bound as the rate approaches it, but never at
  the rate itself.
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
rate: 50.0
