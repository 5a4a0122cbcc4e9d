description: >
  Remark 3 (Sec. III-A-2) as stated: for the Andronov-Hopf oscillator in polar
  coordinates, M = [[1/r^2, -tau (gamma^2 - r^2)/r], [-tau (gamma^2 - r^2)/r, m_thth]]
  with m_thth > (gamma^2 - r^2) tau^2 is a symmetric positive definite transverse
  contraction metric on r >= eps, with rate 4 eps^2. Here eps = 0.5 (rate 1), r up to 2,
  and m_thth = (gamma^2 - r^2) tau^2 + 1, which meets the stated condition. Refuted: the
  condition does not make M positive definite (det M > 0 needs m_thth > (gamma^2 - r^2)^2
  tau^2; at r = 2, m_thth = -2). See remark3_rate.yaml and remark3_corrected.yaml.
system:
  states: [r, theta]
  parameters: {gamma: 1.0, tau: 1.0}
  dynamics: {r: "r*(gamma**2 - r**2)", theta: "1/tau"}
region:
  box: {r: [0.5, 2.0], theta: [0, 6.283185307179586]}
  periodic: [theta]
property: transverse_contraction
metric: [["1/r**2", "-tau*(gamma**2 - r**2)/r"], ["-tau*(gamma**2 - r**2)/r", "(gamma**2 - r**2)*tau**2 + 1"]]
rate: 1.0
