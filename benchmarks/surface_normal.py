"""Convergence of the surface-normal estimate (pa_drake.robot.surface_normal) on known planes.

A synthetic contact (:func:`plane_contact`) stands for the robot wiping a flat table of known
orientation: the tool tip draws a circle, an ellipse or a straight back-and-forth stroke in the
table's plane, the table pushes with a normal force of 10 N along its outward normal and drags
with Coulomb friction μ f_n opposite the sliding velocity, and the robot senses that force with
white noise (0.3 N per axis) and the tool velocity with white noise (3 mm/s per axis). The table
can tilt during the run (a smooth 0.1 s turn about a world axis through the pattern's centre).
The signals, sampled at the control period, feed a :class:`SurfaceNormalEstimator` in a Drake
Simulator (:func:`simulate`); the initial guess is +z (the robot's ``force_controlled_axis``).

Prints a markdown table: per case, the time from the first contact (or from the start of a tilt)
after which the angle between the estimate and the true normal stays below 2°, the largest angle
after the floor (3 s, 6 s for a straight stroke), the final angle, the largest angle of the force
path's own n_F and the mean weights c_F, c_M of the two paths (from 1 s after the clock starts);
then a sensitivity table (one condition changed per row; not with ``--quick``) and the cost of
one discrete update.

Usage: ``.venv/bin/python benchmarks/surface_normal.py [--quick]``
"""

import argparse
import dataclasses
import math
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from pa_drake.robot.surface_normal import SurfaceNormalEstimator, SurfaceNormalParams

DT = 1e-3
LOG_PERIOD = 0.01
#: Below this sliding speed the friction force fades to zero (regularised Coulomb) [m/s].
STICTION_SPEED = 1e-3


def rotation(axis, angle: float) -> np.ndarray:
    """The rotation by ``angle`` [rad] about ``axis``: 'x', 'y', 'z' or a 3-vector (world)."""
    k = np.eye(3)["xyz".index(axis)] if isinstance(axis, str) else np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * cross + (1.0 - math.cos(angle)) * cross @ cross


@dataclasses.dataclass
class Case:
    """One synthetic run: the table, the pattern in its plane and the sensing noise."""

    shape: str = "circle"  # circle | ellipse | line
    tilt_axis: str | tuple[float, float, float] = "x"  # a world axis or a 3-vector
    tilt_deg: float = 20.0
    size: tuple[float, float] = (0.05, 0.05)  # radius / semi-axes / stroke half-length [m]
    frequency: float = 2.0  # [rad/s]
    stroke_axis: int = 0  # line: along the plane's first (0) or second (1) axis
    mu: float = 0.4
    normal_force: float = 10.0  # [N]
    force_noise: float = 0.3  # [N] RMS per axis
    velocity_noise: float = 0.003  # [m/s] RMS per axis
    contact_start: float = 0.5  # [s]
    duration: float = 6.0  # [s]
    step_start: float = math.inf  # a further tilt about the same axis [s]
    step_deg: float = 0.0
    step_duration: float = 0.1  # [s]
    nan_times: tuple[tuple[float, float], ...] = ()  # [start, end) windows of NaN samples [s]
    seed: int = 0


def plane_contact(case: Case):
    """Sampled signals of ``case`` at t_k = k Δt: (times, force (N×3) [N], velocity (N×3)
    [m/s], true normal (N×3))."""
    t = np.arange(round(case.duration / DT) + 2) * DT
    ramp = np.clip((t - case.step_start) / case.step_duration, 0.0, 1.0)
    angle = np.radians(case.tilt_deg + case.step_deg * (0.5 - 0.5 * np.cos(math.pi * ramp)))
    rot = np.array([rotation(case.tilt_axis, a) for a in angle])
    s = np.maximum(t - case.contact_start, 0.0)
    a, b = case.size
    w = case.frequency
    if case.shape == "line":
        u = np.zeros((t.size, 3))
        u[:, case.stroke_axis] = a * np.sin(w * s)
        du = np.zeros((t.size, 3))
        du[:, case.stroke_axis] = a * w * np.cos(w * s)
    else:
        u = np.stack([a * np.cos(w * s), b * np.sin(w * s), np.zeros_like(s)], axis=1)
        du = np.stack([-a * w * np.sin(w * s), b * w * np.cos(w * s), np.zeros_like(s)], axis=1)
    before = t < case.contact_start
    du[before] = 0.0
    position = np.einsum("kij,kj->ki", rot, u)
    velocity = np.gradient(position, DT, axis=0)  # sliding plus the table's own turn
    normal = rot[:, :, 2]
    sliding = np.einsum("kij,kj->ki", rot, du)
    speed = np.linalg.norm(sliding, axis=1, keepdims=True)
    friction = -case.mu * case.normal_force * sliding / np.sqrt(speed**2 + STICTION_SPEED**2)
    force = case.normal_force * normal + friction
    force[before] = 0.0
    velocity[before] = -0.02 * normal[before]  # approaching the table
    rng = np.random.default_rng(case.seed)
    force = force + rng.normal(0.0, case.force_noise, force.shape)
    velocity = velocity + rng.normal(0.0, case.velocity_noise, velocity.shape)
    for start, end in case.nan_times:
        bad = (t >= start) & (t < end)
        force[bad] = math.nan
        velocity[bad] = math.nan
    return t, force, velocity, normal


