# A pose plan from the library's pose primitives: approach the surface tilting the pad,
# then polish there (circles of 4 cm, the pad rocking by 5 degrees). The plan's chart is
# centred at the polishing orientation, which is the approach's goal.
primitives:
  tool:   {kind: pose, learned: ../primitives/tool.json}
  polish: {kind: pose, learned: ../primitives/polish.json}
plan:
  sequence:
    - {primitive: tool, window: [0.0, 0.0, 3.0, 3.5]}
    - {primitive: polish, t_offset: 3.0, window: [3.0, 3.5, .inf, .inf]}
rollout: {dt: 0.002, t_end: 9.0}
