description: >
  Remark 2 read inclusively ("if either of f1 or f2 is transverse contracting, the
  overall system is"): both parts transverse contracting. Counterexample: an
  Andronov-Hopf oscillator (radius as v = 1/r^2, angle theta1) drives a second one with
  zero coupling (a hierarchy with F12 = 0, which is bounded). The relative phase
  theta1 - theta2 is conserved (d/dt = 0, SymPy in tests/test_paper_claims.py), so two
  solutions on the torus v1 = v2 = 1 that differ in it never converge, not even up to
  a time shift, and no metric makes the whole transverse contracting: the displacement
  (0, 1, 0, -1) is orthogonal to f there and neutral. Claimed here with metric I at a
  rate 0.1 (the paper names none; any positive rate fails): refuted at a point on the
  torus, where the rate is 0. The budget is small because no proof can succeed; the
  refutation is proven with intervals at the worst sample.
system:
  states: [v1, theta1, v2, theta2]
  parameters: {gamma: 1.0, tau: 1.0}
  dynamics:
    v1: "2 - 2*gamma**2*v1"
    theta1: "1/tau"
    v2: "2 - 2*gamma**2*v2"
    theta2: "1/tau"
region:
  box: {v1: [0.5, 2.0], theta1: [0, 6.283185307179586], v2: [0.5, 2.0], theta2: [0, 6.283185307179586]}
  periodic: [theta1, theta2]
property: transverse_contraction
metric: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
rate: 0.1
options: {budget: 64}