class SampledSignals(LeafSystem):
    """Outputs ``force`` and ``velocity`` (3 each): the samples at k = round(t / Δt)."""

    def __init__(self, force: np.ndarray, velocity: np.ndarray):
        super().__init__()
        self._force = force
        self._velocity = velocity
        self.DeclareVectorOutputPort("force", 3, self._calc_force)
        self.DeclareVectorOutputPort("velocity", 3, self._calc_velocity)

    def _index(self, context) -> int:
        return min(round(context.get_time() / DT), len(self._force) - 1)

    def _calc_force(self, context, output):
        output.SetFromVector(self._force[self._index(context)])

    def _calc_velocity(self, context, output):
        output.SetFromVector(self._velocity[self._index(context)])


@dataclasses.dataclass
class Run:
    """Logged outputs of one simulated case (at LOG_PERIOD)."""

    times: np.ndarray
    normal: np.ndarray  # (N, 3)
    confidence: np.ndarray  # (N,)
    weights: np.ndarray  # (N, 2): c_F, c_M
    force_normal: np.ndarray  # (N, 3)
    truth: np.ndarray  # (N, 3)

    @property
    def error_deg(self) -> np.ndarray:
        cos = np.clip(np.einsum("ki,ki->k", self.normal, self.truth), -1.0, 1.0)
        return np.degrees(np.arccos(cos))

    def settle_time(self, since: float, until: float = math.inf, tolerance: float = 2.0):
        """Time from ``since`` after which the error stays < ``tolerance`` [°] until ``until``
        (inf if it never settles)."""
        window = (self.times >= since) & (self.times < until)
        times, err = self.times[window], self.error_deg[window]
        above = np.nonzero(err >= tolerance)[0]
        if above.size == 0:
            return 0.0
        if above[-1] == err.size - 1:
            return math.inf
        return float(times[above[-1] + 1] - since)

    def worst_after(self, since: float, until: float = math.inf) -> float:
        window = (self.times >= since) & (self.times < until)
        return float(self.error_deg[window].max()) if window.any() else math.nan


def simulate(case: Case, params: SurfaceNormalParams | None = None, contact_flag=None) -> Run:
    """Run ``case`` through a SurfaceNormalEstimator in a Drake Simulator; ``contact_flag``
    (a 1-output system's port factory, optional) feeds the in_contact input."""
    _, force, velocity, normal = plane_contact(case)
    builder = DiagramBuilder()
    source = builder.AddSystem(SampledSignals(force, velocity))
    est = builder.AddSystem(SurfaceNormalEstimator((0.0, 0.0, 1.0), params, DT))
    builder.Connect(source.GetOutputPort("force"), est.GetInputPort("contact_force"))
    builder.Connect(source.GetOutputPort("velocity"), est.GetInputPort("tool_velocity"))
    if contact_flag is not None:
        flag = builder.AddSystem(contact_flag)
        builder.Connect(flag.get_output_port(0), est.GetInputPort("in_contact"))
    logs = {
        name: LogVectorOutput(est.GetOutputPort(name), builder, LOG_PERIOD)
        for name in ("normal", "confidence", "weights", "force_normal")
    }
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(case.duration)
    context = simulator.get_context()
    data = {k: log.FindLog(context).data().T for k, log in logs.items()}
    times = logs["normal"].FindLog(context).sample_times()
    # The estimator's state at a log time t describes the samples up to t − Δt.
    truth = normal[np.clip(np.round(times / DT).astype(int) - 1, 0, len(normal) - 1)]
    return Run(
        times,
        data["normal"],
        data["confidence"][:, 0],
        data["weights"],
        data["force_normal"],
        truth,
    )


#: The force path alone: c_F ≈ 0 in (N1) with an unreachable f_ref.
MOTION_ONLY = SurfaceNormalParams(reference_force=1e6)
#: The motion path alone: c_M = 0 in (N3) for any ρ > 1e-9.
FORCE_ONLY = SurfaceNormalParams(rank_ratio=1e-9)


@dataclasses.dataclass
class Row:
    """One row of the table: a case, where its clock starts, its floor and the constants."""

    label: str
    case: Case
    since: float
    floor: float
    params: SurfaceNormalParams | None = None


