# How much the time to automation after an intervention depends on *when* the person intervenes
# (README, "Free space"). Each intervention of sims/free_space.yaml is started at six times over
# 2.5 s, everything else unchanged; the run ends where the next segment would start, so the moved
# intervention is the last segment of every run. The person's pattern is a function of the time
# since the segment started: moving the start changes where on the old task the robot is when the
# person takes over. The same with eq. (9)'s DC law for the DMP's anchor instead of the midrange.
#
#   pa-drake sweep sims/sweeps/intervention_timing.yaml --out out/intervention_timing
base: ../free_space.yaml
summary: last
cases:
  - name: "1: larger circle elsewhere, 1.8 rad/s"
    duration: 76.0
    grid: {segments.1.start: [37.0, 37.5, 38.0, 38.5, 39.0, 39.5]}
  - name: "2: same circle faster, 2.6 rad/s"
    duration: 114.0
    grid: {segments.2.start: [75.0, 75.5, 76.0, 76.5, 77.0, 77.5]}
  - name: "3: figure 8, 1.1 rad/s"
    grid: {segments.3.start: [113.0, 113.5, 114.0, 114.5, 115.0, 115.5]}
  - name: "1, DC law"
    duration: 76.0
    task.oscillators.offset_estimator: dc_law
    grid: {segments.1.start: [37.0, 37.5, 38.0, 38.5, 39.0, 39.5]}
  - name: "2, DC law"
    duration: 114.0
    task.oscillators.offset_estimator: dc_law
    grid: {segments.2.start: [75.0, 75.5, 76.0, 76.5, 77.0, 77.5]}
  - name: "3, DC law"
    task.oscillators.offset_estimator: dc_law
    grid: {segments.3.start: [113.0, 113.5, 114.0, 114.5, 115.0, 115.5]}
