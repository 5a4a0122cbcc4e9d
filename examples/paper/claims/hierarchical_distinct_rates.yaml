description: >
  Sec. II-B-2 where the statement holds as written: with distinct rates (l1 = 1,
  l2 = 2, coupling k = 1) the Jacobian [[-l1, 0], [k, -l2]] is diagonalizable, and the
  metric of its eigenvectors, M = T^-T T^-1 with T = [[1, 0], [k/(l2 - l1), 1]], here
  [[1 + (k/(l2 - l1))^2, -k/(l2 - l1)], [-k/(l2 - l1), 1]], proves the slowest rate min(l1, l2) = 1 itself (SymPy in
  tests/test_paper_claims.py). No block-diagonal metric does (it needs
  4 (l1 - lambda)(l2 - lambda) >= c k^2 > 0), so cdmp's hierarchical_combination, which
  builds one, claims less (rate_fraction * min).
system:
  states: [x1, x2]
  parameters: {l1: 1.0, l2: 2.0, k: 1.0}
  dynamics:
    x1: "-l1*x1"
    x2: "-l2*x2 + k*x1"
region:
  box: {x1: [-1, 1], x2: [-1, 1]}
property: contraction
metric: [["1 + (k/(l2 - l1))**2", "-k/(l2 - l1)"], ["-k/(l2 - l1)", 1]]
rate: 1.0
