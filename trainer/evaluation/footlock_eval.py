"""Foot locking measured on trained models: docs/footlock.md and docs/footlock/*.png.

    python -m trainer.evaluation.footlock_eval [--models DIR ...] [--n 5] [--seed 0] [--leash 0.25 0.35 0.5 0.6 0.7 1 2]

For each model folder (default: every training-seed-0 model of runs/evaluate/*/model, which
`python -m trainer evaluate` trained, and the bundled web/public/models/spider; read only), n
samples at the clip's length at the model's calibrated default variety (trainer.learn.sample.generate,
manifest sampling.variety and sampling.takes, what the app and `trainer sample` start with; 50 DDIM steps,
the reference sampler), scored with trainer.motion.metrics.score against the folder's clip.bvh as generated and
locked at each leash (trainer.motion.footlock.foot_lock, the clip as reference). The samples are
cached in runs/footlock/ so that a rerun only scores.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from ..io_utils import atomic_write_text
from ..motion.bvh import read_bvh
from ..motion.contacts import ENTER_HEIGHT, ENTER_SPEED, Feet, find_feet, planted_frames, point_joints
from ..motion.fk import motion_positions
from ..motion.footlock import LEASH, blend_frames, foot_lock, hold_offsets
from ..motion.features import CONTACT_FRACTION
from ..motion.metrics import ground_points, metric_positions, score, standing_speeds
from ..motion.motion import Motion

ROOT = Path(__file__).resolve().parents[2]
KEYS = ("skate_ratio", "coverage", "global_diversity", "jitter_ratio")


def default_models() -> list[Path]:
    """One model per clip of runs/evaluate: the oldest trained with training seed 0 (the
    evaluation's; later ones are other sessions' experiments), then the bundled spider."""
    first: dict[str, tuple[str, Path]] = {}
    for d in sorted((ROOT / "runs" / "evaluate").glob("*/model")):
        m = json.loads((d / "manifest.json").read_text()) if (d / "manifest.json").is_file() else None
        if m and (d / "model.onnx").is_file() and (d / "clip.bvh").is_file() and m["training"]["config"].get("seed", 0) == 0:
            key, date = m["training"]["source_file"], m["training"].get("date", "")
            if key not in first or date < first[key][0]:
                first[key] = (date, d)
    return [d for _, (_, d) in sorted(first.items())] + [ROOT / "web" / "public" / "models" / "spider"]


def load_samples(model_dir: Path, n: int, seed: int, cache: Path) -> list[Motion]:
    """n samples of the model at its clip's length, from runs/footlock/ when cached there."""
    from ..learn.manifest import load_model_dir
    from ..learn.sample import clip_features, default_variety, generate
    from ..learn.smoothing import smoothing_for
    from ..learn.takes import default_takes

    clip = read_bvh(model_dir / "clip.bvh")
    manifest, _ = load_model_dir(model_dir)
    variety = default_variety(manifest, clip_features(model_dir, manifest) is not None)
    # keyed by what the samples depend on besides the model: the variety, its smoothing, the takes and the
    # rule that keeps one (the code's, takes.kept_takes: "-novel"; files without it hold best-coverage takes)
    sigma, takes = smoothing_for(manifest.get("sampling", {}), variety), default_takes(manifest)
    name = model_dir.parent.name if model_dir.name == "model" else model_dir.name
    tag = f"-t{takes}" + ("-novel" if takes > 1 else "")
    path = cache / f"{name}-n{n}-s{seed}-v{variety:g}-sigma{sigma:g}{tag}.npz"
    if path.is_file():
        z = np.load(path)
        return [Motion(clip.skeleton, z["data"][b], float(z["frame_time"])) for b in range(n)]
    motions = generate(model_dir, n, steps=50, seed=seed, progress=False, variety=variety)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, data=np.stack([m.data for m in motions]), frame_time=motions[0].frame_time)
    return motions


