# The paper's use case (§V.B, Table 1): a sensed straight punch edited into the lower straight punch, fast
# (190 frames, as in Table 1). The target's position is fixed and the right hand is made to
# reach it; the paper's user needed several iterations and minutes per variation, this is one run.
#
#   motionsphere scenario run examples/scenarios/table1_lower_straight_punch.yaml \
#       --data-root ../shared/data/openia-unit-motions -o lower_straight_punch.bvh
format: motionsphere-scenario
version: 1
scenario: lower straight punch (fast)
description: >
  RSL_UM04 (long-range right straight punch: guard, punch, hold, back to guard) is brought inside
  the joint limits; at the hit the right hand reaches the target sphere (the change spread over
  the frames around it, stopping at the sphere), and the whole motion is resampled to 190
  frames at 60 Hz.
humanoid: {variant: male, height: 1.75}
motion: right-arm/RSL_UM04.txt
props:
  - {kind: sphere, id: target, center: [0.84, 0.38, 1.20], radius: 0.05}
steps:
  - project_limits: {}
  - reach: {effector: r_hand, target: target, frame: hit, window: [hit - 20, hit + 30]}
  - resample: {num_frames: 190}        # Table 1: fast
outputs:
  - table1_lower_straight_punch.bvh
  - table1_lower_straight_punch.json
checks:
  touch:
    - {effector: r_hand, target: target}