def cases(quick: bool = False) -> list[Row]:
    """The rows of the table (``quick``: 10° and 30° only, no ablations)."""
    rows = []
    tilts = (10.0, 30.0) if quick else (0.0, 10.0, 20.0, 30.0)
    for shape, size in (("circle", (0.05, 0.05)), ("ellipse", (0.06, 0.03))):
        for axis in ("x", "y"):
            for tilt in tilts:
                c = Case(shape=shape, size=size, tilt_axis=axis, tilt_deg=tilt)
                rows.append(Row(f"{shape}, {tilt:g}° about {axis}", c, c.contact_start, 3.0))
    for stroke in (0, 1):
        c = Case(shape="line", size=(0.06, 0.0), tilt_deg=20.0, stroke_axis=stroke, duration=9.0)
        along = "along" if stroke == 0 else "across"
        rows.append(Row(f"line {along} the tilt axis, 20° about x", c, c.contact_start, 6.0))
    c = Case(shape="circle", tilt_deg=20.0, duration=10.0, step_start=5.0, step_deg=10.0)
    rows.append(Row("circle, 20° → 30° about x at 5 s", c, c.step_start, 3.0))
    c = Case(shape="ellipse", size=(0.06, 0.03), tilt_axis="y", tilt_deg=10.0, duration=10.0)
    c.step_start, c.step_deg = 5.0, 10.0
    rows.append(Row("ellipse, 10° → 20° about y at 5 s", c, c.step_start, 3.0))
    if not quick:
        circle = Case(shape="circle", tilt_deg=20.0)
        line = Case(shape="line", size=(0.06, 0.0), tilt_deg=20.0, duration=9.0)
        for label, params in (("force path only", FORCE_ONLY), ("motion path only", MOTION_ONLY)):
            rows.append(Row(f"circle, 20° about x, {label}", circle, 0.5, 3.0, params))
            rows.append(Row(f"line along the tilt axis, 20°, {label}", line, 0.5, 6.0, params))
    return rows


def variations() -> list[Row]:
    """Rows of the sensitivity table: one condition changed from the main table's cases."""
    circle = dict(shape="circle", tilt_deg=30.0)
    line = dict(shape="line", size=(0.06, 0.0), tilt_deg=20.0, duration=9.0)
    rows = []
    for label, base, floor in (
        ("circle 30° about x", circle, 3.0),
        ("line 20° along x", line, 6.0),
    ):
        for change, extra, params in (
            ("μ = 0.5", dict(mu=0.5), None),
            ("force noise 1 N", dict(force_noise=1.0), None),
            ("velocity noise 10 mm/s", dict(velocity_noise=0.01), None),
            (
                "velocity noise 10 mm/s, v_ref = 0.03 m/s",
                dict(velocity_noise=0.01),
                SurfaceNormalParams(reference_speed=0.03),
            ),
            ("1 rad/s", dict(frequency=1.0), None),
        ):
            case = Case(**{**base, **extra})
            rows.append(Row(f"{label}, {change}", case, case.contact_start, floor, params))
    small = Case(shape="ellipse", size=(0.02, 0.01), tilt_deg=30.0)
    rows.append(Row("ellipse 2 × 1 cm, 30° about x", small, small.contact_start, 3.0))
    return rows


def update_cost_us(repeats: int = 2000) -> float:
    """Median cost of one discrete update of the estimator, in contact [µs]."""
    est = SurfaceNormalEstimator()
    context = est.CreateDefaultContext()
    est.GetInputPort("contact_force").FixValue(context, [0.5, -1.0, 10.0])
    port = est.GetInputPort("tool_velocity")
    state = context.get_mutable_discrete_state()
    samples = []
    for k in range(repeats):
        port.FixValue(context, [0.1 * math.cos(k * 0.002), 0.1 * math.sin(k * 0.002), 0.0])
        start = time.perf_counter()
        new = est.EvalUniquePeriodicDiscreteUpdate(context)
        samples.append(time.perf_counter() - start)
        state.SetFrom(new)
    return 1e6 * float(np.median(samples))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer tilts, no ablations")
    args = parser.parse_args()
    print(
        "| case | from | to 2° [s] | floor [s] | largest after the floor [°] | final [°] "
        "| n_F largest [°] | mean c_F | mean c_M |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for row in cases(args.quick):
        run = simulate(row.case, row.params)
        settle = run.settle_time(row.since)
        worst = run.worst_after(row.since + row.floor)
        window = run.times >= row.since + 1.0
        c_f, c_m = run.weights[window].mean(axis=0)
        cos = np.clip(np.einsum("ki,ki->k", run.force_normal, run.truth), -1.0, 1.0)
        force_worst = float(np.degrees(np.arccos(cos[window])).max())
        start = "first contact" if row.since == row.case.contact_start else "tilt start"
        print(
            f"| {row.label} | {start} | {settle:.2f} | {row.floor:g} | {worst:.2f} | "
            f"{run.error_deg[-1]:.2f} | {force_worst:.1f} | {c_f:.2f} | {c_m:.2f} |"
        )
    if not args.quick:
        print("\n| variation | to 2° [s] | floor [s] | largest after the floor [°] |")
        print("|---|---|---|---|")
        for row in variations():
            run = simulate(row.case, row.params)
            print(
                f"| {row.label} | {run.settle_time(row.since):.2f} | {row.floor:g} | "
                f"{run.worst_after(row.since + row.floor):.2f} |"
            )
    print(f"\nOne update in contact: {update_cost_us():.0f} µs (median)")


if __name__ == "__main__":
    main()
