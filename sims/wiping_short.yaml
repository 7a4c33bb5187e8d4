# Shortened wiping scenario for CI (≤ 30 s simulated): the first 30 s of sims/wiping.yaml
# (approach, demonstration from 5 s, release, a few seconds of autonomous wiping).
duration: 30.0
task:
  learned_axes: [x, y]
  force_controlled_axis: z
  role_allocation: {lambda_1: 0.0125}   # see sims/wiping.yaml
table:
  height: 0.19
segments:
  - start: 5.0
    pattern: {shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03], frequency: 2.0}
    release: {rule: automation, level: 0.99, hold: 2.0}
