# A right hook that lands on a target sphere, played over 200 frames: the scenario that the
# variation tests and benchmarks/bench_variations.py sweep (target, body, speed, which arm).
#   motionsphere scenario run tests/data/variations/hook_200.yaml --data-root ../shared/data/openia-unit-motions
format: motionsphere-scenario
version: 1
scenario: hook to a target, 200 frames
humanoid: {variant: male, height: 1.75}
motions:
  hook: {path: right-arm/RHS_UM05.txt, fps: 60}
motion: hook
props:
  - {kind: sphere, id: target, center: [0.86, 0.155, 1.256], radius: 0.06}
steps:
  - project_limits: {}
  - trim: {start: 0, stop: hit + 1}
  - reach: {effector: r_hand, target: target, frame: last, window: [last - 16, last]}
  - resample: {num_frames: 200}
checks:
  touch:
    - {effector: r_hand, target: target}
  tolerance: 0.01
