"""Score rows: a model's samples and the copy and re-cut baselines scored against the clip
(trainer.motion.metrics.score), and the rows as a text table. The eval command prints them and
the evaluate command keeps them.
"""
from __future__ import annotations

from typing import Callable

from tqdm import tqdm

from ..motion.metrics import score
from ..motion.motion import Motion
from .baselines import copy_baseline, recut_baseline

# (key, column title, format) in table order
COLUMNS = [
    ("coverage", "cov", "{:.3f}"),
    ("global_diversity", "gdiv", "{:.4f}"),
    ("local_diversity", "ldiv", "{:.4f}"),
    ("jitter_ratio", "jitter", "{:.2f}"),
    ("skate_ratio", "skate", "{:.2f}"),
    ("reproduction_score", "repro", "{:.3f}"),
    ("diversity_score", "div", "{:.3f}"),
    ("harmonic_mean", "HM", "{:.3f}"),
    ("coverage_union", "cov∪", "{:.3f}"),
]

Generator = Callable[[int, int], list[Motion]]  # (n, frames) -> n motions

# The quality goal against the peer (issue 14): per-sample coverage at least min(COVERAGE_CAP, the
# peer's), global diversity at least the peer's, jitter ratio at most MAX_JITTER.
COVERAGE_CAP = 0.95
MAX_JITTER = 1.2


def goal_misses(ours: dict, peer: dict) -> list[str]:
    """The parts of the goal a score row misses against the peer's row on the same clip and
    length ([] = the goal is met), each as a short phrase with both numbers."""
    out = []
    need = min(COVERAGE_CAP, peer["coverage"])
    if ours["coverage"] < need:
        out.append(f"coverage {ours['coverage']:.3f} < {need:.3f}")
    if ours["global_diversity"] < peer["global_diversity"]:
        out.append(f"gdiv {ours['global_diversity']:.4f} < {peer['global_diversity']:.4f}")
    if ours["jitter_ratio"] > MAX_JITTER:
        out.append(f"jitter {ours['jitter_ratio']:.2f} > {MAX_JITTER:g}")
    return out


def evaluate(motion: Motion, generate: Generator | None, n: int, seed: int = 0, baselines: bool = False,
             factors: tuple[int, ...] = (1, 2), progress: bool = True) -> list[dict]:
    """Score rows: {"name", "length" ("1x"...), "frames", metric: value ...}.

    motion: the input at the model's frame rate. generate(n, frames) gives the model's samples
    (None: baselines only). Baselines: copy at 1x (a copy has the input's length), re-cut at
    every factor."""
    jobs: list[tuple[str, int, Callable[[], list[Motion]]]] = []
    F = motion.num_frames
    for f in factors:
        if generate is not None:
            jobs.append(("model", f, lambda f=f: generate(n, f * F)))
    if baselines:
        jobs.append(("copy", 1, lambda: copy_baseline(motion, n)))
        for f in factors:
            jobs.append(("recut", f, lambda f=f: recut_baseline(motion, n, seed=seed, frames=f * F)))
    rows = []
    bar = tqdm(jobs, desc="eval", unit="set", disable=not progress)
    for name, f, make in bar:
        bar.set_postfix_str(f"{name} {f}x")
        samples = make()
        rows.append({"name": name, "length": f"{f}x", "frames": samples[0].num_frames, **score(motion, samples)})
    return rows


def cell(value, fmt: str) -> str:
    """A score formatted for a table; "-" for a score that is undefined on this clip (None or nan:
    e.g. the skate ratio of a clip whose feet never touch the ground)."""
    return "-" if value is None or value != value else fmt.format(value)


def finite(obj):
    """obj with every nan or infinite float replaced by None (JSON has no nan)."""
    if isinstance(obj, float):
        return obj if obj == obj and abs(obj) != float("inf") else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def format_table(rows: list[dict]) -> str:
    """The rows as a fixed-width text table, one line per row."""
    head = ["what", "len", "frames"] + [title for _, title, _ in COLUMNS]
    body = [[r["name"], r["length"], str(r["frames"])] + [cell(r[k], fmt) for k, _, fmt in COLUMNS] for r in rows]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]
    line = lambda cells: "  ".join(c.rjust(w) if i >= 2 else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths)))
    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(b) for b in body])
