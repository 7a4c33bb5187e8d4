"""Plots of a run in the layout of the paper's Fig. 3 (PNG files, matplotlib)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pa_drake.operator import intended_path
from pa_drake.scenario import AXES, PLANES, Scenario


def _save(fig, path):
    """Lay out (unless the figure has its own layout engine), write as PNG and close ``fig``;
    return ``path``."""
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _segment_windows(scenario: Scenario, t_end: float) -> list[tuple[float, float, str]]:
    """(start, stop, name) of each segment that starts by ``t_end``; name "i: shape ω rad/s"."""
    segs = scenario.segments
    out = []
    for i, seg in enumerate(segs):
        if seg.start > t_end:
            break
        stop = min(segs[i + 1].start, t_end) if i + 1 < len(segs) else t_end
        out.append((seg.start, stop, f"{i}: {seg.pattern.shape} {seg.pattern.frequency:g} rad/s"))
    return out


def _mark_segments(axs, windows, label_ax) -> None:
    """Shade every other segment window on each axis and name the windows above ``label_ax``."""
    for ax in axs:
        for j, (start, stop, _) in enumerate(windows):
            if j % 2:
                ax.axvspan(start, stop, color="0.93", lw=0, zorder=0)
    for start, stop, name in windows:
        label_ax.text(
            (start + stop) / 2,
            1.02,
            name,
            transform=label_ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=8,
        )


def _plot_intended_frequencies(ax, windows, scenario) -> None:
    """Each segment's intended ω as a dotted line over its own window (one legend entry)."""
    for j, (start, stop, _) in enumerate(windows):
        ax.hlines(
            scenario.segments[j].pattern.frequency,
            start,
            stop,
            colors="C3",
            lw=1.0,
            ls=":",
            label="intended ω" if j == 0 else None,
        )


def _plot_automation(ax, t, sig, releases) -> None:
    """κ, and a dotted line where the person let go in each segment."""
    ax.plot(t, sig["automation_level"][:, 0], color="C2", label="κ")
    for j, r in enumerate(releases):
        ax.axvline(r, color="C3", lw=0.8, ls=":", label="person lets go" if j == 0 else None)
    ax.set_ylim(-0.05, 1.05)
    ax.legend(loc="center right", fontsize=8)


def _releases(metrics: dict | None) -> list[float]:
    if not metrics:
        return []
    return [s["release_time"] for s in metrics["segments"] if s["release_time"] is not None]


def _plot_p_and_pd(axs, t, sig, axes_idx, labels):
    """One row per learned axis: the robot's p and the DMP's p_d."""
    for ax, k, label in zip(axs, axes_idx, labels, strict=False):
        ax.plot(t, sig["tool_position"][:, k], lw=1.0, label="p (robot)")
        ax.plot(t, sig["desired_position"][:, k], lw=1.0, ls="--", label="p_d (DMP)")
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize=8)


def plot_time_series(
    scenario: Scenario, sig: dict, path: Path, metrics: dict | None = None
) -> Path:
    """p and p_d per learned axis, Ω with every ω_i and the intended ω, κ (with the releases
    from ``metrics``), the estimated F_h against the person's force, the tank level p_t and β_r
    (Fig. 3a–e); segment windows shaded and named."""
    t = sig["time"]
    axes_idx = [int(a) for a in sig["learned_axes"]]
    n_rows = len(axes_idx) + 4
    fig, axs = plt.subplots(
        n_rows, 1, figsize=(11, 2.0 * n_rows + 0.3), sharex=True, layout="constrained"
    )
    windows = _segment_windows(scenario, t[-1])
    _plot_p_and_pd(axs, t, sig, axes_idx, [f"{AXES[k]} [m]" for k in axes_idx])
    ax = axs[len(axes_idx)]
    for i, k in enumerate(axes_idx):
        ax.plot(t, sig["frequencies"][:, i], lw=0.8, alpha=0.6, label=f"ω_{AXES[k]}")
    ax.plot(t, sig["common_frequency"][:, 0], lw=1.4, color="k", label="Ω = min ω_i")
    _plot_intended_frequencies(ax, windows, scenario)
    ax.set_ylabel("rad/s")
    ax.legend(loc="upper right", fontsize=8, ncol=4)
    _plot_automation(axs[len(axes_idx) + 1], t, sig, _releases(metrics))
    axs[len(axes_idx) + 1].set_ylabel("κ")
    ax = axs[len(axes_idx) + 2]
    ax.plot(
        t,
        np.linalg.norm(sig["external_force"], axis=1),
        lw=2.2,
        color="C0",
        alpha=0.45,
        label="‖F_h‖ estimated (joint torques)",
    )
    ax.plot(
        t,
        np.linalg.norm(sig["hand_force"], axis=1),
        lw=0.8,
        color="k",
        ls="--",
        label="‖F‖ applied by the person",
    )
    lam2 = scenario.task.role_allocation.lambda_2
    ax.axhline(lam2, color="C1", lw=0.8, ls="-.", label=f"λ₂ = {lam2:g} N")
    ax.set_ylabel("N")
    ax.legend(loc="upper right", fontsize=8)
    ax = axs[len(axes_idx) + 3]
    tank_line = ax.plot(t, sig["tank_energy"][:, 0], color="C4", label="p_t (tank level)")
    ax.set_ylabel("p_t [J]", color="C4")
    beta_ax = ax.twinx()
    beta_line = beta_ax.plot(t, sig["stiffness_scale"][:, 0], color="C5", lw=0.9, label="β_r")
    beta_ax.set_ylim(-0.05, 1.25)
    beta_ax.set_ylabel("β_r [-]", color="C5")
    ax.legend(tank_line + beta_line, ["p_t (tank level)", "β_r"], loc="lower right", fontsize=8)
    ax.set_xlabel("time [s]")
    _mark_segments(axs, windows, axs[0])
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.align_ylabels(list(axs))
    return _save(fig, path)


