# The base scenario of the generalisation suite (sims/sweeps/generalization.yaml): a person
# teaches one task from rest at the home pose, lets go once the robot is stiff (κ ≥ 0.99 for 2 s)
# and, at 60 s, intervenes with a second task. The suite's cases replace the tasks and the times;
# a run whose duration ends at or before 60 s has only the demonstration.
duration: 100.0
task:
  learned_axes: [x, y]
segments:
  - start: 0.0
    pattern: {shape: circle, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], frequency: 2.4}
    release: {rule: automation, level: 0.99, hold: 2.0}
  - start: 60.0
    pattern: {shape: circle, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], frequency: 1.8}
    release: {rule: automation, level: 0.99, hold: 2.0}