def penetration(clip: Motion, motions: list[Motion], up: int) -> float:
    """Deepest point of the motions below the clip's lowest point (joints and End Sites), in rest
    sizes; 0 when none goes lower than the clip does."""
    ground = motion_positions(clip)[..., up].min()
    low = min(motion_positions(m)[..., up].min() for m in motions)
    return float(max(0.0, ground - low) / clip.skeleton.rest_size())


SOURCES = ("held", "dragged", "blending", "not planted", "off the feet")


def contact_drift(points: np.ndarray, feet: Feet, fps: float) -> list[float]:
    """Per contact (a tip's run of planted frames), how far the tip gets from where it landed along
    the ground during it (the largest horizontal distance), in units of c."""
    planar = [a for a in range(3) if a != feet.up_axis]
    out = []
    for leg, mask in zip(feet.legs, planted_frames(points, feet, fps)):
        for i, k in enumerate(leg.points):
            m = np.concatenate([[False], mask[:, i], [False]])
            starts, ends = np.flatnonzero(m[1:] & ~m[:-1]), np.flatnonzero(~m[1:] & m[:-1])
            for a, b in zip(starts, ends):
                q = points[a:b, k][:, planar]
                out.append(float(np.linalg.norm(q - q[0], axis=-1).max() / feet.threshold))
    return out


def slide_sources(clip: Motion, motions: list[Motion], locked: list[Motion], feet: Feet, leash: float) -> dict:
    """Where the locked motions' remaining foot sliding comes from: the skate metric's sum (the
    horizontal speed from frame t to t + 1 of every point of the clip within c of its lowest point,
    on the frames it is within c / 4 of its own floor; at the motions' own frame rate) split by
    what the lock does on that frame to the foot the point belongs to: held (weight 1, its targets
    still), dragged (a held target moves on to the next frame's: the leash drags it), blending
    (weight between 0 and 1), not planted (weight 0: no tip met the landing rule), or a point on
    no foot. Shares of the sum."""
    up, c = feet.up_axis, feet.threshold
    planar = [a for a in range(3) if a != up]
    ref = motion_positions(clip)
    floor = ref[..., up].min(axis=0)
    rest = clip.skeleton.rest_size()
    ground = np.flatnonzero(floor - floor.min() <= c)
    owner, parents = point_joints(clip.skeleton), clip.skeleton.parents
    foot_of = {}
    for li, leg in enumerate(feet.legs):
        for k in ground:
            j = owner[k]
            while j >= 0 and j != leg.chain[-1]:
                j = int(parents[j])
            if j >= 0:
                foot_of[int(k)] = li
    sums = dict.fromkeys(SOURCES, 0.0)
    for m, out in zip(motions, locked):
        before, after = motion_positions(m), motion_positions(out)
        state = np.full((m.num_frames, len(feet.legs)), "not planted", dtype=object)
        for li, (leg, mask) in enumerate(zip(feet.legs, planted_frames(before, feet, m.fps))):
            dragged = np.zeros(mask.shape, dtype=bool)
            _, weight = hold_offsets(before[:, leg.points], mask, blend_frames(m.fps), leash * c, dragged)
            state[weight >= 1.0, li] = "held"
            state[(weight > 0) & (weight < 1.0), li] = "blending"
            state[dragged.any(axis=1) & (weight > 0), li] = "dragged"
        on = after[:-1, ground, up] - floor[ground] <= c / 4  # (F - 1, G)
        speed = np.linalg.norm(np.diff(after[:, ground][..., planar], axis=0), axis=-1) * m.fps / rest
        for g, k in enumerate(ground):
            for t in np.flatnonzero(on[:, g]):
                sums["off the feet" if int(k) not in foot_of else state[t, foot_of[int(k)]]] += speed[t, g]
    total = sum(sums.values())
    drift_clip = contact_drift(ref, feet, clip.fps)
    drift = [d for m in motions for d in contact_drift(motion_positions(m), feet, m.fps)]
    return {"shares": {k: v / total if total else 0.0 for k, v in sums.items()},
            "drift_clip": float(np.median(drift_clip)) if drift_clip else None,
            "drift": float(np.median(drift)) if drift else None,
            "beyond_leash": float(np.mean(np.array(drift) > leash)) if drift else None, "contacts": len(drift)}


