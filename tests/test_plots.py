"""The run plots say what they show: every line in a legend, segment windows named, β_r on its
own axis, the estimated and the applied force told apart, the wiping path panel sized to its data.

Signals are synthesised on the shipped scenarios' segments (the plots only read them), so no
simulation runs here.
"""

from pathlib import Path

import matplotlib.collections
import matplotlib.colors
import matplotlib.lines
import numpy as np
import pytest

from pa_drake import plots
from pa_drake.scenario import PLANES, load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _signals(scenario, dt=0.02, force_controlled=False):
    """Plausible signals over the scenario: the tool on each segment's circle, κ ramping to 1
    in each segment, the person's force fading, the tank filling, β_r dipping once."""
    t = np.arange(0.0, scenario.duration + dt / 2, dt)
    n = len(t)
    pos = np.zeros((n, 3))
    kappa = np.zeros(n)
    seg_of = np.zeros(n, dtype=int)
    for i, seg in enumerate(scenario.segments):
        seg_of[t >= seg.start] = i
    for i, seg in enumerate(scenario.segments):
        m = seg_of == i
        u, v = PLANES[seg.pattern.plane]
        phase = seg.pattern.frequency * (t[m] - seg.start)
        pos[m] = seg.pattern.center
        pos[m, u] += seg.pattern.size[0] * np.cos(phase)
        pos[m, v] += seg.pattern.size[1] * np.sin(phase)
        kappa[m] = np.clip((t[m] - seg.start) / 10.0, 0.0, 1.0)
    hand = np.zeros((n, 3))
    hand[:, 0] = 8.0 * (1.0 - kappa) * np.sin(3.0 * t)
    estimate = hand + 0.3 * np.sin(7.0 * t)[:, None]
    sig = {
        "time": t,
        "learned_axes": np.array([0, 1]),
        "tool_position": pos,
        "desired_position": pos + 0.002,
        "frequencies": np.stack([np.full(n, 2.0), np.full(n, 2.2)], axis=1),
        "common_frequency": np.full((n, 1), 2.0),
        "automation_level": kappa[:, None],
        "external_force": estimate,
        "hand_force": hand,
        "tank_energy": (5.0 + 5.0 * t / t[-1])[:, None],
        "stiffness_scale": np.where((t > 3.0) & (t < 4.0), 0.5, 1.0)[:, None],
        "grip": (kappa < 1.0).astype(float)[:, None],
    }
    if force_controlled:
        sig["normal_force"] = np.full((n, 1), 10.0)
        sig["surface_contact_force"] = np.tile([0.0, 0.0, 10.0], (n, 1))
        sig["set_point"] = np.full((n, 1), 10.0)
        sig["force_feedforward"] = np.tile([0.0, 0.0, 10.0], (n, 1))
    return sig


def _metrics(scenario, sig, wiping=False):
    segs = []
    for i, seg in enumerate(scenario.segments):
        segs.append(
            dict(
                index=i,
                shape=seg.pattern.shape,
                release_time=seg.start + 12.0,
                autonomous_path_rms=0.0015,
                learned_frequency=seg.pattern.frequency,
            )
        )
    out = {"segments": segs}
    if wiping:
        out.update(autonomous_path_rms=0.0017, normal_force_mean=10.0, normal_force_rms_error=0.08)
    return out


@pytest.fixture
def captured(monkeypatch):
    """The figures the plot functions build, kept open instead of written."""
    figs = []

    def keep(fig, path):
        fig.canvas.draw()
        figs.append(fig)
        return path

    monkeypatch.setattr(plots, "_save", keep)
    yield figs
    for fig in figs:
        plots.plt.close(fig)


def _legend_labels(ax):
    legend = ax.get_legend()
    return [] if legend is None else [text.get_text() for text in legend.get_texts()]


def _color(artist):
    return tuple(matplotlib.colors.to_rgba_array(artist.get_color())[0])


def _assert_every_line_in_a_legend(fig):
    """Each labelled line is in the legend of its axes or of a twin sharing the same box; an
    unlabelled line repeats a labelled one there (same colour), e.g. one release per segment."""
    for ax in fig.axes:
        group = [a for a in fig.axes if a.get_position().bounds == ax.get_position().bounds]
        legend = {label for a in group for label in _legend_labels(a)}
        drawn = [
            artist
            for a in group
            for artist in [*a.get_lines(), *a.collections]
            if isinstance(artist, matplotlib.lines.Line2D | matplotlib.collections.LineCollection)
        ]
        labelled = [a for a in drawn if not a.get_label().startswith("_")]
        for artist in drawn:
            label = artist.get_label()
            if label.startswith("_"):
                assert any(_color(a) == _color(artist) for a in labelled), (
                    f"an unlabelled line on {ax.get_ylabel()!r}"
                )
            else:
                assert label in legend, f"{label!r} on {ax.get_ylabel()!r} is not in a legend"


