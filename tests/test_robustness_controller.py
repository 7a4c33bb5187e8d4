"""Property-based robustness of the tank impedance controller in the closed-loop harness.

Hypothesis draws an operator force profile (a sum of steps, ramps and impulses on the handle,
|F| ≤ 60 N), a stiffness schedule κ(t) per axis (steps or rate-limited ramps between 0 and
k_max), a desired trajectory (a constant offset, a step and a sinusoid) and a tank (see
"Steps" below for which property draws steps), simulates
the arm for a short horizon and checks, along every sample of the run:

* nothing is NaN or infinite (state, torque, tank energy, β_r) and the safe fallback never
  engages (every input is finite);
* the commanded torque is within the joint torque limits;
* the tank energy p_t stays in [0, p̄_t];
* ``test_passivity_holds_for_any_operator_and_schedule``: inequality (25), integrated, with the
  energy balance of tests/conftest.py (``energy_balance``, the same check as
  tests/test_impedance.py): V(t) − V(0) ≤ ∫F_hᵀṽ − ∫ṽᵀD_xṽ (− the joint and null-space
  dissipations) + the one-tick discretisation allowance dt ∫ṽᵀK_dṽ, + the delayed gravity
  compensation's 2 dt ∫|q̇ᵀ(∂g/∂q)q̇| (``gravity_lag``), + 1 mJ + 0.1 % of the energy put
  through the arm (``TOLERANCE``, ``RELATIVE_TOLERANCE``).

Which reference the passivity check sees. Inequality (25) is a statement about ṽ = ẋ − ẋ_d; the
energy balance is exact for a reference the controller is told is at rest (desired velocity
and acceleration inputs 0), and then it holds wherever p_d(t) moves: the variable spring's work
on the arm is exactly what the tank pays (the tank power uses the same velocity the damping
acts on). So the passivity property moves p_d (offset and sinusoid) with ṗ_d = p̈_d = 0 at
the controller. ``test_bounded_while_tracking_a_moving_reference`` feeds the consistent ṗ_d and
p̈_d as well: it checks the bounds, not (25), because a reference that moves by itself is an
energy source of its own (its power is not F_hᵀṽ).

Steps. The passivity property draws the inputs the system itself produces: K_v = κ k_max
rate-limited to k_max per second (eq 4 moves κ at most at ≈ 1/s) and a smooth p_d that starts
where the arm is (the DMP's output does both), with either damping (constant d_p or the
default stiffness-scheduled one), and any
operator force. The bounds property adds stiffness steps (with the constant damping) and steps
of p_d of up to 2 cm per axis. Those are not claimed passive: a step up of the spring force
before the arm has moved is a discretisation stress the one-tick allowance does not cover (the
tank books the first period at the old velocity; see PASSIVITY_CASES in tests/test_impedance.py).
Measured with steps allowed in the passivity property: 7 of the first 48 random cases exceeded
allowance + 1 mJ, the worst by 54 mJ (a 1 cm p_d step with stiffness steps and 60 N, 4.5 J of
supply: 10 times the tolerance); an offset p_d at t = 0 (a spring-force step onto the arm at
rest) exceeded it by 1.4 mJ.

Profiles. CI runs ``CI_EXAMPLES`` cases per property, derandomized (the same cases every run).
The long run reads the number of cases from the environment and draws them at random:

    PA_DRAKE_HYPOTHESIS_EXAMPLES=1000 PA_DRAKE_HYPOTHESIS_SHRINK=0 \
    PA_DRAKE_HYPOTHESIS_LOG=results/hypothesis.jsonl .venv/bin/python -m pytest -q \
        tests/test_robustness_controller.py -p no:cacheprovider --hypothesis-show-statistics

(≈ 0.4-0.8 s per case on one shared core, i.e. 7-13 minutes per property for 1000 cases; the
log holds one line per case with the largest excess over the allowance, the supply and the
tank's range, for the figures of docs/robustness.md).
"""

import dataclasses
import json
import math
import os

import numpy as np
from conftest import build_loop, energy_balance
from hypothesis import HealthCheck, Phase, example, given, note, settings
from hypothesis import strategies as st
from pydrake.systems.framework import DiagramBuilder

from pa_drake.params import ImpedanceParams, TankParams
from pa_drake.robot import add_arm_world, home_tool_pose

