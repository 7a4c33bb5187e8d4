# Shortened free-space scenario for CI (≤ 45 s simulated): one demonstration, release, and one
# intervention with a larger circle elsewhere at another frequency.
duration: 45.0
task:
  learned_axes: [x, y]
segments:
  - start: 0.0
    pattern: {shape: circle, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], frequency: 2.4}
    release: {rule: automation, level: 0.99, hold: 2.0}
  - start: 34.0
    pattern: {shape: circle, center: [0.52, 0.06, 0.202], size: [0.08, 0.08], frequency: 1.8}
    release: {rule: automation, level: 0.99, hold: 2.0}