@pytest.fixture
def free_space():
    scenario = load_scenario(ROOT / "sims" / "free_space.yaml")
    sig = _signals(scenario)
    return scenario, sig, _metrics(scenario, sig)


def test_time_series_every_line_in_a_legend(captured, free_space):
    scenario, sig, metrics = free_space
    plots.plot_time_series(scenario, sig, Path("unused.png"), metrics)
    (fig,) = captured
    _assert_every_line_in_a_legend(fig)


def test_time_series_segment_windows_are_named(captured, free_space):
    scenario, sig, metrics = free_space
    plots.plot_time_series(scenario, sig, Path("unused.png"), metrics)
    (fig,) = captured
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    for i, seg in enumerate(scenario.segments):
        assert any(t.startswith(f"{i}: {seg.pattern.shape}") for t in texts)


def test_time_series_intended_frequency_spans_its_own_segment(captured, free_space):
    scenario, sig, metrics = free_space
    plots.plot_time_series(scenario, sig, Path("unused.png"), metrics)
    (fig,) = captured
    (ax,) = [a for a in fig.axes if "intended ω" in _legend_labels(a)]
    segments = [s for c in ax.collections for s in c.get_segments()]
    starts = [seg.start for seg in scenario.segments]
    stops = [*starts[1:], scenario.duration]
    freqs = [s.pattern.frequency for s in scenario.segments]
    expected = sorted(zip(starts, stops, freqs, strict=True))
    drawn = sorted((s[0, 0], s[1, 0], s[0, 1]) for s in segments)
    np.testing.assert_allclose(drawn, expected)


def test_time_series_beta_r_has_its_own_axis(captured, free_space):
    scenario, sig, metrics = free_space
    plots.plot_time_series(scenario, sig, Path("unused.png"), metrics)
    (fig,) = captured
    owner = {line.get_label(): ax for ax in fig.axes for line in ax.get_lines()}
    tank, beta = owner["p_t (tank level)"], owner["β_r"]
    assert tank is not beta
    lo, hi = beta.get_ylim()
    assert -0.1 <= lo <= 0.0 and 1.0 <= hi <= 1.3  # β_r ∈ [0, 1] fills its axis
    lo, hi = tank.get_ylim()
    p_t = sig["tank_energy"][:, 0]
    assert (hi - lo) < 1.5 * (p_t.max() - p_t.min())  # p_t not squashed towards 0


def test_time_series_estimated_and_applied_force_told_apart(captured, free_space):
    scenario, sig, metrics = free_space
    plots.plot_time_series(scenario, sig, Path("unused.png"), metrics)
    (fig,) = captured
    (ax,) = [a for a in fig.axes if any("estimated" in s for s in _legend_labels(a))]
    lines = {line.get_label(): line for line in ax.get_lines()}
    est = next(v for k, v in lines.items() if k.startswith("‖F_h‖ estimated"))
    applied = next(v for k, v in lines.items() if "applied by the person" in k)
    assert est.get_linestyle() != applied.get_linestyle()
    assert est.get_color() != applied.get_color()


def test_paths_every_line_in_a_legend(captured, free_space):
    scenario, sig, metrics = free_space
    plots.plot_paths(scenario, sig, metrics, Path("unused.png"))
    (fig,) = captured
    _assert_every_line_in_a_legend(fig)


@pytest.fixture
def wiping():
    scenario = load_scenario(ROOT / "sims" / "wiping.yaml")
    sig = _signals(scenario, force_controlled=True)
    return scenario, sig, _metrics(scenario, sig, wiping=True)


def test_wiping_every_line_in_a_legend(captured, wiping):
    scenario, sig, metrics = wiping
    plots.plot_wiping(scenario, sig, metrics, Path("unused.png"))
    (fig,) = captured
    _assert_every_line_in_a_legend(fig)


def test_wiping_path_panel_is_sized_to_its_data(captured, wiping):
    scenario, sig, metrics = wiping
    plots.plot_wiping(scenario, sig, metrics, Path("unused.png"))
    (fig,) = captured
    (ax,) = [a for a in fig.axes if "path on the table" in a.get_title()]
    xy = np.vstack([line.get_xydata() for line in ax.get_lines()])
    span = xy.max(axis=0) - xy.min(axis=0)
    for lim, lo, hi, s in zip(
        (ax.get_xlim(), ax.get_ylim()), xy.min(axis=0), xy.max(axis=0), span, strict=True
    ):
        assert lim[0] <= lo and lim[1] >= hi  # all of the data shown
        assert (lim[1] - lim[0]) <= s + 0.2 * span.max()  # and little else
    # Equal scales on both axes: the box's aspect is the data's.
    width, height = ax.get_window_extent().width, ax.get_window_extent().height
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    assert width / height == pytest.approx((x1 - x0) / (y1 - y0), rel=0.02)
