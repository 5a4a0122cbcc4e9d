# An orientation plan (issue #16): a 40-degree tilt (discrete) with a wrist oscillation
# (rhythmic, 25 and 8 degrees) added on top in parallel, in the chart at the tilt's goal.
# The wrist primitive oscillates about its own mean orientation; `rotation` turns that
# mean onto the tilt's goal (a left rotation of the whole wrist movement), so both leaves
# share one chart and the sum is exact (no re-learning).
#
#   cdmp verify examples/pose/tilt_and_wrist.yaml --json
dmp: {alpha_z: 48, beta_z: 12, n_basis: 30}
primitives:
  tilt:  {kind: orientation, demo: ../demos/pose_tilt.csv}
  wrist: {kind: orientation, motion: rhythmic, demo: ../demos/wrist_period.csv}
plan:
  parallel:
    - {primitive: tilt, weight: 1.0}
    - {primitive: wrist, weight: 0.5,
       rotation: [0.0356782380531, 0.967910604248, 0.0433073934309, 0.244950189197]}
rollout: {dt: 0.002, t_end: 8.0}
