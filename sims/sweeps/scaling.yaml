# A 16-run study for measuring how a study scales with workers (benchmarks/sweep_scaling.py):
# the first 10 s of the short free-space scenario, over λ₁ (eq. (4)) and the taught frequency.
base: ../free_space_short.yaml
duration: 10.0
grid:
  task.role_allocation.lambda_1: [0.01, 0.02, 0.03, 0.04]
  segments[0].pattern.frequency: [1.2, 1.8, 2.4, 3.0]
