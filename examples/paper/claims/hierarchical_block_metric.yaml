description: >
  Sec. II-B-2 with the metric of the hierarchical proof (Lohmiller and Slotine; cdmp's
  contraction.compose.hierarchical_combination): block-diagonal diag(M1, c M2), here
  diag(1, c) with c = 0.04 on the system of hierarchical_as_stated.yaml (l1 = l2 = 1,
  k = 1), at the stated rate min(l1, l2) = 1. Refuted: with this metric
  M J + J^T M + 2 lambda M >= 0 fails unless 4 (l1 - lambda)(l2 - lambda) >= c k^2, so
  the best rate is 1 - sqrt(c) k / 2 = 0.9 (SymPy in tests/test_paper_claims.py), which
  is below 1 for every c > 0.
system:
  states: [x1, x2]
  parameters: {l1: 1.0, l2: 1.0, k: 1.0, c: 0.04}
  dynamics:
    x1: "-l1*x1"
    x2: "-l2*x2 + k*x1"
region:
  box: {x1: [-1, 1], x2: [-1, 1]}
property: contraction
metric: [[1, 0], [0, c]]
rate: 1.0
