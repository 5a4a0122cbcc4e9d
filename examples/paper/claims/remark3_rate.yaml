description: >
  Remark 3's stated rate with its metric made positive definite (m_thth =
  (gamma^2 - r^2)^2 tau^2 + 1, the corrected condition): transverse rate 4 eps^2 = 1 on
  0.5 <= r <= 2. Refuted at r = eps: for dx = (1, 0), which satisfies dx^T M f = 0,
  dx^T (Mdot + J^T M + M J) dx = -4 while dx^T M dx = 1/r^2, so the rate is 2 r^2 and
  its infimum 2 eps^2 = 0.5, half the stated 4 eps^2 (tests/test_paper_claims.py checks
  the algebra with SymPy).
system:
  states: [r, theta]
  parameters: {gamma: 1.0, tau: 1.0}
  dynamics: {r: "r*(gamma**2 - r**2)", theta: "1/tau"}
region:
  box: {r: [0.5, 2.0], theta: [0, 6.283185307179586]}
  periodic: [theta]
property: transverse_contraction
metric: [["1/r**2", "-tau*(gamma**2 - r**2)/r"], ["-tau*(gamma**2 - r**2)/r", "(gamma**2 - r**2)**2*tau**2 + 1"]]
rate: 1.0
