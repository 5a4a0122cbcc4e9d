description: >
  Remark 4: a discrete DMP is a hierarchical combination of contracting systems (the
  canonical system drives the transformation system through the forcing term), hence
  contracting. The whole system as one general system, so that no combination theorem
  is used: y, z as in remark4_transformation_system.yaml, the canonical system
  tau s' = -alpha_s s (alpha_s = 1), and the paper's forcing term
  F_d(s) = s sum_i w_i psi_i(s) / sum_i psi_i(s), psi_i = exp(-h_i (s - c_i)^2), with a
  small basis N = 3 (c_i = exp(-alpha_s (i-1)/(N-1)), h_i = 1/(c_{i+1} - c_i)^2,
  h_N = h_{N-1}) and weights w = (200, -300, 100). The paper names no rate: none is
  claimed, the verifier reports the best it proves (at most the canonical system's
  alpha_s/tau = 1). The Jacobian depends on s only, so the proof holds for every (y, z);
  s in [0, 1] is forward invariant.
system:
  states: [y, z, s]
  parameters: {alpha_z: 100.0, beta_z: 25.0, alpha_s: 1.0, tau: 1.0, g: 1.0,
               w1: 200.0, w2: -300.0, w3: 100.0,
               c1: 1.0, c2: 0.6065306597126334, c3: 0.36787944117144233,
               h1: 6.459192171569562, h2: 17.557904706502462, h3: 17.557904706502462}
  dynamics:
    y: "z/tau"
    z: "(alpha_z*(beta_z*(g - y) - z) + s*(w1*exp(-h1*(s - c1)**2) + w2*exp(-h2*(s - c2)**2) + w3*exp(-h3*(s - c3)**2))/(exp(-h1*(s - c1)**2) + exp(-h2*(s - c2)**2) + exp(-h3*(s - c3)**2)))/tau"
    s: "-alpha_s*s/tau"
region:
  box: {y: [-2, 2], z: [-2, 2], s: [0, 1]}
property: contraction
