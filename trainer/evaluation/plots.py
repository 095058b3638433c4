"""Figures of the evaluation (docs/evaluation/*.png), drawn with matplotlib's Agg backend.

Each function takes plain numbers (or Motions, for the filmstrip) and writes one PNG
atomically; none of them computes a metric.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..io_utils import atomic_write_bytes

MARKERS = "osD^vP*X<>"


def _figure(*args, **kw):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.subplots(*args, **kw)


def _save(plt, fig, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def against_peer(pairs: list[tuple[str, tuple[float, float], tuple[float, float]]], path: Path, title: str = "") -> None:
    """Coverage (y) against global diversity (x) per clip, Herd and the peer: pairs are (clip,
    (Herd's gdiv, cov), (the peer's gdiv, cov)); a grey line joins a clip's two points, a dot is
    Herd, a cross the peer. Up and to the right of its cross, Herd beats the peer on both."""
    plt, (fig, ax) = _figure(figsize=(8, 5.5))
    cmap = plt.get_cmap("tab20")
    for i, (clip, (hx, hy), (gx, gy)) in enumerate(pairs):
        c = cmap(i % cmap.N)
        ax.plot([gx, hx], [gy, hy], color="0.7", linewidth=0.8, zorder=1)
        ax.scatter([hx], [hy], color=c, marker="o", s=50, edgecolor="black", linewidth=0.4, zorder=2, label=clip)
        ax.scatter([gx], [gy], color=c, marker="x", s=50, linewidth=1.6, zorder=2)
    ax.scatter([], [], color="white", edgecolor="black", marker="o", label="Herd (dot)")
    ax.scatter([], [], color="black", marker="x", label="GenMM (cross)")
    _finish_coverage_axes(plt, fig, ax, path, title)


def coverage_vs_diversity(points: list[tuple[str, str, float, float]], path: Path, title: str = "") -> None:
    """Scatter of coverage (y) against global diversity (x). points: (config, clip, global_diversity,
    coverage); one colour per config, one marker per clip."""
    plt, (fig, ax) = _figure(figsize=(7.5, 5))
    configs = list(dict.fromkeys(p[0] for p in points))
    clips = list(dict.fromkeys(p[1] for p in points))
    cmap = plt.get_cmap("tab10" if len(configs) <= 10 else "tab20")
    for i, cfg in enumerate(configs):
        for j, clip in enumerate(clips):
            xy = [(p[2], p[3]) for p in points if p[0] == cfg and p[1] == clip]
            if xy:
                x, y = zip(*xy)
                ax.scatter(x, y, color=cmap(i % cmap.N), marker=MARKERS[j % len(MARKERS)], s=46,
                           edgecolor="black", linewidth=0.4)
    for i, cfg in enumerate(configs):
        ax.scatter([], [], color=cmap(i % cmap.N), marker="s", label=cfg)
    for j, clip in enumerate(clips):
        ax.scatter([], [], color="white", edgecolor="black", marker=MARKERS[j % len(MARKERS)], label=clip)
    _finish_coverage_axes(plt, fig, ax, path, title)


def _finish_coverage_axes(plt, fig, ax, path: Path, title: str) -> None:
    """Labels, limits, grid, title and legend of a coverage-against-global-diversity plot; saves it."""
    ax.set_xlabel("global diversity (patched nearest neighbour cost per frame, rest sizes)")
    ax.set_ylabel("coverage (per sample, averaged)")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    _save(plt, fig, path)


def loss_curves(curves: dict[str, dict[str, list]], path: Path) -> None:
    """Training loss against step, one panel per clip (two columns), one colour per run label
    across panels and one legend. curves: {clip: {run label: [[step, seconds, loss], ...]}}; the
    first label of each clip is drawn thicker; both axes are logarithmic."""
    labels = list(dict.fromkeys(k for runs in curves.values() for k in runs))
    n = max(1, len(curves))
    cols = min(2, n)
    rows = (n + cols - 1) // cols
    plt, (fig, axes) = _figure(rows, cols, figsize=(5.2 * cols, 3.3 * rows), squeeze=False)
    cmap = plt.get_cmap("tab10" if len(labels) <= 10 else "tab20")
    for k, (ax, (clip, runs)) in enumerate(zip(axes.flat, curves.items())):
        for i, (label, data) in enumerate(runs.items()):
            if data:
                r = np.asarray(data, dtype=float)
                ax.plot(r[:, 0], r[:, 2], color=cmap(labels.index(label) % cmap.N), linewidth=1.8 if i == 0 else 0.9,
                        label=label)
        ax.set_xscale("log")  # short ablation runs and long main runs on one axis
        ax.set_yscale("log")
        ax.set_title(clip, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        if k % cols == 0:
            ax.set_ylabel("x0 MSE (normalised features)", fontsize=8)
        if k // cols == rows - 1:
            ax.set_xlabel("step")
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    handles = [plt.Line2D([], [], color=cmap(i % cmap.N)) for i in range(len(labels))]
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=7, bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.04 + 0.03 * ((len(labels) - 1) // 4), 1, 1))
    _save(plt, fig, path)


def receptive_field(series: dict[str, list[tuple[int, float, float]]], path: Path) -> None:
    """Global diversity and coverage against the receptive field (frames), one line per clip.
    series: {clip: [(receptive field, global_diversity, coverage), ...]}."""
    plt, (fig, (a, b)) = _figure(1, 2, figsize=(9, 3.6))
    for j, (clip, pts) in enumerate(series.items()):
        pts = sorted(pts)
        rf, gd, cov = zip(*pts)
        a.plot(rf, gd, marker=MARKERS[j % len(MARKERS)], label=clip)
        b.plot(rf, cov, marker=MARKERS[j % len(MARKERS)], label=clip)
    for ax, name in ((a, "global diversity"), (b, "coverage")):
        ax.set_xlabel("receptive field (frames)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    b.legend(fontsize=7)
    _save(plt, fig, path)


def heading_frame_positions(motion, up_axis: int, heading_axis: np.ndarray) -> np.ndarray:
    """FK joint and End Site positions, per frame with the root moved to the origin on the ground
    plane and turned to face forward0, in rest sizes: (F, K, 3) world axes."""
    from ..motion.features import heading_angle, up_rotation
    from ..motion.fk import end_site_positions, fk
    from ..motion.motion import local_transforms

    trans, rots = local_transforms(motion)
    pos, glob = fk(motion.skeleton.parents, trans, rots)
    pos = np.concatenate([pos, end_site_positions(motion.skeleton, pos, glob)], axis=1)
    theta = heading_angle(glob[:, 0], heading_axis, up_axis)
    ground = pos[:, :1].copy()
    ground[..., up_axis] = 0.0
    return np.einsum("fab,fkb->fka", up_rotation(up_axis, -theta), pos - ground) / motion.skeleton.rest_size()


def view_axis(p: np.ndarray, up_axis: int) -> np.ndarray:
    """(3,) the horizontal axis to draw against up: forward0 or side (up x forward0) of the heading
    frame, whichever the poses p (F, K, 3) spread along more (the view that hides the least)."""
    from ..motion.features import FORWARD0

    fwd = FORWARD0[up_axis]
    side = np.cross(np.eye(3)[up_axis], fwd)
    return fwd if (p @ fwd).std() >= (p @ side).std() else side


def bones(skeleton) -> list[tuple[int, int]]:
    """(parent, child) index pairs into heading_frame_positions' points: joints, then End Sites."""
    J = skeleton.num_joints
    out = [(int(p), j) for j, p in enumerate(skeleton.parents) if p >= 0]
    ep, _ = skeleton.end_site_list()
    return out + [(int(p), J + e) for e, p in enumerate(ep)]