K_MAX = 2500.0
F_MAX = 60.0
CI_EXAMPLES = 6
EXAMPLES = int(os.environ.get("PA_DRAKE_HYPOTHESIS_EXAMPLES", CI_EXAMPLES))
HORIZON = 0.8  # s simulated per case
HOME_TIP = home_tool_pose(add_arm_world(DiagramBuilder())).translation()
CONSTANT_DAMPING = ImpedanceParams(d_p_min=ImpedanceParams().d_p)
#: Slack on top of the allowances: 1 mJ (1 % of the tank's floor ε) plus 0.1 % of the energy
#: put through the arm so far (max |∫F_hᵀṽ| plus Σ|Δp_t|). The relative part covers the
#: sampled-data and integrator error when the
#: person pumps energy fast: 60 N pushes that put 12 J through the arm in 0.8 s left up to
#: 5.2 mJ (0.04 %) over the allowance. A controller that ignores the tank gains 100-1000 mJ
#: with a few J of supply (tests/test_impedance.py).
TOLERANCE = float(os.environ.get("PA_DRAKE_HYPOTHESIS_TOLERANCE", 1e-3))
RELATIVE_TOLERANCE = 1e-3
#: A joint within this of its position limit (rad) counts as at the limit (see the passivity test).
LIMIT_MARGIN = 1e-3

#: PA_DRAKE_HYPOTHESIS_SHRINK=0 reports a failure as found, without shrinking it (each shrink
#: step is a simulation); PA_DRAKE_HYPOTHESIS_LOG=path appends one JSON line per case.
SHRINK = os.environ.get("PA_DRAKE_HYPOTHESIS_SHRINK", "1") != "0"
LOG = os.environ.get("PA_DRAKE_HYPOTHESIS_LOG")
SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=EXAMPLES == CI_EXAMPLES,
    database=None,
    print_blob=True,
    phases=[Phase.explicit, Phase.reuse, Phase.generate] + ([Phase.shrink] if SHRINK else []),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def _log_case(**fields):
    if LOG:
        with open(LOG, "a") as f:
            f.write(
                json.dumps(
                    {
                        k: float(v) if isinstance(v, (np.floating, float)) else v
                        for k, v in fields.items()
                    }
                )
                + "\n"
            )


finite = dict(allow_nan=False, allow_infinity=False)


# ----------------------------------------------------------------------------------------------
# Strategies


@st.composite
def unit_vectors(draw):
    v = np.array(draw(st.lists(st.floats(-1.0, 1.0, **finite), min_size=3, max_size=3)))
    n = np.linalg.norm(v)
    return np.array([1.0, 0.0, 0.0]) if n < 1e-3 else v / n


def make_force(parts):
    """f(t) from ``parts`` = [(kind, vector, start, duration), ...] (kind: step, ramp, impulse),
    the sum clipped to |f| ≤ 60 N. ``force.parts`` keeps the description (log, @example)."""
    parts = [
        (kind, np.asarray(vec, dtype=float), float(start), float(duration))
        for kind, vec, start, duration in parts
    ]

    def force(t):
        f = np.zeros(3)
        for kind, vec, start, duration in parts:
            if t < start:
                continue
            if kind == "step":
                f += vec if t < start + duration else 0.0
            elif kind == "ramp":
                f += vec * min(1.0, (t - start) / duration)
            elif t < start + duration:
                f += vec
        n = np.linalg.norm(f)
        return f * (F_MAX / n) if n > F_MAX else f

    force.parts = parts
    force.spec = [(kind, vec.tolist(), start, duration) for kind, vec, start, duration in parts]
    return force


@st.composite
def force_profiles(draw):
    """f(t): a sum of 1-4 steps, ramps and impulses (5-20 ms), clipped to |f| ≤ 60 N."""
    parts = []
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["step", "ramp", "impulse"]))
        direction = draw(unit_vectors())
        magnitude = draw(st.floats(0.0, F_MAX, **finite))
        start = draw(st.floats(0.0, HORIZON, **finite))
        if kind == "impulse":
            duration = draw(st.floats(0.005, 0.02, **finite))
        else:
            duration = draw(st.floats(0.01, HORIZON, **finite))
        parts.append((kind, magnitude * direction, start, duration))
    force = make_force(parts)
    note(
        "force parts: "
        + str(
            [
                (kind, np.round(vec, 2).tolist(), round(start, 3), round(duration, 3))
                for kind, vec, start, duration in parts
            ]
        )
    )
    return force


