"""docs/footlock.md from the rows of trainer/evaluation/footlock_eval.py: tables only, every number
measured by that run."""
from __future__ import annotations

import math
import time
from pathlib import Path

from ..io_utils import atomic_write_text
from ..motion.footlock import LEASH
from .evaluate import TUNED_CLIPS

# The bars (issue 17): skate <= 1.2, coverage down by at most 0.02, global diversity down by
# at most 5 %, jitter <= 1.2, and no deeper below the ground than the samples were before locking.
SKATE_MAX, COVERAGE_DROP, DIVERSITY_DROP, JITTER_MAX = 1.2, 0.02, 0.05, 1.2


def _f(v: float, digits: int = 2) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def misses(before: dict, after: dict) -> list[str]:
    """The bars a locked result misses, as short phrases (empty: all met)."""
    out = []
    if not math.isnan(after["skate_ratio"]) and after["skate_ratio"] > SKATE_MAX:
        out.append(f"skate {after['skate_ratio']:.2f} > {SKATE_MAX}")
    if after["coverage"] < before["coverage"] - COVERAGE_DROP:
        out.append(f"coverage -{before['coverage'] - after['coverage']:.3f}")
    if after["global_diversity"] < (1 - DIVERSITY_DROP) * before["global_diversity"]:
        out.append(f"gdiv -{100 * (1 - after['global_diversity'] / before['global_diversity']):.0f}%")
    if after["jitter_ratio"] > JITTER_MAX:
        out.append(f"jitter {after['jitter_ratio']:.2f}")
    if after["penetration"] > before["penetration"] + 1e-4:
        out.append("deeper below the ground")
    return out


