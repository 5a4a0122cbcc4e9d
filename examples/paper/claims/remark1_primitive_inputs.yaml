description: >
  Remark 1 (Sec. II-B-1): x' = f(x, t) + B(x, t) p_i(x, t) contracts in one metric M at
  rate lambda_i for each primitive input p_i; with alpha_i(t) >= 0, sum alpha_i = 1,
  x' = f + sum_i B (alpha_i p_i) contracts in M at sum_i alpha_i lambda_i. Instance:
  M = [[2, 1], [1, 1]], B = I, f = -x + (sin t, cos t) (a 2 pi-periodic input; rate 1 in
  any metric), p_1 = M^-1 K x = (x + y, -2 x - y) with K = [[0, 1], [-1, 0]] (skew in M:
  lambda_1 = 1), p_2 = -x + 2 M^-1 K x (lambda_2 = 2), p_3 = -2 x + (1, 0) (lambda_3 = 3);
  alpha = (0.5, 0.3, 0.2): claimed rate 0.5*1 + 0.3*2 + 0.2*3 = 1.7, as the paper states
  it (each part alone is verified by tests/test_paper_claims.py with this spec). J and M
  are constant, so the claim is decided exactly; t covers one period of the input. The
  remark's second claim (a T-periodic input gives a unique T-periodic solution) is a
  consequence of contraction, not a contraction condition: the verifier cannot state
  it; the test rolls out and checks |x(t + 2 pi) - x(t)|_M <= e^(-1.7 t) |x(2 pi) - x(0)|_M.
system:
  states: [x, y]
  parameters: {a1: 0.5, a2: 0.3, a3: 0.2}
  dynamics:
    x: "-x + sin(t) + a1*(x + y) + a2*(-x + 2*x + 2*y) + a3*(-2*x + 1)"
    y: "-y + cos(t) + a1*(-2*x - y) + a2*(-y - 4*x - 2*y) + a3*(-2*y)"
region:
  box: {x: [-1, 1], y: [-1, 1]}
  time: [0, 6.283185307179586]
property: contraction
metric: [[2, 1], [1, 1]]
rate: 1.7
