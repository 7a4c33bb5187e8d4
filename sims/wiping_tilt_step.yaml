# A table the robot does not know tilts by 10° about y (its far side up) while the robot wipes alone: the
# estimate of the normal (task.surface_normal.mode: estimated) follows it and the robot keeps
# pressing along it. The table starts level; the person draws the ellipse on it from 2 s.
duration: 32.0
task:
  learned_axes: [x, y]
  force_controlled_axis: z
  role_allocation: {lambda_1: 0.0125}   # see sims/wiping.yaml
  surface_normal: {mode: estimated}
table:
  height: 0.19
  tilts: [{start: 24.0, axis: y, angle: -10.0, duration: 0.5}]   # the side away from the arm rises
segments:
  - start: 2.0
    pattern: {shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03], frequency: 2.0,
              plane: surface}
    release: {rule: automation, level: 0.99, hold: 2.0}