def filmstrip(rows: list[tuple[str, object]], path: Path, frames: int = 8, title: str = "") -> None:
    """Poses of several motions of one skeleton, one motion per row, `frames` evenly spaced frames
    per row, drawn from FK positions root-centred in the heading frame and seen along its forward
    or side axis (view_axis of the input). rows: (label, Motion); the first row's motion (the
    input) sets the up, heading and view axes."""
    from ..motion.features import detect_up_axis
    from ..motion.metrics import root_heading_axis

    up = detect_up_axis(rows[0][1])
    axis = root_heading_axis(rows[0][1], up)
    frames3 = [heading_frame_positions(m, up, axis) for _, m in rows]
    h = view_axis(frames3[0], up)
    views = [np.stack([p @ h, p[..., up]], axis=-1) for p in frames3]  # (F, K, 2): across, up
    allp = np.concatenate([v.reshape(-1, 2) for v in views])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.05 * (hi - lo).max()
    pairs = bones(rows[0][1].skeleton)
    plt, (fig, axes) = _figure(len(rows), frames, figsize=(1.6 * frames, 1.7 * len(rows)), squeeze=False)
    for r, ((label, m), v) in enumerate(zip(rows, views)):
        idx = np.linspace(0, m.num_frames - 1, frames).round().astype(int)
        for c, f in enumerate(idx):
            ax = axes[r, c]
            for a, b in pairs:
                ax.plot(v[f, [a, b], 0], v[f, [a, b], 1], color="tab:blue", linewidth=1.0)
            ax.scatter(v[f, :, 0], v[f, :, 1], s=2, color="black")
            ax.axhline(0.0, color="0.7", linewidth=0.6)
            ax.set_xlim(lo[0] - pad, hi[0] + pad)
            ax.set_ylim(min(lo[1], 0.0) - pad, hi[1] + pad)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(f"frame {f}", fontsize=7)
        axes[r, 0].set_ylabel(label, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    _save(plt, fig, path)