def make_schedule(knots, levels, ramps: bool):
    """K_v(t) per axis: ``levels[i]`` (3 values in [0, 1], times k_max) from ``knots[i]`` on
    (knots[0] = 0); steps, or ramps at ≤ k_max/s. ``schedule.spec`` keeps the description."""
    knots = [0.0, *sorted(float(k) for k in knots[1:])]
    targets = np.array(levels, dtype=float) * K_MAX
    if not ramps:

        def schedule(t):
            return targets[np.searchsorted(knots, t, side="right") - 1].copy()
    else:
        # Integrate the rate limit once on a fine grid (the controller samples at 1 ms).
        grid = np.arange(0.0, HORIZON + 0.1, 1e-3)
        values = np.empty((len(grid), 3))
        k = targets[0].copy()
        for i, t in enumerate(grid):
            target = targets[np.searchsorted(knots, t, side="right") - 1]
            k = k + np.clip(target - k, -K_MAX * 1e-3, K_MAX * 1e-3)
            values[i] = k

        def schedule(t):
            return values[min(len(grid) - 1, round(t / 1e-3))].copy()

    schedule.levels = targets
    schedule.spec = dict(knots=knots, levels=np.asarray(levels, float).tolist(), ramps=ramps)
    return schedule


@st.composite
def stiffness_schedules(draw, ramps: bool):
    """K_v(t) per axis: levels κ·k_max at random times; steps, or ramps at ≤ k_max/s."""
    knots = sorted(draw(st.lists(st.floats(0.0, HORIZON, **finite), min_size=1, max_size=5)))
    levels = [draw(st.lists(st.floats(0.0, 1.0, **finite), min_size=3, max_size=3)) for _ in knots]
    knots[0] = 0.0
    note(
        f"stiffness knots {np.round(knots, 3).tolist()} levels "
        f"{np.round(np.array(levels) * K_MAX).tolist()} {'ramps' if ramps else 'steps'}"
    )
    return make_schedule(knots, levels, ramps)


def make_smooth_trajectory(offset, amplitude, omega, phase):
    """p_d(t) − home = min(1, t/0.2)·(offset + amplitude (sin(ωt + φ) − sin φ)): starts where
    the arm is (as the DMP does) and blends in over 0.2 s; ṗ_d, p̈_d are not fed (None)."""
    offset, amplitude = np.asarray(offset, float), np.asarray(amplitude, float)

    def position(t):
        d = offset + amplitude * (math.sin(omega * t + phase) - math.sin(phase))
        return min(1.0, t / 0.2) * d

    position.spec = dict(
        offset=offset.tolist(), amplitude=amplitude.tolist(), omega=float(omega), phase=float(phase)
    )
    return position, None, None


@st.composite
def trajectories(draw, steps: bool = True):
    """p_d(t) − home: offset (≤ 3 cm) + a step at t_s (≤ 2 cm per axis; none if not ``steps``)
    + a sinusoid (≤ 4 cm, ≤ 1 Hz), with its exact velocity and acceleration."""

    def vec(lim):
        return np.array(
            draw(
                st.lists(
                    st.floats(-lim, lim, **finite),
                    min_size=3,
                    max_size=3,
                )
            )
        )

    offset, jump, amplitude = vec(0.03), vec(0.02 if steps else 0.0), vec(0.04)
    t_step = draw(st.floats(0.0, HORIZON, **finite))
    omega = 2 * math.pi * draw(st.floats(0.0, 1.0, **finite))
    phase = draw(st.floats(0.0, 2 * math.pi, **finite))
    if not steps:
        note(
            f"smooth trajectory offset {offset.round(4).tolist()} amplitude "
            f"{amplitude.round(4).tolist()} omega {omega:.3f}"
        )
        return make_smooth_trajectory(offset, amplitude, omega, phase)

    def position(t):
        return offset + (jump if t >= t_step else 0.0) + amplitude * math.sin(omega * t + phase)

    def velocity(t):
        return amplitude * omega * math.cos(omega * t + phase)

    def acceleration(t):
        return -amplitude * omega**2 * math.sin(omega * t + phase)

    note(
        f"trajectory offset {offset.round(4).tolist()} jump {jump.round(4).tolist()} at "
        f"{t_step:.3f} amplitude {amplitude.round(4).tolist()} omega {omega:.3f}"
    )
    return position, velocity, acceleration


