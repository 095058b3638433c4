"""Directed generation (inpainting, shared/DIFFUSION.md) measured on trained models: docs/editing.md
and docs/editing/*.png.

    nice -n 10 python -m trainer.evaluation.editing_eval [--models DIR ...] [--n 5] [--seed 0] [--threads 1]

Models (read only): the training-seed-0 model of each evaluation clip in runs/evaluate (the same
choice as trainer.evaluation.footlock_eval.default_models) for Crab-dance-long, Chicken_IdlePecking,
08_01_trimmed and dataset-1_kick_normal_001, the bundled spider, and for path following also the
locomoting clips normal, zombie and walk-cycle. Each model samples as `trainer sample` does: its
calibrated sampler, steps and variety, its output smoothing, foot locking with the fixed values
restored after it. Edits (through trainer.learn.edit_request.build_request, the command's code):
an in-between (the clip's first and last second kept, the clip's length), an extension (the whole
clip kept with up to 3 s generated before and after), three keyframes (source frames 3/4, 1/4,
1/2 of the clip at output 1/4, 1/2, 3/4), a body part (the whole clip kept on one limb's subtree) and,
on clips that travel, a straight line and a half circle at the clip's own speed. Each edit is
compared with n unconditioned samples of the same length, seed and sampler, and its joins with a
naive cut-and-paste: the same pieces pasted into those unconditioned samples. The joins are blended
as sample_motions blends them (trainer/learn/inpaint_joins.py, width join_width); the edits with
joins are also measured blended at other widths (WIDTHS, 0 = not blended after sampling) from the
same samples, and sampled again without the blend inside the sampler (Inpaint.width 0: the joins
blended only after sampling, the rule before it was added to the loop).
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
from ..learn.edit_request import build_request
from ..learn.footlock_samples import clip_reference, lock_samples
from ..learn.inpaint import piece_frames, restore_fixed
from ..learn.inpaint_joins import blend_joins, join_width
from ..learn.inpaint_parts import subtree
from ..learn.inpaint_path import circle_points, clip_travel, line_points
from ..learn.manifest import load_model_dir
from ..learn.sample import (clip_features, default_sampler, default_variety, network_for, restore_locked,
                            sample_features, to_motion)
from ..learn.smoothing import smooth_time, smoothing_for
from ..motion.metrics import mean_jitter, metric_positions, score, skate_ratio
from . import editing_measures as em
from .footlock_eval import default_models

ROOT = Path(__file__).resolve().parents[2]
MAIN = ("Crab-dance-long", "Chicken_IdlePecking", "08_01_trimmed", "dataset-1_kick_normal_001", "spider")
TRAVEL = ("08_01_trimmed", "Chicken_IdlePecking", "normal", "zombie", "walk-cycle")
GOALS = {"fidelity": 1e-3, "jitter": 1.2, "path": 0.05}
# The join blend's widths of the table over w, from the receptive field rf (join_width is rf - 1).
WIDTHS = (("0 (not blended after sampling)", lambda rf: 0), ("ceil(rf / 4)", lambda rf: -(-rf // 4)),
          ("ceil(rf / 2)", lambda rf: -(-rf // 2)), ("rf - 1 (the rule)", lambda rf: max(1, rf - 1)),
          ("2 (rf - 1)", lambda rf: 2 * max(1, rf - 1)))


def clip_name(model_dir: Path, manifest: dict) -> str:
    if model_dir.name != "model":
        return model_dir.name
    return Path(manifest["training"]["source_file"]).stem


def limb(skeleton: dict) -> int:
    """The joint whose subtree is the largest one of at most a third of the joints (a leg or an arm)."""
    parents = [int(p) for p in skeleton["parents"]]
    J = len(parents)
    sizes = [(len(subtree(parents, [j])), -j) for j in range(1, J) if len(subtree(parents, [j])) <= J / 3]
    return -max(sizes)[1] if sizes else 1


def edits(F: int, ft: float, travels: bool, main: bool, names: list[str], part: int) -> list[dict]:
    """The edits of one clip of F frames (see the module docstring), as build_request arguments."""
    s = lambda f: f"{f * ft:.6f}"  # noqa: E731  seconds of a frame, round(s / ft) gives the frame back
    k = max(2, min(int(round(1.0 / ft)), F // 4))
    out = []
    if main:
        E = min(F // 2, int(round(3.0 / ft)))
        out += [
            {"name": "in-between", "frames": F, "keep": [f"0:{s(k - 1)}@0", f"{s(F - k)}:{s(F - 1)}@{s(F - k)}"]},
            {"name": "extension", "frames": F + 2 * E, "keep": [f"0:{s(F - 1)}@{s(E)}"]},
            {"name": "keyframes", "frames": F, "keep": [f"{s(3 * F // 4)}:{s(3 * F // 4)}@{s(F // 4)}",
                                                        f"{s(F // 4)}:{s(F // 4)}@{s(F // 2)}",
                                                        f"{s(F // 2)}:{s(F // 2)}@{s(3 * F // 4)}"]},
            {"name": f"body part ({names[part]})", "frames": F, "keep": [f"0:{s(F - 1)}@0"], "joints": names[part]},
        ]
    if travels:
        out += [{"name": "path line", "frames": F, "path": "line"}, {"name": "path half circle", "frames": F, "path": "circle"}]
    return out


class Counter:
    """A net that counts its calls."""

    def __init__(self, net):
        self.net, self.calls = net, 0

    def __call__(self, x, t):
        self.calls += 1
        return self.net(x, t)


def evaluate_model(model_dir: Path, n: int, seed: int, threads: int, plots: dict,
                   edit_variety: float | None = None) -> dict:
    manifest, _ = load_model_dir(model_dir)
    name = clip_name(model_dir, manifest)
    sampler, steps = default_sampler(manifest)
    net = network_for(model_dir, manifest, sampler, threads)  # the student's network when it is the default
    clip_z = clip_features(model_dir, manifest)
    ref = clip_reference(model_dir, manifest)
    feats, skel = manifest["features"], manifest["skeleton"]
    ft, F, up, hax = manifest["frame_time"], manifest["training"]["clip_frames"], feats["up_axis"], feats["heading_axis"]
    model_variety = default_variety(manifest, clip_z is not None, sampler)
    variety = model_variety if edit_variety is None else edit_variety
    smoothing = smoothing_for(manifest.get("sampling", {}), variety)
    src = to_motion(manifest, clip_z)
    src_pos, src_glob, src_th = em.track(src, hax, up)
    p95 = float(np.percentile(em.frame_change(src_pos), 95))
    mean = np.asarray(manifest["normalization"]["mean"])[:, None]
    std = np.asarray(manifest["normalization"]["std"])[:, None]
    speed, phi = clip_travel(clip_z * std + mean, feats)
    rest = src.skeleton.rest_size()
    net_travel = float(np.linalg.norm(src_pos[-1, 0] - src_pos[0, 0]) * rest)  # file units
    travels = name in TRAVEL
    part = limb(skel)

    width = join_width(manifest)

    def sample(req, frames, v, in_loop=True):
        counted = Counter(net)
        inp = req.inpaint(n) if req is not None else None
        if inp is not None and not in_loop:  # the joins blended only after sampling, as before the loop did it
            inp.width = 0
        z = sample_features(manifest, counted, n, frames, steps, seed, mode=sampler, variety=v, clip=clip_z,
                            inpaint=inp)
        z = restore_fixed(smooth_time(z, smoothing), inp)  # the joins are blended by the caller (sample_motions' order)
        start = inp.start if inp is not None else None
        return z, start, counted.calls, inp

    def motions_of(z, start):
        return [to_motion(manifest, z[b], start) for b in range(z.shape[0])]

    def join_numbers(z, start, pairs, fixed):
        """(join steps, generated jitter ratio, next steps after the joins) of normalized motions z."""
        pos = [em.track(m, hax, up)[0] for m in motions_of(z, start)]
        return ([float(em.frame_change(p)[t]) for p in pos for t in pairs],
                em.jitter_ratio_of([mean_jitter(p, ~fixed) for p in pos], src_pos),
                [float(em.frame_change(p)[t]) for p in pos for t in em.next_steps(fixed)])

    def locked(motions, inp):
        out, _ = lock_samples(motions, ref, up)
        return restore_locked(out, motions, manifest, inp)

    plain_cache: dict[int, tuple] = {}

    def plain(frames, v):
        if (frames, v) not in plain_cache:
            z, _, calls, _ = sample(None, frames, v)
            ms = motions_of(z, None)
            sc = score(ref, ms, up)
            pos = [em.track(m, hax, up)[0] for m in ms]
            plain_cache[(frames, v)] = (z, ms, calls, sc, em.jitter_ratio_of(
                [mean_jitter(p, np.ones(frames, bool)) for p in pos], src_pos))
        return plain_cache[(frames, v)]

    result = {"clip": name, "model": str(model_dir.relative_to(ROOT)) if model_dir.is_relative_to(ROOT) else str(model_dir),
              "frames": F, "fps": round(1.0 / ft, 3), "sampler": sampler, "steps": steps, "variety": variety,
              "model_variety": model_variety,
              "smoothing": smoothing, "join_width": width, "receptive_field": int(manifest["model"]["receptive_field"]),
              "p95_change": p95, "speed": speed / ft, "phi": phi, "net_travel": net_travel,
              "rest_size": rest, "edits": []}
    todo = edits(F, ft, travels, name in MAIN, list(skel["names"]), part)
    if name in MAIN and variety < 1:  # the same in-between from pure noise: what the SDEdit start does to the joins
        todo.insert(1, dict(todo[0], name="in-between, variety 1", variety=1.0))
    for e in todo:
        t0 = time.time()
        frames = e["frames"]
        path = e.get("path")
        if path == "circle":
            path = f"circle:{speed * (frames - 1) / np.pi:.6g}"  # half a circle in the clip's length
        req = build_request(manifest, clip_z, frames, e.get("keep"), e.get("joints"), path)
        v = e.get("variety", variety)
        zr, start, calls, inp = sample(req, frames, v)
        z = blend_joins(zr, inp.mask, width)
        ms = motions_of(z, start)
        pz, pms, pcalls, psc, pjit = plain(frames, v)
        lk = locked(ms, inp)
        row = {"name": e["name"], "frames": frames, "variety": v, "calls": calls, "plain_calls": pcalls}
        out_tracks = [em.track(m, hax, up) for m in lk]
        if e.get("keep") and not e.get("joints"):
            pieces = [piece_frames(_parse(k), ft) for k in e["keep"]]
            fid = [em.piece_fidelity((p, th), (src_pos, src_th), a, o, b - a + 1, up)
                   for p, _, th in out_tracks for a, b, o in pieces]
            row["pose_error"], row["path_error"] = max(f[0] for f in fid), max(f[1] for f in fid)
            fixed = req.mask.max(axis=0) > 0
            pairs = em.join_pairs(fixed)
            gen_pos = [em.track(m, hax, up)[0] for m in ms]
            naive = restore_fixed(pz, inp)
            naive_pos = [em.track(to_motion(manifest, naive[b]), hax, up)[0] for b in range(n)]
            row["joins"] = [float(em.frame_change(p)[t]) for p in gen_pos for t in pairs]
            row["naive_joins"] = [float(em.frame_change(p)[t]) for p in naive_pos for t in pairs]
            row["naive_blend_joins"] = join_numbers(blend_joins(naive, inp.mask, width), None, pairs, fixed)[0]
            row["jitter_generated"] = em.jitter_ratio_of([mean_jitter(p, ~fixed) for p in gen_pos], src_pos)
            z_off = sample(req, frames, v, in_loop=False)[0]  # the same request without the blend inside the sampler
            jn, jit, nxt = join_numbers(blend_joins(z_off, inp.mask, width), start, pairs, fixed)
            row["no_loop_blend"] = {"joins": jn, "jitter_generated": jit, "next_steps": nxt}
            row["next_steps"] = [float(em.frame_change(p)[t]) for p in gen_pos for t in em.next_steps(fixed)]
            row["widths"] = []
            for rule, of in WIDTHS:  # the same samples blended at other widths (0: not blended)
                w = of(int(manifest["model"]["receptive_field"]))
                jn, jit, nxt = join_numbers(blend_joins(zr, inp.mask, w), start, pairs, fixed)
                row["widths"].append({"rule": rule, "width": w, "joins": jn, "jitter_generated": jit, "next_steps": nxt})
            if name in plots.get("joins", ()) and e["name"] == "in-between":
                plots["joins_data"] = (name, em.frame_change(gen_pos[0]), em.frame_change(naive_pos[0]), p95, fixed)
                plots["strip"] = (name, src, ms[0], to_motion(manifest, naive[0]))
                plots["joins_data"] += (em.frame_change(em.track(to_motion(manifest, zr[0], start), hax, up)[0]),)
        elif e.get("joints"):
            parents = [int(p) for p in skel["parents"]]
            inside = subtree(parents, [part])
            ep, _ = src.skeleton.end_site_list()
            J = len(parents)
            points = sorted(inside) + [J + i for i, j in enumerate(ep) if int(j) in inside]
            row["pose_error"] = max(em.part_fidelity(p, g, src_pos, src_glob, points, part, parents[part])
                                    for p, g, _ in out_tracks)
            gen_pos = [em.track(m, hax, up)[0] for m in ms]
            row["jitter_generated"] = em.jitter_ratio_of([mean_jitter(p, np.ones(frames, bool)) for p in gen_pos],
                                                         src_pos)
        if path is not None:
            side_fwd = _ground(lk, up)
            u = speed / ft
            if path == "line":
                poly = line_points(u * ft * (frames - 1))
            else:
                poly = circle_points(float(path.split(":")[1]))
            dist = [em.distance_to_polyline(g / 1.0, poly).mean() for g in side_fwd]
            length = u * ft * (frames - 1)
            row["path_distance"] = float(np.mean(dist) / length)
            row["path_length"] = length
            clip_pos = metric_positions(ref)
            row["skate"] = skate_ratio(clip_pos, [metric_positions(m) for m in ms], up)
            row["skate_locked"] = skate_ratio(clip_pos, [metric_positions(m) for m in lk], up)
            row["plain_skate"] = psc["skate_ratio"]
            row["plain_skate_locked"] = skate_ratio(clip_pos, [metric_positions(m) for m in locked(pms, None)], up)
            gen_pos = [em.track(m, hax, up)[0] for m in ms]
            row["jitter_generated"] = em.jitter_ratio_of([mean_jitter(p, np.ones(frames, bool)) for p in gen_pos],
                                                         src_pos)
            if name in plots.get("paths", ()):
                plots.setdefault("paths_data", []).append((name, e["name"], poly, side_fwd))
        sc = score(ref, ms, up)
        row.update(coverage=sc["coverage"], global_diversity=sc["global_diversity"], jitter=sc["jitter_ratio"],
                   plain_coverage=psc["coverage"], plain_global_diversity=psc["global_diversity"], plain_jitter=pjit)
        row["seconds"] = round(time.time() - t0, 1)
        result["edits"].append(row)
        print(f"{name}: {e['name']} done in {row['seconds']} s", flush=True)
    return result


def _parse(text: str):
    from ..learn.edit_request import parse_keep

    return parse_keep(text)


def _ground(motions, up: int) -> list[np.ndarray]:
    """The root's ground coordinates (side, forward0) per frame, file units, (F, 2) per motion."""
    from ..learn.inpaint_path import ground_axes

    side, fwd = ground_axes(up)
    out = []
    for m in motions:
        from ..motion.motion import local_transforms

        trans, _ = local_transforms(m)
        out.append(np.stack([trans[:, 0] @ side, trans[:, 0] @ fwd], axis=1))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m trainer.evaluation.editing_eval", description=__doc__.split("\n\n")[0])
    p.add_argument("--models", nargs="*", default=None, help="model folders (default: see the module docstring)")
    p.add_argument("--n", type=int, default=5, help="samples per edit")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="onnxruntime intra-op threads")
    p.add_argument("--variety", type=float, default=None,
                   help="the edits' variety (default: the model's calibrated one, as `trainer sample`; the "
                        "in-between is also run from pure noise, variety 1)")
    p.add_argument("--out", default=str(ROOT / "docs" / "editing.md"))
    p.add_argument("--doc-only", action="store_true",
                   help="write docs/editing.md again from runs/editing/results.json (the plots are not redrawn)")
    args = p.parse_args(argv)
    raw = ROOT / "runs" / "editing" / "results.json"
    if args.doc_only:
        from .editing_doc import render

        saved = json.loads(raw.read_text())
        atomic_write_text(Path(args.out), render(saved["setup"], saved["results"]))
        return 0
    models = [Path(m) for m in args.models] if args.models else [
        d for d in default_models() if _stem(d) in MAIN + TRAVEL]
    plots = {"joins": ("08_01_trimmed",), "paths": ("08_01_trimmed", "normal", "zombie")}
    t0 = time.time()
    results = []
    for d in models:
        results.append(evaluate_model(d.resolve(), args.n, args.seed, args.threads, plots, args.variety))
    setup = {"n": args.n, "seed": args.seed, "threads": args.threads, "seconds": round(time.time() - t0),
             "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
                        f"{platform.python_version()}", "load": os.getloadavg()[0],
             "models": [os.path.relpath(d.resolve(), ROOT) for d in models] if args.models else None}
    out = Path(args.out)
    raw.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(raw, json.dumps({"setup": setup, "results": results}, indent=1))
    from .editing_doc import render, write_plots

    write_plots(plots, out.parent / "editing")
    atomic_write_text(out, render(setup, results))
    print(f"wrote {out} ({setup['seconds']} s)")
    return 0


def _stem(d: Path) -> str:
    if d.name != "model":
        return d.name
    return Path(json.loads((d / "manifest.json").read_text())["training"]["source_file"]).stem


if __name__ == "__main__":
    raise SystemExit(main())
