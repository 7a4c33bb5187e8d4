# Surface faults during autonomous wiping: as sims/wiping.yaml until 30 s, then the table (a PD-held
# body on a slide along its normal) drops by 2 cm for 3 s and comes back, and later drops by
# 10 cm ("removed": out of the arm's reach under the force law's travel guard) for 3 s and comes
# back. The arm must not run away, must hold no growing integral, and must press with f_sp again.
duration: 44.0
task:
  learned_axes: [x, y]
  force_controlled_axis: z
  role_allocation: {lambda_1: 0.0125}   # see sims/wiping.yaml
table:
  height: 0.19
  drops:
    - {start: 30.0, depth: 0.02, duration: 3.0}
    - {start: 36.5, depth: 0.10, duration: 3.0}
segments:
  - start: 5.0
    pattern: {shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03], frequency: 2.0}
    release: {rule: automation, level: 0.99, hold: 2.0}
