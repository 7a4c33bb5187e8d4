"""Plots of a run in the layout of the paper's Fig. 3 (PNG files, matplotlib)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from pa_drake.operator import IntendedPath
from pa_drake.scenario import AXES, PLANES, Scenario


def _save(fig, path):
    """Lay out, write as PNG and close ``fig``; return ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _shade_segments(ax, scenario, t_end):
    for _i, seg in enumerate(scenario.segments):
        if seg.start <= t_end:
            ax.axvline(seg.start, color="0.6", lw=0.8, ls=":")


def _plot_p_and_pd(axs, t, sig, axes_idx, labels):
    """One row per learned axis: the robot's p and the DMP's p_d."""
    for ax, k, label in zip(axs, axes_idx, labels, strict=False):
        ax.plot(t, sig["tool_position"][:, k], lw=1.0, label="p (robot)")
        ax.plot(t, sig["desired_position"][:, k], lw=1.0, ls="--", label="p_d (DMP)")
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize=8)


def plot_time_series(scenario: Scenario, sig: dict, path: Path) -> Path:
    """p and p_d per learned axis, Ω (and every ω_i), κ, ‖F_h‖, tank energy (Fig. 3a–e)."""
    t = sig["time"]
    axes_idx = [int(a) for a in sig["learned_axes"]]
    n_rows = len(axes_idx) + 4
    fig, axs = plt.subplots(n_rows, 1, figsize=(11, 2.0 * n_rows), sharex=True)
    _plot_p_and_pd(axs, t, sig, axes_idx, [f"{AXES[k]} [m]" for k in axes_idx])
    ax = axs[len(axes_idx)]
    for i, k in enumerate(axes_idx):
        ax.plot(t, sig["frequencies"][:, i], lw=0.8, alpha=0.6, label=f"ω_{AXES[k]}")
    ax.plot(t, sig["common_frequency"][:, 0], lw=1.4, color="k", label="Ω = min ω_i")
    for seg in scenario.segments:
        ax.hlines(seg.pattern.frequency, seg.start, t[-1], colors="C3", lw=0.6, ls=":")
    ax.set_ylabel("rad/s")
    ax.legend(loc="upper right", fontsize=8, ncol=4)
    ax = axs[len(axes_idx) + 1]
    ax.plot(t, sig["automation_level"][:, 0], color="C2")
    ax.set_ylabel("κ")
    ax.set_ylim(-0.05, 1.05)
    ax = axs[len(axes_idx) + 2]
    ax.plot(t, np.linalg.norm(sig["external_force"], axis=1), lw=0.9, label="‖F_h‖ estimated")
    ax.plot(
        t,
        np.linalg.norm(sig["hand_force"], axis=1),
        lw=0.7,
        alpha=0.7,
        label="‖F‖ applied by the person",
    )
    ax.set_ylabel("N")
    ax.legend(loc="upper right", fontsize=8)
    ax = axs[len(axes_idx) + 3]
    ax.plot(t, sig["tank_energy"][:, 0], color="C4", label="p_t")
    ax.plot(t, sig["stiffness_scale"][:, 0], color="C5", lw=0.8, label="β_r")
    ax.set_ylabel("J / -")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("time [s]")
    for ax in axs:
        _shade_segments(ax, scenario, t[-1])
        ax.grid(alpha=0.3)
    return _save(fig, path)


