description: >
  Remark 3 corrected: with m_thth > (gamma^2 - r^2)^2 tau^2 (here + 1) the metric is
  positive definite, and the transverse rate on r >= eps is 2 eps^2 (the infimum of
  2 r^2, attained at r = eps = 0.5). Intervals prove every rate below it; the claim here
  is 0.49 (2 eps^2 itself is the exact infimum, which a strict interval test approaches
  but cannot reach; the algebra is checked by SymPy in tests/test_paper_claims.py).
system:
  states: [r, theta]
  parameters: {gamma: 1.0, tau: 1.0}
  dynamics: {r: "r*(gamma**2 - r**2)", theta: "1/tau"}
region:
  box: {r: [0.5, 2.0], theta: [0, 6.283185307179586]}
  periodic: [theta]
property: transverse_contraction
metric: [["1/r**2", "-tau*(gamma**2 - r**2)/r"], ["-tau*(gamma**2 - r**2)/r", "(gamma**2 - r**2)**2*tau**2 + 1"]]
rate: 0.49