def fast_on_ground(clip: Motion, motions: list[Motion], locked: list[Motion], up: int) -> dict:
    """Of the skate metric's standing (point, frame) pairs (its points within c / 4 of their floor,
    metrics.standing_speeds at the metric's 30 fps), those moving faster than ENTER_SPEED c per second
    (a foot sweeping past low, not one standing): their share of the pairs and of the skate sum, in
    the clip, the samples and the locked samples; the mean speed of the other, slow pairs (c per
    second: what the lock holds); and how high the points go, the 90th percentile of their height
    above their floor over every frame (c), in the clip and the samples."""
    pos_in = metric_positions(clip)
    points, floor = ground_points(pos_in, up)
    c, fast = CONTACT_FRACTION, ENTER_SPEED * CONTACT_FRACTION  # rest sizes, rest sizes per second

    def split(ms: list[np.ndarray]) -> dict:
        v = np.concatenate([standing_speeds(p, points, up, floor) for p in ms])
        f = v > fast
        return {"fast_share": float(f.mean()) if v.size else None,
                "fast_skate_share": float(v[f].sum() / v.sum()) if v.sum() > 0 else None,
                "slow_speed": float(v[~f].mean() / c) if (~f).any() else None}

    def lift(ms: list[np.ndarray]) -> float:
        return float(np.percentile(np.concatenate([p[:, points, up] - floor for p in ms]), 90) / c)

    gen = [metric_positions(m) for m in motions]
    return {"clip": split([pos_in]), "samples": split(gen), "locked": split([metric_positions(m) for m in locked]),
            "lift_clip": lift([pos_in]), "lift_samples": lift(gen)}


def low_frames_planted(clip: Motion, motions: list[Motion], up: int) -> float | None:
    """Of the frames where a foot's tip is within ENTER_HEIGHT c of its floor (the skate metric's
    rule for a planted point), the share the hysteresis plants, over the motions' tips; None
    without feet."""
    feet, _ = find_feet(clip.skeleton, motion_positions(clip), up, clip.fps)
    if feet is None:
        return None
    low = planted = 0
    for m in motions:
        pos = motion_positions(m)
        for leg, mask in zip(feet.legs, planted_frames(pos, feet, m.fps)):
            near = pos[:, leg.points, up] - np.asarray(leg.floors) <= ENTER_HEIGHT * feet.threshold
            low += int(near.sum())
            planted += int((near & mask).sum())
    return planted / low if low else None


def measure(model_dir: Path, n: int, seed: int, leashes: list[float], cache: Path) -> dict:
    """One model's row: its numbers before locking and after, per leash, and what locking said."""
    manifest = json.loads((model_dir / "manifest.json").read_text())
    up = int(manifest["features"]["up_axis"])
    clip = read_bvh(model_dir / "clip.bvh")
    samples = load_samples(model_dir, n, seed, cache)
    pick = lambda s: {k: float(s[k]) for k in KEYS}  # noqa: E731
    label = manifest["training"]["source_file"] if model_dir.name == "model" else f"{manifest['name']} (bundled model)"
    row = {"clip": label, "model": str(model_dir.relative_to(ROOT)),
           "joints": clip.skeleton.num_joints, "frames": clip.num_frames, "fps": round(clip.fps, 3),
           "before": {**pick(score(clip, samples, up)), "penetration": penetration(clip, samples, up)},
           "after": {}, "low_planted": low_frames_planted(clip, samples, up)}
    for leash in leashes:
        t = time.perf_counter()
        out = [foot_lock(m, clip, up, leash) for m in samples]
        ms = 1000 * (time.perf_counter() - t) / len(samples)
        locked = [m for m, _ in out]
        row["message"] = out[0][1].message
        row["legs"] = out[0][1].legs
        if not out[0][1].applied:
            break
        row["after"][str(leash)] = {**pick(score(clip, locked, up)), "penetration": penetration(clip, locked, up),
                                    "lock_ms": ms, "planted": float(np.mean([r.planted for _, r in out]))}
        if leash == LEASH:
            feet, _ = find_feet(clip.skeleton, motion_positions(clip), up, clip.fps)
            row["sources"] = {**slide_sources(clip, samples, locked, feet, leash),
                              "reach_error": max(r.reach_error for _, r in out) / feet.threshold}
            row["fast"] = fast_on_ground(clip, samples, locked, up)
    return row


