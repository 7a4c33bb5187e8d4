# The generalisation suite: tasks beyond the paper's four, in six families (README,
# "Generalisation"). Every run is held to the floors of metrics.floors_missed: Ω within 3 %,
# κ ≥ 0.99 within max(20 s, 4 periods), κ < 0.1 within 2 s of an intervention, path RMS alone
# ≤ 3 mm + 3 % of the extent, the tank in bounds, wiping 10 ± 0.5 N without losing contact.
#
#   pa-drake sweep sims/sweeps/generalization.yaml --out out/generalization
#
# 1 circles and ellipses: extent 1-15 cm (aspect 1-3) x 0.6-4 rad/s, in the xy, xz and yz planes
#   (a plane without x or y holds that axis where the tool is: the centre lies on it)
# 2 closed Fourier curves with 2nd and 3rd harmonics up to 40 % of the first, skewed, asymmetric
# 3 figure 8s and 2:3 Lissajous curves, 4-12 cm, 0.8-2 rad/s (the Lissajous basic frequency is
#   half the x frequency)
# 4 interventions after a taught 5 cm circle at 2.4 rad/s: centre moved 0-15 cm, frequency
#   x0.5-x1.7, shape changed, each at three intervention times
# 5 the person: rhythm jitter 10 %, amplitude jitter 15 %, tremor 2 mm, the centre drifting
#   1 cm over the demonstration (0.4 mm/s), three seeds each
# 6 wiping (the table 12 mm below the tool, pressed with 10 N): families 1-3 on the table
base: taught_task.yaml
cases:
  - name: "1 circle 1 cm 0.6 rad/s"
    group: "1 circles and ellipses"
    duration: 60.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.005, 0.005]
    segments.0.pattern.frequency: 0.6
  - name: "1 circle 1 cm 1.2 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.005, 0.005]
    segments.0.pattern.frequency: 1.2
  - name: "1 circle 1 cm 2.4 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.005, 0.005]
    segments.0.pattern.frequency: 2.4
  - name: "1 circle 1 cm 4 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.005, 0.005]
    segments.0.pattern.frequency: 4.0
  - name: "1 circle 4 cm 0.6 rad/s"
    group: "1 circles and ellipses"
    duration: 60.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.02, 0.02]
    segments.0.pattern.frequency: 0.6
  - name: "1 circle 4 cm 1.2 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.02, 0.02]
    segments.0.pattern.frequency: 1.2
  - name: "1 circle 4 cm 2.4 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.02, 0.02]
    segments.0.pattern.frequency: 2.4
  - name: "1 circle 4 cm 4 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.02, 0.02]
    segments.0.pattern.frequency: 4.0
  - name: "1 circle 8 cm 0.6 rad/s"
    group: "1 circles and ellipses"
    duration: 60.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.04, 0.04]
    segments.0.pattern.frequency: 0.6
  - name: "1 circle 8 cm 1.2 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.04, 0.04]
    segments.0.pattern.frequency: 1.2
  - name: "1 circle 8 cm 2.4 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.04, 0.04]
    segments.0.pattern.frequency: 2.4
  - name: "1 circle 8 cm 4 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.04, 0.04]
    segments.0.pattern.frequency: 4.0
  - name: "1 circle 15 cm 0.6 rad/s"
    group: "1 circles and ellipses"
    duration: 60.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.075, 0.075]
    segments.0.pattern.frequency: 0.6
  - name: "1 circle 15 cm 1.2 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.075, 0.075]
    segments.0.pattern.frequency: 1.2
  - name: "1 circle 15 cm 2.4 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.075, 0.075]
    segments.0.pattern.frequency: 2.4
  - name: "1 circle 15 cm 4 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.075, 0.075]
    segments.0.pattern.frequency: 4.0
  - name: "1 ellipse 6x3 cm 0.8 rad/s"
    group: "1 circles and ellipses"
    duration: 60.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.03, 0.015]
    segments.0.pattern.frequency: 0.8
  - name: "1 ellipse 6x3 cm 2 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.03, 0.015]
    segments.0.pattern.frequency: 2.0
  - name: "1 ellipse 15x5 cm 0.8 rad/s"
    group: "1 circles and ellipses"
    duration: 60.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.075, 0.025]
    segments.0.pattern.frequency: 0.8
  - name: "1 ellipse 15x5 cm 2 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.075, 0.025]
    segments.0.pattern.frequency: 2.0
  - name: "1 ellipse 3x1 cm 0.8 rad/s"
    group: "1 circles and ellipses"
    duration: 60.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.015, 0.005]
    segments.0.pattern.frequency: 0.8
  - name: "1 ellipse 3x1 cm 2 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.015, 0.005]
    segments.0.pattern.frequency: 2.0
  - name: "1 ellipse 12x4 cm 0.8 rad/s"
    group: "1 circles and ellipses"
    duration: 60.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.06, 0.02]
    segments.0.pattern.frequency: 0.8
  - name: "1 ellipse 12x4 cm 2 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.06, 0.02]
    segments.0.pattern.frequency: 2.0
  - name: "1 circle xz 1 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    task.learned_axes: ["x", "z"]
    segments.0.pattern.shape: "circle"
    segments.0.pattern.plane: "xz"
    segments.0.pattern.size: [0.04, 0.04]
    segments.0.pattern.frequency: 1.0
  - name: "1 circle xz 3 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    task.learned_axes: ["x", "z"]
    segments.0.pattern.shape: "circle"
    segments.0.pattern.plane: "xz"
    segments.0.pattern.size: [0.04, 0.04]
    segments.0.pattern.frequency: 3.0
  - name: "1 ellipse xz 1 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    task.learned_axes: ["x", "z"]
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.plane: "xz"
    segments.0.pattern.size: [0.05, 0.025]
    segments.0.pattern.frequency: 1.0
  - name: "1 ellipse xz 3 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    task.learned_axes: ["x", "z"]
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.plane: "xz"
    segments.0.pattern.size: [0.05, 0.025]
    segments.0.pattern.frequency: 3.0
  - name: "1 circle yz 1 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    task.learned_axes: ["y", "z"]
    segments.0.pattern.shape: "circle"
    segments.0.pattern.plane: "yz"
    segments.0.pattern.center: [0.549, 0.0, 0.202]  # x held where the tool is
    segments.0.pattern.size: [0.04, 0.04]
    segments.0.pattern.frequency: 1.0
  - name: "1 circle yz 3 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    task.learned_axes: ["y", "z"]
    segments.0.pattern.shape: "circle"
    segments.0.pattern.plane: "yz"
    segments.0.pattern.center: [0.549, 0.0, 0.202]  # x held where the tool is
    segments.0.pattern.size: [0.04, 0.04]
    segments.0.pattern.frequency: 3.0
  - name: "1 ellipse yz 1 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    task.learned_axes: ["y", "z"]
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.plane: "yz"
    segments.0.pattern.center: [0.549, 0.0, 0.202]  # x held where the tool is
    segments.0.pattern.size: [0.05, 0.025]
    segments.0.pattern.frequency: 1.0
  - name: "1 ellipse yz 3 rad/s"
    group: "1 circles and ellipses"
    duration: 45.0
    task.learned_axes: ["y", "z"]
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.plane: "yz"
    segments.0.pattern.center: [0.549, 0.0, 0.202]  # x held where the tool is
    segments.0.pattern.size: [0.05, 0.025]
    segments.0.pattern.frequency: 3.0
  - name: "2 fourier 2nd 20% 1 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0.008, 0]
    segments.0.pattern.fourier_v: [0, 0.04, 0, 0.008]
    segments.0.pattern.frequency: 1.0
  - name: "2 fourier 2nd 20% 2 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0.008, 0]
    segments.0.pattern.fourier_v: [0, 0.04, 0, 0.008]
    segments.0.pattern.frequency: 2.0
  - name: "2 fourier 2nd 40% 1 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0.016, 0]
    segments.0.pattern.fourier_v: [0, 0.04, 0, -0.016]
    segments.0.pattern.frequency: 1.0
  - name: "2 fourier 2nd 40% 2 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0.016, 0]
    segments.0.pattern.fourier_v: [0, 0.04, 0, -0.016]
    segments.0.pattern.frequency: 2.0
  - name: "2 fourier 3rd 30% 1 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0, 0, 0.012, 0]
    segments.0.pattern.fourier_v: [0, 0.04, 0, 0, 0, 0.012]
    segments.0.pattern.frequency: 1.0
  - name: "2 fourier 3rd 30% 2 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0, 0, 0.012, 0]
    segments.0.pattern.fourier_v: [0, 0.04, 0, 0, 0, 0.012]
    segments.0.pattern.frequency: 2.0
  - name: "2 fourier 2nd+3rd skewed 1 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0.01, 0.012, 0.006, 0, 0.008]
    segments.0.pattern.fourier_v: [0.01, 0.035, -0.008, 0.01, 0.006, 0]
    segments.0.pattern.frequency: 1.0
  - name: "2 fourier 2nd+3rd skewed 2 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0.01, 0.012, 0.006, 0, 0.008]
    segments.0.pattern.fourier_v: [0.01, 0.035, -0.008, 0.01, 0.006, 0]
    segments.0.pattern.frequency: 2.0
  - name: "2 fourier 3rd 40% asymmetric 1 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0, 0.01, 0.016, 0]
    segments.0.pattern.fourier_v: [0, 0.03, 0.008, 0, 0, -0.012]
    segments.0.pattern.frequency: 1.0
  - name: "2 fourier 3rd 40% asymmetric 2 rad/s"
    group: "2 curves with harmonics"
    duration: 50.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0, 0.01, 0.016, 0]
    segments.0.pattern.fourier_v: [0, 0.03, 0.008, 0, 0, -0.012]
    segments.0.pattern.frequency: 2.0
  - name: "3 figure8 4 cm 0.8 rad/s"
    group: "3 figure 8s and Lissajous"
    duration: 60.0
    segments.0.pattern.shape: "figure8"
    segments.0.pattern.size: [0.02, 0.01]
    segments.0.pattern.frequency: 0.8
  - name: "3 lissajous 2:3 4 cm 0.8 rad/s"
    group: "3 figure 8s and Lissajous"
    duration: 60.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0, 0, 0, 0.02]
    segments.0.pattern.fourier_v: [0, 0, 0, 0, 0, 0.02]
    segments.0.pattern.frequency: 0.4
  - name: "3 figure8 4 cm 2 rad/s"
    group: "3 figure 8s and Lissajous"
    duration: 45.0
    segments.0.pattern.shape: "figure8"
    segments.0.pattern.size: [0.02, 0.01]
    segments.0.pattern.frequency: 2.0
  - name: "3 lissajous 2:3 4 cm 2 rad/s"
    group: "3 figure 8s and Lissajous"
    duration: 45.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0, 0, 0, 0.02]
    segments.0.pattern.fourier_v: [0, 0, 0, 0, 0, 0.02]
    segments.0.pattern.frequency: 1.0
  - name: "3 figure8 12 cm 0.8 rad/s"
    group: "3 figure 8s and Lissajous"
    duration: 60.0
    segments.0.pattern.shape: "figure8"
    segments.0.pattern.size: [0.06, 0.03]
    segments.0.pattern.frequency: 0.8
  - name: "3 lissajous 2:3 12 cm 0.8 rad/s"
    group: "3 figure 8s and Lissajous"
    duration: 60.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0, 0, 0, 0.06]
    segments.0.pattern.fourier_v: [0, 0, 0, 0, 0, 0.06]
    segments.0.pattern.frequency: 0.4
  - name: "3 figure8 12 cm 2 rad/s"
    group: "3 figure 8s and Lissajous"
    duration: 45.0
    segments.0.pattern.shape: "figure8"
    segments.0.pattern.size: [0.06, 0.03]
    segments.0.pattern.frequency: 2.0
  - name: "3 lissajous 2:3 12 cm 2 rad/s"
    group: "3 figure 8s and Lissajous"
    duration: 45.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0, 0, 0, 0.06]
    segments.0.pattern.fourier_v: [0, 0, 0, 0, 0, 0.06]
    segments.0.pattern.frequency: 1.0
  - name: "4 centre moved 0 cm"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.center: [0.5, 0.0, 0.202]
    segments.1.pattern.size: [0.05, 0.05]
    segments.1.pattern.frequency: 1.8
  - name: "4 centre moved 5 cm"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.center: [0.5, 0.05, 0.202]
    segments.1.pattern.size: [0.05, 0.05]
    segments.1.pattern.frequency: 1.8
  - name: "4 centre moved 10 cm"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.center: [0.5, 0.1, 0.202]
    segments.1.pattern.size: [0.05, 0.05]
    segments.1.pattern.frequency: 1.8
  - name: "4 centre moved 15 cm"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.center: [0.5, 0.15, 0.202]
    segments.1.pattern.size: [0.05, 0.05]
    segments.1.pattern.frequency: 1.8
  - name: "4 frequency x0.5"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.center: [0.5, 0.0, 0.202]
    segments.1.pattern.size: [0.05, 0.05]
    segments.1.pattern.frequency: 1.2
  - name: "4 frequency x1.7"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.center: [0.5, 0.0, 0.202]
    segments.1.pattern.size: [0.05, 0.05]
    segments.1.pattern.frequency: 4.08
  - name: "4 to an ellipse elsewhere"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.shape: "ellipse"
    segments.1.pattern.center: [0.52, 0.06, 0.202]
    segments.1.pattern.size: [0.06, 0.03]
    segments.1.pattern.frequency: 1.4
  - name: "4 to a figure 8"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.shape: "figure8"
    segments.1.pattern.center: [0.52, 0.0, 0.202]
    segments.1.pattern.size: [0.08, 0.04]
    segments.1.pattern.frequency: 1.1
  - name: "4 to a harmonic curve"
    group: "4 interventions"
    duration: 71.2
    grid: {segments.1.start: [30.0, 30.6, 31.2]}
    segments.1.pattern.shape: "fourier"
    segments.1.pattern.center: [0.5, 0.0, 0.202]
    segments.1.pattern.fourier_u: [0.04, 0, 0.012, 0]
    segments.1.pattern.fourier_v: [0, 0.04, 0, -0.012]
    segments.1.pattern.frequency: 1.6
  - name: "5 person rhythm jitter 10%"
    group: "5 the person"
    duration: 45.0
    grid: {segments.0.pattern.seed: [0, 1, 2]}
    segments.0.pattern.frequency_jitter: 0.1
  - name: "5 person amplitude jitter 15%"
    group: "5 the person"
    duration: 45.0
    grid: {segments.0.pattern.seed: [0, 1, 2]}
    segments.0.pattern.amplitude_jitter: 0.15
  - name: "5 person tremor 2 mm"
    group: "5 the person"
    duration: 45.0
    grid: {segments.0.pattern.seed: [0, 1, 2]}
    segments.0.pattern.tremor: 0.002
  - name: "5 person all three"
    group: "5 the person"
    duration: 45.0
    grid: {segments.0.pattern.seed: [0, 1, 2]}
    segments.0.pattern.frequency_jitter: 0.1
    segments.0.pattern.amplitude_jitter: 0.15
    segments.0.pattern.tremor: 0.002
  - name: "5 person centre drift 1 cm"
    group: "5 the person"
    duration: 45.0
    grid: {segments.0.pattern.seed: [0, 1, 2]}
    segments.0.pattern.center_drift: [2.8e-4, 2.8e-4, 0.0]
    segments.0.pattern.frequency_jitter: 0.05
  - name: "6 wiping circle 3 cm 1.2 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.015, 0.015]
    segments.0.pattern.frequency: 1.2
  - name: "6 wiping circle 10 cm 2.4 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "circle"
    segments.0.pattern.size: [0.05, 0.05]
    segments.0.pattern.frequency: 2.4
  - name: "6 wiping ellipse 12x4 cm 0.8 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.06, 0.02]
    segments.0.pattern.frequency: 0.8
  - name: "6 wiping ellipse 8x4 cm 3 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "ellipse"
    segments.0.pattern.size: [0.04, 0.02]
    segments.0.pattern.frequency: 3.0
  - name: "6 wiping fourier 2nd 30% 1.5 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0.012, 0]
    segments.0.pattern.fourier_v: [0, 0.03, 0, -0.009]
    segments.0.pattern.frequency: 1.5
  - name: "6 wiping fourier 3rd 30% 1 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0, 0, 0, 0.012, 0]
    segments.0.pattern.fourier_v: [0, 0.03, 0, 0, 0, 0.009]
    segments.0.pattern.frequency: 1.0
  - name: "6 wiping figure8 8 cm 1.2 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "figure8"
    segments.0.pattern.size: [0.04, 0.02]
    segments.0.pattern.frequency: 1.2
  - name: "6 wiping lissajous 2:3 6 cm 0.6 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0, 0, 0, 0.03]
    segments.0.pattern.fourier_v: [0, 0, 0, 0, 0, 0.03]
    segments.0.pattern.frequency: 0.6
  - name: "6 wiping fourier skewed 2nd+3rd 1.2 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.04, 0.01, 0.012, 0.006, 0, 0.008]
    segments.0.pattern.fourier_v: [0.01, 0.03, -0.008, 0.008, 0.005, 0]
    segments.0.pattern.frequency: 1.2
  - name: "6 wiping fourier 2nd 40% 2 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0.03, 0, 0.012, 0]
    segments.0.pattern.fourier_v: [0, 0.03, 0, -0.012]
    segments.0.pattern.frequency: 2.0
  - name: "6 wiping figure8 12 cm 0.8 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "figure8"
    segments.0.pattern.size: [0.06, 0.03]
    segments.0.pattern.frequency: 0.8
  - name: "6 wiping lissajous 2:3 10 cm 1 rad/s"
    group: "6 wiping"
    task.force_controlled_axis: "z"
    table.height: 0.19
    segments.0.start: 5.0
    segments.0.pattern.center: [0.55, 0.0, 0.184]
    duration: 55.0
    segments.0.pattern.shape: "fourier"
    segments.0.pattern.fourier_u: [0, 0, 0, 0.05]
    segments.0.pattern.fourier_v: [0, 0, 0, 0, 0, 0.05]
    segments.0.pattern.frequency: 1.0
