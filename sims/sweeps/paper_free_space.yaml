# The paper's free-space experiment (§3.1, Fig. 3) with each form of the oscillators' laws the
# project offers: the default (coupling-gated eq. (5), midrange centre), eq. (5) taken literally,
# and eq. (9)'s DC law for the centre. benchmarks/results.py turns it into docs/results.md.
base: ../free_space.yaml
cases:
  - name: default
  - name: literal eq. (5)
    task.oscillators.gating: literal
  - name: DC law, eq. (9)
    task.oscillators.offset_estimator: dc_law
