"""Plots of a run in the layout of the paper's Fig. 3 (PNG files, matplotlib)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pa_drake.operator import IntendedPath  # noqa: E402
from pa_drake.scenario import AXES, PLANES, Scenario  # noqa: E402


def _shade_segments(ax, scenario, t_end):
    for i, seg in enumerate(scenario.segments):
        if seg.start <= t_end:
            ax.axvline(seg.start, color="0.6", lw=0.8, ls=":")


def plot_time_series(scenario: Scenario, sig: dict, path: Path) -> Path:
    """p and p_d per learned axis, Ω (and every ω_i), κ, ‖F_h‖, tank energy (Fig. 3a–e)."""
    t = sig["time"]
    axes_idx = [int(a) for a in sig["learned_axes"]]
    n_rows = len(axes_idx) + 4
    fig, axs = plt.subplots(n_rows, 1, figsize=(11, 2.0 * n_rows), sharex=True)
    for row, k in enumerate(axes_idx):
        ax = axs[row]
        ax.plot(t, sig["tool_position"][:, k], lw=1.0, label="p (robot)")
        ax.plot(t, sig["desired_position"][:, k], lw=1.0, ls="--", label="p_d (DMP)")
        ax.set_ylabel(f"{AXES[k]} [m]")
        ax.legend(loc="upper right", fontsize=8)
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
    ax.plot(t, np.linalg.norm(sig["hand_force"], axis=1), lw=0.7, alpha=0.7,
            label="‖F‖ applied by the person")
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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_paths(scenario: Scenario, sig: dict, metrics: dict, path: Path) -> Path:
    """Per segment: the intended curve, the demonstrated path and the autonomous path (Fig. 3f–i)."""
    t = sig["time"]
    pos = sig["tool_position"]
    grip = sig["grip"][:, 0]
    segs = metrics["segments"]
    n = max(1, len(segs))
    fig, axs = plt.subplots(1, n, figsize=(4.2 * n, 4.2), squeeze=False)
    for j, s in enumerate(segs):
        ax = axs[0, j]
        seg = scenario.segments[s["index"]]
        stop = (scenario.segments[s["index"] + 1].start
                if s["index"] + 1 < len(scenario.segments) else t[-1])
        u, v = PLANES[seg.pattern.plane]
        curve = IntendedPath(seg.pattern).closed_curve(512)
        ax.plot(np.r_[curve[:, u], curve[0, u]], np.r_[curve[:, v], curve[0, v]], "k--", lw=1,
                label="intended")
        demo = (t >= seg.start) & (t <= stop) & (grip > 0)
        ax.plot(pos[demo, u], pos[demo, v], lw=0.6, alpha=0.6, color="C0", label="guided")
        if s["release_time"] is not None:
            auto = (t >= s["release_time"]) & (t <= stop)
            ax.plot(pos[auto, u], pos[auto, v], lw=1.0, color="C3", label="autonomous")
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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(scenario: Scenario, sig: dict, metrics: dict, out_dir: Path) -> list[Path]:
    out_dir = Path(out_dir)
    return [plot_time_series(scenario, sig, out_dir / "time_series.png"),
            plot_paths(scenario, sig, metrics, out_dir / "paths.png")]