def _main_table(rows: list[dict], leash: str) -> list[str]:
    out = ["| clip | joints | fps | feet | tips' low frames planted | skate | coverage | global diversity | jitter | deepest below the clip's ground | lock ms / sample | bars missed |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        b, a = r["before"], r["after"].get(leash)
        if a is None:
            out.append(f"| {r['clip']} | {r['joints']} | {r['fps']:g} | - | - | {_f(b['skate_ratio'])} | {_f(b['coverage'], 3)} | "
                       f"{_f(b['global_diversity'], 4)} | {_f(b['jitter_ratio'])} | {_f(b['penetration'], 4)} | - | "
                       f"not locked: {r['message'].replace('foot locking does not apply: ', '')} |")
            continue
        miss = misses(b, a)
        low = "-" if r.get("low_planted") is None else f"{100 * r['low_planted']:.0f} %"
        out.append(f"| {r['clip']} | {r['joints']} | {r['fps']:g} | {r['legs']} | {low} | {_f(b['skate_ratio'])} -> {_f(a['skate_ratio'])} | "
                   f"{_f(b['coverage'], 3)} -> {_f(a['coverage'], 3)} | {_f(b['global_diversity'], 4)} -> {_f(a['global_diversity'], 4)} | "
                   f"{_f(b['jitter_ratio'])} -> {_f(a['jitter_ratio'])} | {_f(b['penetration'], 4)} -> {_f(a['penetration'], 4)} | "
                   f"{a['lock_ms']:.0f} | {'; '.join(miss) if miss else 'none'} |")
    return out


def _leash_table(rows: list[dict], leashes: list[str]) -> list[str]:
    head = "| clip | as generated | " + " | ".join(f"leash {l} c" for l in leashes) + " |"
    out = [head, "|---|---|" + "---|" * len(leashes)]
    for r in rows:
        if not r["after"]:
            continue
        b = r["before"]
        cells = [f"{_f(b['skate_ratio'])} / {_f(b['coverage'], 3)} / {_f(b['global_diversity'], 4)}"]
        for l in leashes:
            a = r["after"].get(l)
            cells.append("-" if a is None else f"{_f(a['skate_ratio'])} / {_f(a['coverage'], 3)} / {_f(a['global_diversity'], 4)}"
                         f"{' (all bars met)' if not misses(b, a) else ''}")
        out.append(f"| {r['clip']} | " + " | ".join(cells) + " |")
    return out


def _sources_table(rows: list[dict], leash: str) -> list[str]:
    out = ["| clip | contacts (samples) | drift per contact, clip / samples (median, c) | contacts drifting past the leash | "
           "locked skate: held | dragged by the leash | blending | not planted | off the feet | IK short of a target (largest, c) | skate after |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        src, a = r.get("sources"), r["after"].get(leash)
        if not src or a is None:
            continue
        sh = src["shares"]
        out.append(f"| {r['clip']} | {src['contacts']} | {_f(src['drift_clip'])} / {_f(src['drift'])} | "
                   f"{100 * src['beyond_leash']:.0f} % | " + " | ".join(f"{100 * sh[k]:.0f} %" for k in
                   ("held", "dragged", "blending", "not planted", "off the feet")) +
                   f" | {_f(src.get('reach_error'))} | {_f(a['skate_ratio'])} |")
    return out


def _fast_table(rows: list[dict], leash: str) -> list[str]:
    out = ["| clip | standing frames moving faster than 4 c/s: clip / samples / locked | share of the skate sum from them: "
           "clip / samples / locked | mean speed of the other standing frames, clip / samples / locked (c/s) | "
           "height the ground points reach, 90th percentile, clip / samples (c) | skate after |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        fa, a = r.get("fast"), r["after"].get(leash)
        if not fa or a is None:
            continue
        parts = [fa[k] for k in ("clip", "samples", "locked")]
        pct = lambda key: " / ".join("-" if p[key] is None else f"{100 * p[key]:.0f} %" for p in parts)  # noqa: E731
        out.append(f"| {r['clip']} | {pct('fast_share')} | {pct('fast_skate_share')} | "
                   + " / ".join(_f(p["slow_speed"]) for p in parts)
                   + f" | {_f(fa['lift_clip'])} / {_f(fa['lift_samples'])} | {_f(a['skate_ratio'])} |")
    return out


def _corpus_table(rows: list[dict]) -> list[str]:
    out = ["| clip | joints | frames | fps | legs (joints each) | locking | skate, locked / clip | ms |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['clip']} | {r['joints']} | {r['frames']} | {r['fps']:g} | {', '.join(map(str, r['chains'])) or '-'} | "
                   f"{r['message']} | {_f(r['skate']) if r['skate'] is not None else '-'} | {_f(r.get('ms'), 0) if r.get('ms') is not None else '-'} |")
    return out


# The "four evaluation clips": the evaluation's TUNED_CLIPS (the first defaults were tuned on them)
FOUR = tuple(Path(c).name for c in TUNED_CLIPS)


def _groups(rows: list[dict], leash: str, corpus: list[dict]) -> str:
    """One paragraph: the bars on the issue's two groups (the four evaluation clips and the bundled
    model; the other clips), each clip with its feet and its file's frame rate."""
    fps = {Path(c["clip"]).name: c["fps"] for c in corpus}

    def said(r: dict) -> str:
        a = r["after"].get(leash)
        miss = "not locked" if a is None else "; ".join(misses(r["before"], a)) or "met"
        rate = f", {fps[r['clip']]:g} fps" if r["clip"] in fps else ""
        legs = r.get("legs") or 0
        return f"{r['clip']} ({legs or 'no'} {'foot' if legs == 1 else 'feet'}{rate}: {miss})"

    first = [r for r in rows if r["clip"] in FOUR or r["model"].startswith("web/")]
    rest = [r for r in rows if r not in first]
    count = lambda rs: sum(1 for r in rs if r["after"].get(leash) and not misses(r["before"], r["after"][leash]))  # noqa: E731
    return (f"The issue's groups: the four evaluation clips and the bundled model meet all bars on {count(first)} of "
            f"{len(first)}: " + ", ".join(said(r) for r in first) + f". The other clips: {count(rest)} of {len(rest)}: "
            + ", ".join(said(r) for r in rest) + ". (Feet: the legs found; fps: the file's own rate, before the "
            "trainer's 30.)")


def write_doc(rows: list[dict], path: Path, info: dict) -> None:
    leashes = [str(l) for l in info["leashes"]]
    default = str(LEASH) if str(LEASH) in leashes else leashes[0]
    locked = [r for r in rows if r["after"].get(default)]
    met = [r["clip"] for r in locked if not misses(r["before"], r["after"][default])]
    lines = [
        "# Foot locking",
        "",
        "What locking does is defined in `shared/FOOTLOCK.md` (both languages, one rule). This page is "
        "written by `python -m trainer.evaluation.footlock_eval` "
        f"({time.strftime('%Y-%m-%d', time.gmtime())}, {info['minutes']:.1f} minutes on this machine: {info['machine']}).",
        "",
        f"Each model: {info['n']} samples at its clip's length at the model's calibrated default variety (manifest sampling.variety; 50 DDIM steps, seed {info['seed']}), "
        "each the kept one of the model's sampling.takes takes (trainer/learn/takes.py: the most novel of those that show nearly as much of the clip as the best; as the app and `trainer sample` draw them), "
        "scored by `trainer.motion.metrics.score` against the model folder's `clip.bvh` as generated, then locked "
        "(`foot_lock`, the clip as the reference for the feet and their floors) and scored again. "
        "Depth below the ground: the deepest joint or End Site under the clip's own lowest point, in rest sizes "
        "(the clip itself: 0). Lock time: Python, per sample, on this machine. Tips' low frames planted: of the "
        "samples' frames where a foot's tip is within 0.25 c of its floor (what the skate metric counts as planted), "
        "the share the landing and staying rules plant (the rest move faster than 4 c per second as they come down); "
        "where it is high and the skate ratio stays high, the leash is what lets the feet slide.",
        "",
        "Model folders (read only): " + ", ".join(f"`{r['model']}`" for r in rows) + ".",
        "",
        f"## At the default leash ({default} c)",
        "",
        f"Bars (issue 17): skate ratio <= {SKATE_MAX}, coverage down by at most {COVERAGE_DROP}, global diversity "
        f"down by at most {100 * DIVERSITY_DROP:.0f} %, jitter ratio <= {JITTER_MAX}, nothing deeper below the ground "
        "(by more than 1e-4 rest sizes). "
        f"Locked: {len(locked)} of {len(rows)} models; all bars met on {len(met)}"
        f"{' (' + ', '.join(met) + ')' if met else ''}.",
        "",
        *_main_table(rows, default),
        "",
        _groups(rows, default, info.get("corpus", [])),
        "",
        "## Why locked feet still slide",
        "",
        f"At the default leash. A contact is a tip's run of planted frames; its drift is how far the generated tip "
        "gets from where it landed along the ground during it (the clip's own contacts by the same rule). The locked "
        "skate is the skate metric's sum over the locked samples (speed along the ground of the clip's ground "
        "points while within c / 4 of their floor, at the samples' own frame rate), split by what the lock does to "
        "the point's foot on that frame: held still, a held target moving on to the next frame's (dragged by the "
        "leash: the foot then slides as far as generated, less the leash), blending in or out, not planted (no tip met the landing rule: it came down faster than 4 c per "
        "second), or a point on no foot. IK short of a target: the largest distance, over the samples' frames, from a "
        "foot joint to the target the lock gave it (a leg too short to reach). Where most of it is dragged, the samples' feet drift during a contact "
        "farther than the leash lets the lock follow them without pulling the legs away from what was generated "
        "(the leash table below).",
        "",
        *_sources_table(rows, default),
        "",
        "What is still sliding, by speed: the skate metric's standing frames of the clip's ground points (within c / 4 of "
        "their floor) that move faster than 4 c per second (the landing rule's speed: a foot sweeping past near the "
        "ground, not one standing on it) against the others. Where the locked samples' fast frames are a larger share "
        "than the clip's and carry most of the sum, what is left is mostly feet that pass low and fast rather than "
        "feet that stand and slide: the lock holds a foot while it stands, and does not lift one that skims the "
        "ground (a swing that does not rise as high as the clip's: the column before the last).",
        "",
        *_fast_table(rows, default),
        "",
        "## The leash: feet held against legs kept as generated",
        "",
        "Each cell: skate ratio / coverage / global diversity. A held foot whose generated foot slides farther "
        "than the leash away is dragged along: a longer leash holds feet better and pulls the legs (and so the "
        "windows the coverage compares) farther from what the model generated.",
        "",
        *_leash_table(rows, leashes),
        "",
        "All bars met, per leash: " + "; ".join(
            f"{l} c: {sum(1 for r in locked if r['after'].get(l) and not misses(r['before'], r['after'][l]))} of {len(locked)}"
            for l in leashes) + ". Skate ratio at most 1.2, per leash: " + "; ".join(
            f"{l} c: {sum(1 for r in locked if r['after'].get(l) and not r['after'][l]['skate_ratio'] > SKATE_MAX)} of {len(locked)}"
            for l in leashes) + ".",
        "",
        "## A foot over time",
        "",
        f"![{info['plot_clip']}: a foot's horizontal position before and after locking]({info['plot']})",
        "",
        f"{info['plot_clip']}, sample 0: the tip of the foot at {info['plot_foot']}, its two horizontal coordinates "
        "over time, as generated (red) and locked (blue); shaded frames are planted.",
        "",
        f"![{info['plot_clip']}: poses of the clip, a sample and the sample locked](footlock/filmstrip.png)",
        "",
        "The first 2 s of the clip, of that sample as generated and of it with its feet locked, root-centred and seen "
        "from the side (the legs bend to reach the held feet; the knees keep their side).",
        "",
        "## Every clip of the corpus, locked against itself",
        "",
        "Each file of `../shared/bvh` at its own frame rate, its own reference (no model): the feet found (joints per "
        "leg, top to foot joint), what locking said, and the skate ratio of the locked clip over the clip (below 1: "
        "the clip's own feet slid while down, and locking holds them). Python, on this machine.",
        "",
        *_corpus_table(info.get("corpus", [])),
        "",
        "## Reproduce",
        "",
        "```sh",
        ".venv/bin/python -m trainer.evaluation.footlock_eval   # samples cached in runs/footlock/",
        "```",
        "",
    ]
    atomic_write_text(path, "\n".join(lines))
