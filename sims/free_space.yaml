# Free-space demonstrations with interventions (paper §3.1, Fig. 3).
#
# A person teaches a small circle at 2.4 rad/s, lets go once the robot is stiff, then intervenes
# three times: a larger circle elsewhere at 1.8 rad/s, the same circle faster (2.6 rad/s), and a
# figure 8 with basic frequency 1.1 rad/s (x at ω, y at 2ω). The tool tip starts at the home pose,
# (0.549, 0.0, 0.202) m; z is held at k_max, x and y are learned.
duration: 136.0
task:
  learned_axes: [x, y]
segments:
  - start: 0.0
    pattern: {shape: circle, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], frequency: 2.4}
    release: {rule: automation, level: 0.99, hold: 2.0}
  - start: 34.0
    pattern: {shape: circle, center: [0.52, 0.06, 0.202], size: [0.08, 0.08], frequency: 1.8}
    release: {rule: automation, level: 0.99, hold: 2.0}
  - start: 66.0
    pattern: {shape: circle, center: [0.52, 0.06, 0.202], size: [0.08, 0.08], frequency: 2.6}
    release: {rule: automation, level: 0.99, hold: 2.0}
  - start: 96.0
    pattern: {shape: figure8, center: [0.55, 0.0, 0.202], size: [0.08, 0.05], frequency: 1.1}
    release: {rule: automation, level: 0.99, hold: 2.0}
