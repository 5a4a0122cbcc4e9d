# A pose plan (issue #16): the tool approaches the surface, tilting its pad by 40 degrees
# (a discrete pose primitive), then polishes there: it circles 4 cm around the goal while
# the pad rocks by 5 degrees (a rhythmic pose primitive). One chart for the whole plan,
# centred at the polishing orientation (the last leaf's centre, which is the approach's
# goal: no leaf is re-learned).
#
#   cdmp verify examples/pose/approach_and_polish.yaml
#   cdmp rollout examples/pose/approach_and_polish.yaml -o /tmp/polish.csv --plot /tmp/polish.png
dmp: {alpha_z: 48, beta_z: 12, n_basis: 30}
primitives:
  approach: {kind: pose, demo: ../demos/pose_tilt.csv}
  polish:   {kind: pose, motion: rhythmic, demo: ../demos/pose_polish.csv}
plan:
  sequence:
    - {primitive: approach, t_offset: 0.0, window: [0.0, 0.0, 3.0, 3.5]}
    - {primitive: polish, t_offset: 3.0, window: [3.0, 3.5, .inf, .inf]}
rollout: {dt: 0.002, t_end: 9.0}