def _draw_segment_paths(ax, scenario, sig, s, labelled):
    """One segment in its plane: intended curve, guided path, autonomous path; returns the
    plane's two axis names."""
    t, pos, grip = sig["time"], sig["tool_position"], sig["grip"][:, 0]
    seg = scenario.segments[s["index"]]
    stop = (
        scenario.segments[s["index"] + 1].start
        if s["index"] + 1 < len(scenario.segments)
        else t[-1]
    )
    path = intended_path(scenario, seg.pattern)
    curve = path.plane_coordinates(path.closed_curve(512))
    uv = path.plane_coordinates(pos)
    ax.plot(
        np.r_[curve[:, 0], curve[0, 0]],
        np.r_[curve[:, 1], curve[0, 1]],
        "k--",
        lw=1,
        label="intended" if labelled else None,
    )
    demo = (t >= seg.start) & (t <= stop) & (grip > 0)
    ax.plot(
        uv[demo, 0],
        uv[demo, 1],
        lw=0.6,
        alpha=0.6,
        color="C0",
        label="guided" if labelled else None,
    )
    if s["release_time"] is not None:
        auto = (t >= s["release_time"]) & (t <= stop)
        ax.plot(
            uv[auto, 0], uv[auto, 1], lw=1.0, color="C3", label="autonomous" if labelled else None
        )
    if seg.pattern.plane == "surface":
        return "u (surface)", "v (surface)"
    u, v = PLANES[seg.pattern.plane]
    return AXES[u], AXES[v]


