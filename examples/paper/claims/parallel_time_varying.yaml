description: >
  Sec. II-B-1 with time-varying weights alpha_i(t) > 0: the parts of
  parallel_combination.yaml (lambda_1 = 1, lambda_2 = 2 in M = [[2, 1], [1, 1]]) with
  alpha_1(t) = 1/2 + sin(t)/4, alpha_2(t) = 1/2 - sin(t)/4. The paper's rate is
  alpha_1(t) lambda_1 + alpha_2(t) lambda_2 = 3/2 - sin(t)/4, a function of t; a spec's
  rate is one number, so the claim that can be stated is its infimum over t, 5/4 at
  t = pi/2, uniformly on one period t in [0, 2 pi] (the weights are 2 pi-periodic, so
  that period is every t >= 0; the verifier proves the interval it is given). The
  infimum is attained, so a strict interval test approaches it from below and never
  reaches it: the claim is 1.23, the exact 1.25 is the sampled minimum.
system:
  states: [x, y]
  dynamics:
    x: "(1/2 + sin(t)/4)*(y) + (1/2 - sin(t)/4)*(x + 3*y)"
    y: "(1/2 + sin(t)/4)*(-2*x - 2*y) + (1/2 - sin(t)/4)*(-6*x - 5*y)"
region:
  box: {x: [-1, 1], y: [-1, 1]}
  time: [0, 6.283185307179586]
property: contraction
metric: [[2, 1], [1, 1]]
rate: 1.23
