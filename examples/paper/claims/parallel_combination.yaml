description: >
  Sec. II-B-1 (parallel combination, Lohmiller and Slotine): two systems on one state,
  contracting in the SAME metric M with rates lambda_1 and lambda_2; their combination
  alpha_1 f_1 + alpha_2 f_2 contracts in M at alpha_1 lambda_1 + alpha_2 lambda_2.
  Instance: M = [[2, 1], [1, 1]], f_1 = J_1 x with J_1 = [[0, 1], [-2, -2]] (a damped
  oscillator, lambda_1 = 1 in M) and f_2 = J_2 x with J_2 = [[1, 3], [-6, -5]]
  (lambda_2 = 2 in M): each J_i = -lambda_i I + M^-1 K_i with K_i skew, so
  M J_i + J_i^T M = -2 lambda_i M exactly (SymPy in tests/test_paper_claims.py, which
  also verifies each part alone with this spec at a1, a2 = 1, 0 and 0, 1). Weights
  alpha = (0.4, 0.6): claimed rate 0.4*1 + 0.6*2 = 1.6 as the paper states it. J and M
  are constant, so the claim is decided exactly.
system:
  states: [x, y]
  parameters: {a1: 0.4, a2: 0.6}
  dynamics:
    x: "a1*(y) + a2*(x + 3*y)"
    y: "a1*(-2*x - 2*y) + a2*(-6*x - 5*y)"
region:
  box: {x: [-1, 1], y: [-1, 1]}
property: contraction
metric: [[2, 1], [1, 1]]
rate: 1.6
