# Wiping a table tilted 20° about x whose orientation the robot does not know: it starts from
# its guess task.force_controlled_axis (z) and follows its estimate of the normal
# (task.surface_normal.mode: estimated). The person draws the ellipse on the true surface
# (pattern.plane: surface) from 2 s, soon after the sponge touches the table.
duration: 30.0
task:
  learned_axes: [x, y]
  force_controlled_axis: z
  role_allocation: {lambda_1: 0.0125}   # see sims/wiping.yaml
  surface_normal: {mode: estimated}
table:
  height: 0.19
  normal: [0.0, -0.3420201433256687, 0.9396926207859084]   # R_x(20°) z
segments:
  - start: 2.0
    pattern: {shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03], frequency: 2.0,
              plane: surface}
    release: {rule: automation, level: 0.99, hold: 2.0}
