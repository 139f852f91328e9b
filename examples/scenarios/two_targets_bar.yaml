# The paper's scenario (b), Fig. 6(b): hit and react with two target spheres and a vertical bar.
# Both arms reach their targets without crossing the bar; the chest leans in to help.
#
#   motionsphere scenario run examples/scenarios/two_targets_bar.yaml \
#       --data-root ../shared/data/openia-unit-motions -o two_targets.bvh
format: motionsphere-scenario
version: 1
scenario: two targets and a vertical bar
description: >
  The right arm of RSS_UM03 (short straight punch) and the left arm of LSS_UM03 are blended into
  one motion (arms of each, the rest of the right punch), brought inside the joint limits and cut
  at the right hand's hit. The chest flexes 6 degrees into the punch, then each hand reaches its
  target sphere at its own hit, every edit stopping where a segment would enter a prop.
humanoid: {variant: male, height: 1.75}
motions:
  right: {path: right-arm/RSS_UM03.txt, fps: 60}
  left: {path: left-arm/LSS_UM03.txt, fps: 60}
motion: right
props:
  - {kind: sphere, id: target_right, center: [0.92, -0.05, 1.31], radius: 0.05}   # 5.6 cm beyond the sensed hit
  - {kind: sphere, id: target_left, center: [0.83, 0.30, 1.13], radius: 0.05}
  - {kind: bar, id: bar, start: [0.80, 0.10, 0.80], end: [0.80, 0.10, 1.90], radius: 0.02}
steps:
  - blend: {other: left, weight: 0, joints: {l_arm: 1}, match_length: true}   # left arm from the left punch
  - project_limits: {}
  - trim: {stop: hit(r_hand) + 1}
  - keyframe:                                 # the chest helps: a little flexion at the right hit
      frame: hit(r_hand)
      dofs: {chest: {flexion: 6}}
      window: [hit(r_hand) - 20, last]
  - reach: {effector: r_hand, target: target_right, frame: hit(r_hand), window: [hit(r_hand) - 16, last]}
  - reach: {effector: l_hand, target: target_left, frame: hit(l_hand), window: 16}
outputs:
  - two_targets_bar.bvh
  - two_targets_bar.json
checks:
  touch:
    - {effector: r_hand, target: target_right}
    - {effector: l_hand, target: target_left}
