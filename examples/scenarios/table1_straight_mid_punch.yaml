# The paper's use case (§V.B, Table 1): a sensed straight punch edited into the straight mid punch, slow
# (510 frames, as in Table 1). The target's position is fixed and the right hand is made to
# reach it; the paper's user needed several iterations and minutes per variation, this is one run.
#
#   motionsphere scenario run examples/scenarios/table1_straight_mid_punch.yaml \
#       --data-root ../shared/data/openia-unit-motions -o straight_mid_punch.bvh
format: motionsphere-scenario
version: 1
scenario: straight mid punch (slow)
description: >
  RSL_UM04 (long-range right straight punch: guard, punch, hold, back to guard) is brought inside
  the joint limits; at the hit the right hand reaches the target sphere (the change spread over
  the frames around it, stopping at the sphere), and the whole motion is resampled to 510
  frames at 60 Hz.
humanoid: {variant: male, height: 1.75}
motion: right-arm/RSL_UM04.txt
props:
  - {kind: sphere, id: target, center: [0.90, 0.40, 1.38], radius: 0.05}
steps:
  - project_limits: {}
  - reach: {effector: r_hand, target: target, frame: hit, window: [hit - 20, hit + 30]}
  - resample: {num_frames: 510}        # Table 1: slow
outputs:
  - table1_straight_mid_punch.bvh
  - table1_straight_mid_punch.json
checks:
  touch:
    - {effector: r_hand, target: target}