tanks = st.one_of(
    st.builds(lambda e: TankParams(initial_energy=e), st.floats(0.0, 10.0, **finite)),
    st.builds(
        lambda e: TankParams(capacity=1.0, initial_energy=e, band=0.1, floor=0.02),
        st.floats(0.0, 1.0, **finite),
    ),
)


# ----------------------------------------------------------------------------------------------
# Checks


def _first_limit_sample(loop, t):
    """Index of the first logged sample with a joint within LIMIT_MARGIN of a limit (else len)."""
    q = loop.log("state")[1][:7]
    plant = loop.world.plant
    margin = np.minimum(
        q - plant.GetPositionLowerLimits()[:7, None], plant.GetPositionUpperLimits()[:7, None] - q
    ).min(axis=0)
    hits = np.nonzero(margin < LIMIT_MARGIN)[0]
    return int(hits[0]) if len(hits) else len(t)


def _check_bounds(loop, tank):
    """Finite everywhere, no fallback, torques within the limits, p_t ∈ [0, p̄_t]."""
    _, X = loop.log("state")
    _, torque = loop.log("torque")
    _, energy = loop.log("energy")
    _, beta = loop.log("beta")
    _, fallback = loop.log("fallback")
    for name, data in (("state", X), ("torque", torque), ("energy", energy), ("beta", beta)):
        assert np.all(np.isfinite(data)), f"non-finite {name}"
    assert fallback.max() == 0.0
    limits = loop.world.torque_limits[:, None]
    assert np.all(np.abs(torque) <= limits + 1e-9), np.abs(torque / limits).max()
    assert energy.min() >= 0.0 and energy.max() <= tank.capacity, (energy.min(), energy.max())
    assert beta.min() >= 0.0 and beta.max() <= 1.0


