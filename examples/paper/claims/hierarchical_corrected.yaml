description: >
  Sec. II-B-2 corrected (the reading cdmp takes): for every rate lambda below
  min(l1, l2) there is a block weight c, 4 (l1 - lambda)(l2 - lambda) >= c k^2 (driver
  weight 1, driven weight c), with which diag(1, c) proves lambda; without coupling the
  minimum itself. cdmp's hierarchical_combination proves rate_fraction * min(l1, l2)
  (9/10 by default) this way. Here l1 = l2 = 1, k = 1, lambda = 0.9, so c = 0.04: the
  claimed rate 0.9 = 9/10 min(l1, l2), decided exactly (J and M constant).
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
rate: 0.9