def plot_paths(scenario: Scenario, sig: dict, metrics: dict, path: Path) -> Path:
    """Per segment: the intended curve, the demonstrated and the autonomous path (Fig. 3f–i)."""
    segs = metrics["segments"]
    n = max(1, len(segs))
    fig, axs = plt.subplots(1, n, figsize=(4.2 * n, 4.2), squeeze=False)
    for j, s in enumerate(segs):
        ax = axs[0, j]
        seg = scenario.segments[s["index"]]
        u, v = _draw_segment_paths(ax, scenario, sig, s, labelled=True)
        rms = s["autonomous_path_rms"]
        title = f"{s['index']}: {s['shape']} {seg.pattern.frequency:g} rad/s"
        if rms is not None:
            title += f"\nRMS {rms * 1e3:.1f} mm, Ω {s['learned_frequency']:.3f}"
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(f"{u} [m]")
        ax.set_ylabel(f"{v} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    return _save(fig, path)


def plot_wiping(scenario: Scenario, sig: dict, metrics: dict, path: Path) -> Path:
    """The wiping task in the layout of Fig. 4: p and p_d per learned axis, Ω, κ, the in-plane
    F_h (friction shows there once the person lets go) against the person's force, the normal
    force against its set-point, and the path on the table."""
    if scenario.table is None:
        raise ValueError("plot_wiping: the scenario has no table")
    table = scenario.table
    t = sig["time"]
    axes_idx = [int(a) for a in sig["learned_axes"]]
    force_axis = scenario.task.force_axis_index()
    plane = [k for k in range(3) if k != force_axis]
    n_rows = len(axes_idx) + 4
    fig = plt.figure(figsize=(15, 1.9 * n_rows + 0.3))
    grid = fig.add_gridspec(n_rows, 3)
    axs = [fig.add_subplot(grid[0, :2])]
    axs += [fig.add_subplot(grid[r, :2], sharex=axs[0]) for r in range(1, n_rows)]
    windows = _segment_windows(scenario, t[-1])
    letters = iter("abcdefghij")
    _plot_p_and_pd(axs, t, sig, axes_idx, [f"({next(letters)}) {AXES[k]} [m]" for k in axes_idx])
    ax = axs[len(axes_idx)]
    ax.plot(t, sig["common_frequency"][:, 0], color="k", lw=1.2, label="Ω")
    _plot_intended_frequencies(ax, windows, scenario)
    ax.set_ylabel(f"({next(letters)}) Ω [rad/s]")
    ax.legend(loc="upper right", fontsize=8)
    _plot_automation(axs[len(axes_idx) + 1], t, sig, _releases(metrics))
    axs[len(axes_idx) + 1].set_ylabel(f"({next(letters)}) κ")
    ax = axs[len(axes_idx) + 2]
    for i, k in enumerate(plane):
        ax.plot(
            t, sig["external_force"][:, k], lw=0.9, color=f"C{i}", label=f"F_h,{AXES[k]} estimated"
        )
        ax.plot(
            t,
            sig["hand_force"][:, k],
            lw=0.8,
            ls="--",
            color=f"C{i + 2}",
            label=f"person's force, {AXES[k]}",
        )
    ax.set_ylabel(f"({next(letters)}) in-plane F_h [N]")
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    ax = axs[len(axes_idx) + 3]
    normal = np.asarray(table.unit_normal())
    ax.plot(t, sig["normal_force"][:, 0], lw=0.9, label="f_n estimated (F_h along n)")
    ax.plot(
        t, sig["surface_contact_force"] @ normal, lw=0.7, alpha=0.7, label="contact force (plant)"
    )
    ax.plot(t, sig["set_point"][:, 0], color="k", lw=0.8, ls="--", label="f_sp")
    ax.plot(t, sig["force_feedforward"] @ normal, lw=0.6, alpha=0.6, label="F_f (command)")
    ax.set_ylabel(f"({next(letters)}) normal [N]")
    ax.legend(loc="lower right", fontsize=7, ncol=2)
    ax.set_xlabel("time [s]")
    _mark_segments(axs, windows, axs[0])
    for ax in axs:
        ax.grid(alpha=0.3)
    for ax in axs[:-1]:
        plt.setp(ax.get_xticklabels(), visible=False)

    ax = fig.add_subplot(grid[: max(2, n_rows // 2), 2])
    for s in metrics["segments"]:
        u, v = _draw_segment_paths(ax, scenario, sig, s, labelled=s["index"] == 0)
        ax.set_xlabel(f"{u} [m]")
        ax.set_ylabel(f"{v} [m]")
    title = f"({next(letters)}) path on the table"
    if metrics.get("autonomous_path_rms") is not None:
        title += (
            f"\nautonomous RMS {metrics['autonomous_path_rms'] * 1e3:.1f} mm; normal "
            f"force {metrics['normal_force_mean']:.2f} ± "
            f"{metrics['normal_force_rms_error']:.2f} N"
        )
    ax.set_title(title, fontsize=9)
    _fit_to_data(ax)
    ax.set_aspect("equal", adjustable="box", anchor="N")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    return _save(fig, path)


def _fit_to_data(ax, margin: float = 0.08) -> None:
    """Limits of ``ax`` to the extent of its lines plus ``margin`` of the larger span."""
    xy = np.vstack([line.get_xydata() for line in ax.get_lines()])
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = margin * float((hi - lo).max())
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)


def write_plots(scenario: Scenario, sig: dict, metrics: dict, out_dir: Path) -> list[Path]:
    """Write time_series.png, paths.png and, for a force-controlled task, wiping.png."""
    out_dir = Path(out_dir)
    files = [
        plot_time_series(scenario, sig, out_dir / "time_series.png", metrics),
        plot_paths(scenario, sig, metrics, out_dir / "paths.png"),
    ]
    if scenario.task.force_controlled_axis and "normal_force" in sig:
        files.append(plot_wiping(scenario, sig, metrics, out_dir / "wiping.png"))
    return files
