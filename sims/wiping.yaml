# Wiping a table with a constant normal force (paper §3.2, Fig. 4).
#
# The table top is at z = 0.19 m, 12 mm below the tool tip at the home pose (0.549, 0, 0.202) m.
# From t = 0 the force law alone (set-point ramped over 2 s) brings the sponge down onto the
# table and presses it with f_sp = 10 N; z has zero stiffness, x and y are learned. At 5 s the
# person grasps the handle and demonstrates an elliptic wiping pattern on the table, lets go once
# the robot is stiff (κ ≥ 0.99 for 2 s), and the robot wipes on alone.
duration: 50.0
task:
  learned_axes: [x, y]
  force_controlled_axis: z
  # λ₁ below Table 1's 0.02 m, still 8× the 1.4-1.6 mm tracking error friction causes while
  # the robot wipes alone: with 0.02 m κ rose while the DMP was still ≈7 mm short of the
  # demonstrated ellipse (autonomous path RMS 5.2 mm); 0.0125 m: 3.5 mm, κ ≥ 0.99 after 16 s.
  # λ₂ stays at Table 1's 10 N: the friction the robot feels is 3.0 N, (3/10)³ = 3 % of eq (4).
  role_allocation: {lambda_1: 0.0125}
table:
  height: 0.19
segments:
  - start: 5.0
    # z of the centre: the tool tip's height with the sponge pressed by 10 N (≈6 mm), so the
    # person's hand does not push along the normal.
    pattern: {shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03], frequency: 2.0}
    release: {rule: automation, level: 0.99, hold: 2.0}
