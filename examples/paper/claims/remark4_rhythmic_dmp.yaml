description: >
  Remark 4: a rhythmic DMP is a hierarchical combination of a contracting system (the
  transformation system) and a transverse contracting one (the Andronov-Hopf
  oscillator), hence transverse contracting. Stated the way cdmp certifies it
  (docs/certify.md, "Oscillators"): in polar coordinates the angle is a clock,
  theta = t/tau, the forcing term reads only the angle, and the radius is v = 1/r^2
  (v' = 2 - 2 gamma^2 v), so the whole is a time-varying system in (v, y, z) and the
  claim is its contraction: any two solutions with the same oscillator angle converge.
  The paper's forcing term F_r(theta) = sum_i w_i psi_i / sum_i psi_i,
  psi_i = exp(h (cos(theta - c_i) - 1)), with N = 3, c_i = 2 pi (i-1)/N, h = 2.5 N,
  w = (300, -200, 100), tau = 1 (period 2 pi); t covers one period (the system is
  2 pi tau-periodic in t). The paper names no rate: none is claimed; the verifier reports
  the best it proves (at most min(2 gamma^2, the transformation system's)). The literal
  form, transverse contraction of (r, theta, y, z) with one time-invariant metric, is
  not shipped: the verifier's search of constant transverse metrics did not prove it.
system:
  states: [v, y, z]
  parameters: {alpha_z: 100.0, beta_z: 25.0, tau: 1.0, gamma: 1.0, g: 0.0,
               w1: 300.0, w2: -200.0, w3: 100.0, h: 7.5,
               c1: 0.0, c2: 2.0943951023931953, c3: 4.1887902047863905}
  dynamics:
    v: "2 - 2*gamma**2*v"
    y: "z/tau"
    z: "(alpha_z*(beta_z*(g - y) - z) + (w1*exp(h*(cos(t/tau - c1) - 1)) + w2*exp(h*(cos(t/tau - c2) - 1)) + w3*exp(h*(cos(t/tau - c3) - 1)))/(exp(h*(cos(t/tau - c1) - 1)) + exp(h*(cos(t/tau - c2) - 1)) + exp(h*(cos(t/tau - c3) - 1))))/tau"
region:
  box: {v: [0.4444444444444444, 1.5625], y: [-2, 2], z: [-2, 2]}
  time: [0, 6.283185307179586]
property: contraction