def _draw_segment_paths(ax, scenario, sig, s, labelled):
    """One segment in its plane: intended curve, guided path, autonomous path; returns (u, v)."""
    t, pos, grip = sig["time"], sig["tool_position"], sig["grip"][:, 0]
    seg = scenario.segments[s["index"]]
    stop = (
        scenario.segments[s["index"] + 1].start
        if s["index"] + 1 < len(scenario.segments)
        else t[-1]
    )
    u, v = PLANES[seg.pattern.plane]
    curve = IntendedPath(seg.pattern).closed_curve(512)
    ax.plot(
        np.r_[curve[:, u], curve[0, u]],
        np.r_[curve[:, v], curve[0, v]],
        "k--",
        lw=1,
        label="intended" if labelled else None,
    )
    demo = (t >= seg.start) & (t <= stop) & (grip > 0)
    ax.plot(
        pos[demo, u],
        pos[demo, v],
        lw=0.6,
        alpha=0.6,
        color="C0",
        label="guided" if labelled else None,
    )
    if s["release_time"] is not None:
        auto = (t >= s["release_time"]) & (t <= stop)
        ax.plot(
            pos[auto, u], pos[auto, v], lw=1.0, color="C3", label="autonomous" if labelled else None
        )
    return u, v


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
        ax.set_xlabel(f"{AXES[u]} [m]")
        ax.set_ylabel(f"{AXES[v]} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    return _save(fig, path)


def plot_wiping(scenario: Scenario, sig: dict, metrics: dict, path: Path) -> Path:
    """The wiping task in the layout of Fig. 4: p and p_d per learned axis, Ω, κ, the in-plane
    F_h (friction shows there once the person lets go), the normal force against its set-point,
    and the path on the table."""
    if scenario.table is None:
        raise ValueError("plot_wiping: the scenario has no table")
    table = scenario.table
    t = sig["time"]
    axes_idx = [int(a) for a in sig["learned_axes"]]
    force_axis = scenario.task.force_axis_index()
    plane = [k for k in range(3) if k != force_axis]
    n_rows = len(axes_idx) + 4
    fig = plt.figure(figsize=(15, 1.9 * n_rows))
    grid = fig.add_gridspec(n_rows, 3)
    axs = [fig.add_subplot(grid[0, :2])]
    axs += [fig.add_subplot(grid[r, :2], sharex=axs[0]) for r in range(1, n_rows)]
    letters = iter("abcdefghij")
    _plot_p_and_pd(axs, t, sig, axes_idx, [f"({next(letters)}) {AXES[k]} [m]" for k in axes_idx])
    ax = axs[len(axes_idx)]
    ax.plot(t, sig["common_frequency"][:, 0], color="k", lw=1.2, label="Ω")
    for seg in scenario.segments:
        ax.hlines(
            seg.pattern.frequency, seg.start, t[-1], colors="C3", lw=0.6, ls=":", label="intended"
        )
    ax.set_ylabel(f"({next(letters)}) Ω [rad/s]")
    ax.legend(loc="upper right", fontsize=8)
    ax = axs[len(axes_idx) + 1]
    ax.plot(t, sig["automation_level"][:, 0], color="C2")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel(f"({next(letters)}) κ")
    ax = axs[len(axes_idx) + 2]
    for i, k in enumerate(plane):
        ax.plot(
            t, sig["external_force"][:, k], lw=0.8, color=f"C{i}", label=f"F_h,{AXES[k]} estimated"
        )
        ax.plot(
            t, sig["hand_force"][:, k], lw=0.6, ls=":", color=f"C{i}", label=f"person, {AXES[k]}"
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
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    ax.set_xlabel("time [s]")
    for ax in axs:
        _shade_segments(ax, scenario, t[-1])
        for s in metrics["segments"]:
            if s["release_time"] is not None:
                ax.axvline(s["release_time"], color="C3", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
    for ax in axs[:-1]:
        plt.setp(ax.get_xticklabels(), visible=False)

    ax = fig.add_subplot(grid[:, 2])
    for s in metrics["segments"]:
        u, v = _draw_segment_paths(ax, scenario, sig, s, labelled=s["index"] == 0)
        ax.set_xlabel(f"{AXES[u]} [m]")
        ax.set_ylabel(f"{AXES[v]} [m]")
    title = f"({next(letters)}) path on the table"
    if metrics.get("autonomous_path_rms") is not None:
        title += (
            f"\nautonomous RMS {metrics['autonomous_path_rms'] * 1e3:.1f} mm; normal "
            f"force {metrics['normal_force_mean']:.2f} ± "
            f"{metrics['normal_force_rms_error']:.2f} N"
        )
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    return _save(fig, path)


def write_plots(scenario: Scenario, sig: dict, metrics: dict, out_dir: Path) -> list[Path]:
    """Write time_series.png, paths.png and, for a force-controlled task, wiping.png."""
    out_dir = Path(out_dir)
    files = [
        plot_time_series(scenario, sig, out_dir / "time_series.png"),
        plot_paths(scenario, sig, metrics, out_dir / "paths.png"),
    ]
    if scenario.task.force_controlled_axis and "normal_force" in sig:
        files.append(plot_wiping(scenario, sig, metrics, out_dir / "wiping.png"))
    return files
