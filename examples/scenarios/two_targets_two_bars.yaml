# The paper's scenario (c), Fig. 6(c): two targets, a vertical and a horizontal bar. The right arm
# reaches its target without crossing the bars; its motion is then mirrored onto the left arm,
# which reaches the other target.
#
#   motionsphere scenario run examples/scenarios/two_targets_two_bars.yaml \
#       --data-root ../shared/data/openia-unit-motions -o two_bars.bvh
format: motionsphere-scenario
version: 1
scenario: two targets and two bars
description: >
  RSS_UM03 (short straight punch with the right arm) is brought inside the joint limits and cut at
  the hit; the right hand reaches the blue target under a horizontal bar and beside a vertical
  one. The right arm's motion is then copied, mirrored, onto the left arm, and the left hand
  reaches the green target.
humanoid: {variant: male, height: 1.75}
motion: right-arm/RSS_UM03.txt
props:
  - {kind: sphere, id: blue, center: [0.92, -0.05, 1.31], radius: 0.05}
  - {kind: sphere, id: green, center: [0.72, 0.50, 1.41], radius: 0.05}
  - {kind: bar, id: vertical_bar, start: [0.78, 0.16, 0.80], end: [0.78, 0.16, 1.90], radius: 0.02}
  - {kind: bar, id: horizontal_bar, start: [0.70, -0.50, 1.50], end: [0.70, 0.70, 1.50], radius: 0.02}
steps:
  - project_limits: {}
  - trim: {stop: hit + 1}
  - reach: {effector: r_hand, target: blue, frame: last, window: [last - 16, last]}
  - mirror_limb: {limb: r_arm}                # the left arm does the right arm's move, mirrored
  - reach: {effector: l_hand, target: green, frame: last, window: [last - 16, last]}
outputs:
  - two_targets_two_bars.bvh
  - two_targets_two_bars.json
checks:
  touch:
    - {effector: r_hand, target: blue}
    - {effector: l_hand, target: green}