#: Cases the random search found exceeding the tolerance before the tank booked the realised
#: work (PA_DRAKE_HYPOTHESIS_EXAMPLES=1000 ... --hypothesis-seed=1, logged with
#: PA_DRAKE_HYPOTHESIS_LOG; docs/robustness.md): kept as explicit examples, run in every profile.
REGRESSION_CASES = [
    # seed 1, case 401: 1 J tank from empty, constant damping: β_r pumping in the low band
    # (44 mJ over the allowance with 0.26 J supplied)
    dict(
        force=[
            [
                "step",
                [3.413372030147305, -5.028649984817559, 5.952349018211323e-157],
                0.25393484326798593,
                0.35037288928420546,
            ],
            [
                "step",
                [3.066068811587046e-193, 2.8139341322780923e-257, 59.05798297595834],
                0.4683723178453204,
                0.5,
            ],
            [
                "step",
                [0.46968580277828603, -0.6919507994293032, 8.190533590663065e-158],
                0.128528095100614,
                0.051192659119992295,
            ],
            [
                "step",
                [1.5272846700310686e-193, 1.4016901533533947e-257, 29.41824126753662],
                0.25880967718797715,
                0.01,
            ],
        ],
        constant_damping=True,
        schedule={
            "knots": [0.0],
            "levels": [[0.48222237423493663, 0.18835264394301038, 0.8]],
            "ramps": True,
        },
        trajectory={
            "offset": [-1.2924504379213117e-127, 3.1313228939923835e-29, -0.021140214970168908],
            "amplitude": [0.022642674920438817, 3.262326838196212e-231, -0.04],
            "omega": 3.7969566885623696,
            "phase": 4.388750807980192,
        },
        tank={"capacity": 1.0, "initial_energy": 0.0, "band": 0.1, "floor": 0.02},
    ),
    # seed 1, case 318: paper tank drained to 0.03 J, scheduled damping, 23 J supplied (87 mJ over)
    dict(
        force=[
            [
                "ramp",
                [-5.85969024931393e-53, -1.3620170048656505e-209, -51.97778217696688],
                1.9702200009996095e-122,
                0.01,
            ],
            [
                "impulse",
                [-1.127345185557101e-54, -2.620383071036852e-211, -1.0],
                0.4342693197434863,
                0.007417058721184856,
            ],
            [
                "ramp",
                [-4.318176816228968e-269, 6.359704794876695, -21.821115281503268],
                0.3464728498905209,
                0.7423719105422597,
            ],
        ],
        constant_damping=False,
        schedule={
            "knots": [0.0, 0.2753393801345427, 0.7764143633164902, 0.7909480385379773],
            "levels": [
                [0.0, 0.2753393801345427, 0.0],
                [0.7909480385379773, 0.0, 0.7764143633164902],
                [0.0, 0.20350433145872066, 0.0],
                [0.9523551288742746, 0.14901044125953147, 0.7170843380799382],
            ],
            "ramps": True,
        },
        trajectory={
            "offset": [0.0, 0.0, 0.0],
            "amplitude": [0.0038753228606528273, -1.1754943508222875e-38, -0.00014995856896614392],
            "omega": 0.0,
            "phase": 0.0,
        },
        tank={"capacity": 10.0, "initial_energy": 0.026591281427727174, "band": 0.5, "floor": 0.1},
    ),
    # seed 1, case 896: paper tank from empty, scheduled damping (11 mJ over)
    dict(
        force=[
            [
                "ramp",
                [0.0, -0.001043026215153974, 23.017734152102566],
                6.572106839847443e-133,
                0.3439963825211407,
            ],
            ["step", [0.8993469536370675, 0.0, 0.0], 0.8, 0.2539310325390384],
            [
                "ramp",
                [22.9926366913655, 4.3602468161354386e-48, -1.9903878582223804e-142],
                0.7550573974988585,
                0.5616057322529513,
            ],
        ],
        constant_damping=False,
        schedule={
            "knots": [
                0.0,
                0.09031521784838009,
                0.32037308333176684,
                0.5063461562154848,
                0.6436318250132577,
            ],
            "levels": [
                [2.2250738585e-313, 1.401298464324817e-45, 2.225073858507203e-309],
                [0.5063461562154848, 0.6317211826584995, 1.9557301889677254e-09],
                [2.2250738585072014e-308, 3.196273703231634e-166, 0.49206527626332053],
                [0.3055445242479318, 0.9800880679734447, 0.5],
                [0.8327523212965009, 2.220446049250313e-16, 0.8993469536370675],
            ],
            "ramps": True,
        },
        trajectory={
            "offset": [5.1656965912186366e-34, 0.01577714727151324, 1.9557301889677254e-09],
            "amplitude": [0.030290480407775343, 0.001, 0.020037856695427778],
            "omega": 2.2075086498161505,
            "phase": 5.548169821105906,
        },
        tank={
            "capacity": 10.0,
            "initial_energy": 6.926748835199372e-202,
            "band": 0.5,
            "floor": 0.1,
        },
    ),
    # seed 1, case 476: 46 J flinging the arm into a joint limit at 2.85 m/s
    # (268 mJ over, after the impact)
    dict(
        force=[
            [
                "ramp",
                [5.529772958648273, 6.652443373917e-312, 23.40568999125514],
                0.007746241066407757,
                0.022497043701040755,
            ],
            [
                "ramp",
                [-39.065545303635865, 4.550292727914252e-307, 25.81502034100029],
                0.16229301311664845,
                0.1316727868534342,
            ],
            [
                "ramp",
                [-14.007046878335833, 1.631518594061801e-307, 14.657516455285721],
                0.09777822523672824,
                0.018917954658218532,
            ],
            ["ramp", [0.0, 0.0, 0.0], 0.4080027968869705, 0.7846452995834281],
        ],
        constant_damping=False,
        schedule={"knots": [0.0], "levels": [[0.0, 0.7828610634154445, 0.0]], "ramps": True},
        trajectory={
            "offset": [3.433724738457623e-236, 0.0, 0.0],
            "amplitude": [0.02407697216615419, 0.01602513638693348, -8.831764182109372e-147],
            "omega": 0.0,
            "phase": 0.0,
        },
        tank={"capacity": 10.0, "initial_energy": 0.0, "band": 0.5, "floor": 0.1},
    ),
]


def _example(case):
    return example(
        force=make_force(case["force"]),
        constant_damping=case["constant_damping"],
        schedule=make_schedule(**case["schedule"]),
        trajectory=make_smooth_trajectory(**case["trajectory"]),
        tank=TankParams(**case["tank"]),
    )


