# Sensor faults on the estimated F_h (docs/robustness.md, tests/test_robustness_faults.py): the
# free-space demonstration of sims/free_space_short.yaml, released to the robot (≈ 19.4 s), then
# one fault after another while the robot leads alone: a 5 N bias, 2 N RMS noise, a 0.5 s
# dropout to zero and a single NaN sample.
duration: 33.0
task:
  learned_axes: [x, y]
segments:
  - start: 0.0
    pattern: {shape: circle, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], frequency: 2.4}
    release: {rule: automation, level: 0.99, hold: 2.0}
faults:
  bias: {force: [5.0, 0.0, 0.0], start: 24.0, duration: 2.0}
  noise: {rms: 2.0, start: 26.5, duration: 2.0, seed: 1}
  dropout: {start: 29.0, duration: 0.5}
  nan_at: [30.5]