def corpus_rows(corpus: Path) -> list[dict]:
    """Every clip of the corpus (../shared/bvh) at its own frame rate, locked against itself: what
    locking says, the legs' lengths in joints, and the skate ratio of the locked clip over the clip."""
    from ..motion.features import detect_up_axis
    from ..motion.metrics import metric_positions, skate_ratio

    rows = []
    for path in sorted(corpus.rglob("*.bvh")):
        clip = read_bvh(path)
        row = {"clip": str(path.relative_to(corpus)), "joints": clip.skeleton.num_joints, "frames": clip.num_frames,
               "fps": round(clip.fps, 3)}
        if clip.num_frames < 2:
            rows.append({**row, "message": "one frame: nothing to lock", "skate": None, "chains": []})
            continue
        t = time.perf_counter()
        locked, report = foot_lock(clip, clip)
        row["ms"] = 1000 * (time.perf_counter() - t)
        up = detect_up_axis(clip)
        feet, _ = find_feet(clip.skeleton, motion_positions(clip), up, clip.fps)
        row["chains"] = [len(leg.chain) for leg in feet.legs] if feet else []
        row["message"] = report.message
        row["skate"] = float(skate_ratio(metric_positions(clip), [metric_positions(locked)], up)) if report.applied else None
        rows.append(row)
    return rows


def plot_foot(model_dir: Path, n: int, seed: int, cache: Path, path: Path, leash: float = LEASH) -> str:
    """A foot tip's horizontal position over time in sample 0, as generated and locked, its
    planted frames shaded; returns the foot's name."""
    from .plots import _figure, _save

    manifest = json.loads((model_dir / "manifest.json").read_text())
    up = int(manifest["features"]["up_axis"])
    clip = read_bvh(model_dir / "clip.bvh")
    raw = load_samples(model_dir, n, seed, cache)[0]
    locked, _ = foot_lock(raw, clip, up, leash)
    feet, _ = find_feet(clip.skeleton, motion_positions(clip), up, clip.fps)
    leg, k = feet.legs[0], feet.legs[0].points[0]
    before, after = motion_positions(raw), motion_positions(locked)
    planted = planted_frames(before, feet, raw.fps)[0][:, 0]
    t = np.arange(raw.num_frames) * raw.frame_time
    axes = [a for a in range(3) if a != up]
    plt, (fig, ax) = _figure(len(axes), 1, figsize=(9, 5), sharex=True)
    name = clip.skeleton.names[leg.chain[-1]]
    for a, sub in zip(axes, ax):
        for f in np.flatnonzero(planted):
            sub.axvspan(t[f] - raw.frame_time / 2, t[f] + raw.frame_time / 2, color="#dfe8f5", lw=0)
        sub.plot(t, before[:, k, a], color="#c0392b", lw=1.2, label="as generated")
        sub.plot(t, after[:, k, a], color="#1f6fb2", lw=1.6, label=f"locked (leash {leash:g} c)")
        sub.set_ylabel(f"{'XYZ'[a]} (file units)")
    ax[0].set_title(f"{manifest['training']['source_file']}: the foot at {name}, its tip in sample 0 (shaded: planted)")
    ax[0].legend(loc="best", fontsize=8)
    ax[-1].set_xlabel("time (s)")
    _save(plt, fig, path)
    return name


