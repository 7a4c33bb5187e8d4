# Free-space demonstrations with interventions (paper §3.1, Fig. 3).
#
# A person teaches a small circle at 2.4 rad/s and lets go once the robot is stiff; then they
# intervene three times: a larger circle elsewhere at 1.8 rad/s, the same circle faster (2.6
# rad/s), and a figure 8 with basic frequency 1.1 rad/s (x at ω, y at 2ω) drawn over the same
# place. Each intervention comes after the robot has run alone for a while (the paper's person
# intervened at 34, 66 and 96 s; here every segment lasts 38 s so that each task can be taught
# and then watched for 10 s or more). The tool tip starts at the home pose, (0.549, 0.0, 0.202) m;
# z is held at k_max, x and y are learned.
duration: 152.0
task:
  learned_axes: [x, y]
segments:
  - start: 0.0
    pattern: {shape: circle, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], frequency: 2.4}
    release: {rule: automation, level: 0.99, hold: 2.0}
  - start: 38.0
    pattern: {shape: circle, center: [0.52, 0.06, 0.202], size: [0.08, 0.08], frequency: 1.8}
    release: {rule: automation, level: 0.99, hold: 2.0}
  - start: 76.0
    pattern: {shape: circle, center: [0.52, 0.06, 0.202], size: [0.08, 0.08], frequency: 2.6}
    release: {rule: automation, level: 0.99, hold: 2.0}
  - start: 114.0
    pattern: {shape: figure8, center: [0.52, 0.06, 0.202], size: [0.10, 0.05], frequency: 1.1}
    release: {rule: automation, level: 0.99, hold: 2.0}
