description: >
  Remark 2, the case cdmp uses (a rhythmic DMP): the driver is the Andronov-Hopf
  oscillator (transverse contracting), its radius written as v = 1/r^2 (v' = 2 - 2 gamma^2
  v, as in hopf_inverse_square_radius.yaml) and its angle theta' = 1/tau; it drives a
  contracting system y' = -y + cos(theta) (rate 1 for each fixed theta). The whole is
  transverse contracting in the paper's sense (one time-invariant metric, displacements
  M-orthogonal to f): with M = diag(1, m, 1), m = 1e4, the orthogonality condition
  forces the phase part of a displacement to be small (of order |f|/m), so the coupling
  sin(theta) reaches it only weakly and the rate approaches the slower part's 1.
  The paper names no rate: none is claimed, the verifier reports the tightest. Region:
  r in [1/sqrt(2), sqrt(2)] (v in [0.5, 2]), y in [-1, 1], both forward invariant.
system:
  states: [v, theta, y]
  parameters: {gamma: 1.0, tau: 1.0, m: 10000}
  dynamics:
    v: "2 - 2*gamma**2*v"
    theta: "1/tau"
    y: "-y + cos(theta)"
region:
  box: {v: [0.5, 2], theta: [0, 6.283185307179586], y: [-1, 1]}
  periodic: [theta]
property: transverse_contraction
metric: [[1, 0, 0], [0, m, 0], [0, 0, 1]]
