description: >
  Sec. II-B-2 (hierarchical combination) as stated: "The contraction rate of the overall
  system is the slowest of the individual contraction rates." Instance: the driver
  x1' = -l1 x1 (rate l1 = 1) drives x2' = -l2 x2 + k x1 (rate l2 = 1 for each fixed x1),
  coupling k = 1 (bounded, as the statement asks). Claimed rate min(l1, l2) = 1, with
  any metric (the paper names none). Not provable: the Jacobian [[-1, 0], [1, -1]] is a
  Jordan block, exp(J t) = e^-t [[1, 0], [k t, 1]], so e^t |dx(t)| grows like k t and no
  metric with bounds a I <= M <= b I gives rate 1 (SymPy in tests/test_paper_claims.py).
  The verifier refutes only a given metric; without one it reports the best rate it
  proves (below 1, cond(M) growing as it approaches 1). The hierarchical proof's own
  metric is refuted in hierarchical_block_metric.yaml; the corrected statement (any
  rate below the minimum) is hierarchical_corrected.yaml; with distinct rates the
  minimum is attained (hierarchical_distinct_rates.yaml).
system:
  states: [x1, x2]
  parameters: {l1: 1.0, l2: 1.0, k: 1.0}
  dynamics:
    x1: "-l1*x1"
    x2: "-l2*x2 + k*x1"
region:
  box: {x1: [-1, 1], x2: [-1, 1]}
property: contraction
rate: 1.0