#: The first three exceeded the tolerance with the earlier tank booking (the sampled spring
#: power at the measurement, one tick before the force acts): a discrete-time energy source in
#: the tank's low band (docs/robustness.md). With the realised-work booking they pass.
def _regression_examples(test):
    for case in reversed(REGRESSION_CASES):
        test = _example(case)(test)
    return test


@SETTINGS
@_regression_examples
@given(
    force=force_profiles(),
    constant_damping=st.booleans(),
    schedule=stiffness_schedules(ramps=True),
    trajectory=trajectories(steps=False),
    tank=tanks,
)
def test_passivity_holds_for_any_operator_and_schedule(
    force, constant_damping, schedule, trajectory, tank
):
    params = CONSTANT_DAMPING if constant_damping else ImpedanceParams()
    position, _, _ = trajectory
    p_d = lambda t: HOME_TIP + position(t)  # noqa: E731
    loop = build_loop(
        stiffness=schedule, force=force, tank=tank, params=params, desired_position=p_d
    ).run(HORIZON)
    _check_bounds(loop, tank)
    t, V, supply, dissipation, allowance, energy, V_task = energy_balance(
        loop, schedule, desired_position=p_d, gravity_lag=True
    )
    residual = V - V[0] - supply + dissipation
    # Energy put through the arm so far: the person's work and what went through the tank.
    throughput = np.maximum.accumulate(np.abs(supply)) + np.concatenate(
        ([0.0], np.cumsum(np.abs(np.diff(energy))))
    )
    relative = RELATIVE_TOLERANCE * throughput
    tolerance = TOLERANCE + relative
    excess = residual - allowance
    margin = excess - tolerance
    logged_margin = excess - (1e-3 + relative)  # with the default tolerance
    _, torque = loop.log("torque")
    i = int(excess.argmax())
    _log_case(
        test="passivity",
        constant_damping=constant_damping,
        excess=excess.max(),
        margin=logged_margin.max(),
        t_excess=t[i],
        allowance_there=allowance[i],
        supply_there=supply[i],
        residual=residual.max(),
        allowance=allowance[-1],
        supply=np.abs(supply).max(),
        energy_min=energy.min(),
        energy_max=energy.max(),
        capacity=tank.capacity,
        torque_ratio=np.abs(torque / loop.world.torque_limits[:, None]).max(),
        force_max=max(np.linalg.norm(force(x)) for x in t[::10]),
        excess_off_limits=excess[: _first_limit_sample(loop, t)].max(initial=0.0),
        case=dict(
            force=force.spec,
            constant_damping=constant_damping,
            schedule=schedule.spec,
            trajectory=position.spec,
            tank=dataclasses.asdict(tank),
        ),
    )
    # Inequality (25) is a statement about the arm model (22), which has no joint limits: it
    # is checked up to the first sample at which a joint reaches its limit (the plant's limit
    # constraint then stops the arm within a tick, and its impulse and stored energy are not
    # in V; the bounds above are checked over the whole run).
    upto = _first_limit_sample(loop, t)
    assert np.all(margin[:upto] <= 0.0), (excess[:upto].max(), t[i], allowance[i], supply[i])
    assert np.all((V_task - V_task[0])[:upto] <= (supply + allowance + tolerance)[:upto])


@SETTINGS
@given(
    force=force_profiles(),
    steps=st.booleans(),
    data=st.data(),
    trajectory=trajectories(),
    tank=tanks,
)
def test_bounded_while_tracking_a_moving_reference(force, steps, data, trajectory, tank):
    schedule = data.draw(stiffness_schedules(ramps=not steps))
    params = CONSTANT_DAMPING if steps else ImpedanceParams()
    position, velocity, acceleration = trajectory
    loop = build_loop(
        stiffness=schedule,
        force=force,
        tank=tank,
        params=params,
        desired_position=lambda t: HOME_TIP + position(t),
        desired_velocity=velocity,
        desired_acceleration=acceleration,
    ).run(HORIZON)
    _check_bounds(loop, tank)
    # Bounded: the tool stays within reach of where it started (60 N for 0.8 s on the lightest
    # damping, d_p,min = 20 N·s/m, moves it at most F/d·T ≈ 2.4 m; measured far less).
    _, tool = loop.log("tool")
    reach = np.linalg.norm(tool - HOME_TIP[:, None], axis=0).max()
    _log_case(test="tracking", reach=reach)
    assert reach < 1.5