def filmstrip_locked(model_dir: Path, n: int, seed: int, cache: Path, path: Path, seconds: float = 2.0,
                     leash: float = LEASH) -> None:
    """The first `seconds` of the clip, of sample 0 as generated and of it locked, 8 poses each
    (trainer.evaluation.plots.filmstrip: root-centred, seen from the side): the legs' bend."""
    from .plots import filmstrip

    manifest = json.loads((model_dir / "manifest.json").read_text())
    clip = read_bvh(model_dir / "clip.bvh")
    raw = load_samples(model_dir, n, seed, cache)[0]
    locked, _ = foot_lock(raw, clip, int(manifest["features"]["up_axis"]), leash)
    F = max(2, int(round(seconds * raw.fps)))
    cut = lambda m: Motion(m.skeleton, m.data[:F], m.frame_time)  # noqa: E731
    filmstrip([("clip", cut(clip)), ("as generated", cut(raw)), ("feet locked", cut(locked))], path,
              title=f"{manifest['training']['source_file']}: the first {seconds:g} s, sample 0")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--models", nargs="*", default=None, help="model folders (default: runs/evaluate seed-0 models and the spider)")
    p.add_argument("--n", type=int, default=5, help="samples per model")
    p.add_argument("--seed", type=int, default=0, help="sampling seed")
    p.add_argument("--leash", type=float, nargs="+", default=[0.25, 0.35, LEASH, 0.6, 0.7, 1.0, 2.0], help="leashes to measure, in c")
    p.add_argument("--plot", default="dataset-1_kick_normal_001", help="clip whose foot the plot shows (a model folder name prefix)")
    p.add_argument("--cache", default=str(ROOT / "runs" / "footlock"), help="where the samples are kept")
    p.add_argument("--out", default=str(ROOT / "docs" / "footlock.md"), help="the document to write")


def run(args: argparse.Namespace) -> int:
    from .footlock_doc import write_doc

    models = [Path(m).resolve() for m in args.models] if args.models else default_models()
    cache, out = Path(args.cache), Path(args.out)
    started = time.time()
    rows = []
    for d in models:
        t = time.perf_counter()
        rows.append(measure(d, args.n, args.seed, args.leash, cache))
        print(f"{rows[-1]['clip']}: {rows[-1]['message']} ({time.perf_counter() - t:.0f} s)", flush=True)
    figs = out.parent / "footlock"
    plotted = next((d for d in models if (d.parent.name if d.name == "model" else d.name).startswith(args.plot)), models[0])
    foot = plot_foot(plotted, args.n, args.seed, cache, figs / "foot_position.png")
    filmstrip_locked(plotted, args.n, args.seed, cache, figs / "filmstrip.png")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    machine = (f"{platform.machine()}, {os.cpu_count()} cores, no GPU, Python {platform.python_version()}; "
               f"load average {load:.1f} after the models: the lock times grow with it")
    info = {"n": args.n, "seed": args.seed, "leashes": args.leash, "machine": machine,
            "minutes": (time.time() - started) / 60, "plot": "footlock/foot_position.png",
            "plot_clip": rows[models.index(plotted)]["clip"], "plot_foot": foot}
    corpus = ROOT.parent / "shared" / "bvh"
    info["corpus"] = corpus_rows(corpus) if corpus.is_dir() else []
    write_doc(rows, out, info)
    atomic_write_text(figs / "results.json", json.dumps({"models": rows, "corpus": info["corpus"]}, indent=1))
    print(f"wrote {out} and {figs}")
    return 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    raise SystemExit(run(parser.parse_args()))
