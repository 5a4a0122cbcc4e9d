description: >
  Remark 2 with only the driven part transverse contracting (the case cdmp never needs
  and its hierarchical_combination refuses): the contracting driver x1' = -x1 drives an
  Andronov-Hopf oscillator through its angular speed, theta' = 1/tau + x1 (radius as
  v = 1/r^2, v' = 2 - 2 gamma^2 v; for each fixed x1 a transverse contracting
  oscillator). Not a counterexample: the whole is transverse contracting. In the
  coordinates (x1, v, phi = theta + x1) the angle phi' = 1/tau is a clock and x1, v
  contract, so the metric I there, M = T^T T with T = [[1, 0, 0], [0, 1, 0], [1, 0, 1]],
  i.e. [[2, 0, 1], [0, 1, 0], [1, 0, 1]], is a transverse metric in (x1, v, theta). The
  paper names no rate: none is claimed, the verifier reports the tightest (below the
  driver's 1; away from the cycle the orthogonality condition mixes in the phase). Region
  |x1| <= 0.1, r in [0.894, 1.118] (v in [0.8, 1.25]), forward invariant. Slow to prove
  (about 80 s on one core): its test is marked slow.
system:
  states: [x1, v, theta]
  parameters: {gamma: 1.0, tau: 1.0}
  dynamics:
    x1: "-x1"
    v: "2 - 2*gamma**2*v"
    theta: "1/tau + x1"
region:
  box: {x1: [-0.1, 0.1], v: [0.8, 1.25], theta: [0, 6.283185307179586]}
  periodic: [theta]
property: transverse_contraction
metric: [[2, 0, 1], [0, 1, 0], [1, 0, 1]]
