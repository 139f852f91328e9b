# Variations of hook_200.yaml: the target moves about, the body changes, the hook is fast or
# slow, and either arm throws it.
format: motionsphere-sweep
version: 1
scenario: hook_200.yaml
seed: 2024
mode: random
parameters:
  props.target.center.0:
    uniform: [0.80, 0.88]
  props.target.center.2:
    jitter: 0.04
  humanoid.height:
    normal: {mean: 1.74, std: 0.06, low: 1.60, high: 1.90}
  humanoid.variant:
    values: [male, female]
  steps.3.num_frames:
    values: [150, 200, 250]
  arm:
    one_of:
      right: {}
      left:
        motions.hook.path: left-arm/LHS_UM05.txt
        steps.1.stop: hit(l_hand) + 1
        steps.2.effector: l_hand
        props.target.center.1: -0.155
        checks.touch.0.effector: l_hand
