description: >
  Remark 4: "A transformation system itself is a (globally) contracting system."
  Eq. DMP_transformation_system with the paper's alpha_z = 100, beta_z = 25, tau = 1,
  one dimension: tau y' = z, tau z' = alpha_z (beta_z (g - y) - z) + S F. The goal g
  and the forcing input S F enter the Jacobian not at all (here g = 1 and S F = 500,
  constants: the Jacobian, and so the proof, is the same for every input signal
  F(s(t))), and the Jacobian is constant, so a constant metric proven on this box holds
  everywhere: globally. The paper names no rate: none is claimed, the verifier reports
  the best it proves (the supremum is the eigenvalue rate alpha_z/(2 tau) = 50, never
  attained: transformation_eigenvalue_rate.yaml).
system:
  states: [y, z]
  parameters: {alpha_z: 100.0, beta_z: 25.0, tau: 1.0, g: 1.0, SF: 500.0}
  dynamics:
    y: "z/tau"
    z: "(alpha_z*(beta_z*(g - y) - z) + SF)/tau"
region:
  box: {y: [-1, 1], z: [-1, 1]}
property: contraction
