"""Golden vectors of conditioning by inpainting (trainer/learn/inpaint*.py) for the web side:
shared/vectors/inpaint.json.

Written by trainer.contract.vectors_sampler.write with its tiny model and clip (small_motion(48),
5 joints Root, Spine, Neck:1, Head, Tail; 37 channels; 30 fps): keep_mask cases (the mask and
x_known of kept pieces, with and without joints) and requests that must be refused, joint_channels
and meeting_channels of joint sets, clip_travel and path_root for a line and a circle, inpaint_x0
on small arrays, and whole runs of the tiny net, seed 7, B = 2, 16 frames: 5-step DDIM and 5-call
DPM-Solver++(2M) with a mask (two whole-frame pieces and one Spine-subtree piece), and a 5-step
DDIM run from an SDEdit start (variety 0.5) with the same mask, and a join-blend case (blend_joins of
trainer/learn/inpaint_joins.py on a small (2, 6, 24) motion: runs ending and starting, a keyframe, a
keyframe on frame 0, a gap shorter than the width, a channel fixed on every frame). Numbers rounded to 7 significant
digits as sampler.json's; the web side checks them within 1e-4.
"""
from __future__ import annotations

import numpy as np

from ..errors import UserError
from ..learn import rng
from ..learn.diffusion import Diffusion
from ..learn.inpaint import context_guide, inpaint_x0, keep_mask, merge, start_clean
from ..learn.inpaint_joins import blend_joins, join_width
from ..learn.inpaint_parts import joint_channels, meeting_channels
from ..learn.inpaint_path import circle_points, clip_travel, line_points, path_root
from ..learn.sdedit import start_windows, variety_step
from ..learn.solvers import dpmpp2m_sample

FT = 1.0 / 30.0
# (pieces in seconds, output frames, joints or None)
KEEP_CASES = [
    ([(0.0, 0.1, 0.0)], 8, None),                        # frames 0..3 at 0..3
    ([(0.5, 0.5, 0.2)], 8, None),                        # a keyframe: source 15 at output 6
    ([(0.1, 0.2, 0.0), (1.0, 1.1, 0.35)], 16, None),     # an in-between: 3..6 at 0..3, 30..33 at 11..14 (10.5 rounds up)
    ([(0.05, 0.15, 0.1)], 8, ["Neck:1"]),                # 1.5 -> 2 .. 4.5 -> 5 at 3..6, Neck:1 and Head only
    ([(1.5, 1.566, 0.0)], 4, ["Root"]),                  # the root named: every channel
]
REFUSED = [  # (pieces, output frames, why) that keep_mask refuses
    ([(0.0, 1.6, 0.0)], 60, "ends past the source's last frame 47"),
    ([(0.0, 0.3, 0.2)], 14, "ends at output frame 15 of 14"),
    ([(0.0, 0.2, 0.0), (0.5, 0.6, 0.2)], 16, "the second piece (output 6..9) overlaps the first (0..6)"),
    ([(0.3, 0.2, 0.0)], 16, "SRC_END before SRC_START"),
]
JOINT_SETS = [["Spine"], ["Neck:1"], ["Head"], ["Tail"], ["Head", "Tail"], ["Spine", "Head"], ["Root"]]
SPINE_PIECE = ([(0.8, 1.0, 0.2)], ["Spine"])  # source 24..30 at output 6..12, Spine and below


def run_mask(clip: np.ndarray, frames: int, spec, skeleton: dict) -> tuple[np.ndarray, np.ndarray]:
    """The runs' request (C, frames): whole frames 2..4 from source 10..12, whole frames 14..15
    from source 40..41, and the Spine subtree on frames 6..12 from source 24..30."""
    whole = keep_mask(clip, [(10 * FT, 12 * FT, 2 * FT), (40 * FT, 41 * FT, 14 * FT)], FT, frames)
    pieces, names = SPINE_PIECE
    part = keep_mask(clip, pieces, FT, frames, joint_channels(spec, skeleton, names))
    return merge(whole, part)


JOIN_WIDTH = 6
CONTEXT_WIDTH = 3  # the keep cases' context_guide width
RUN_CONTEXT = 1  # the runs' context_guide width


def _joins(r) -> dict:
    """blend_joins on a seeded (2, 6, 24) motion with a mask of every kind of join."""
    g = np.random.default_rng(5)
    t = np.arange(24)
    z = np.sin(0.25 * t[None, None] + g.uniform(0, 6, size=(2, 6, 1))) + 0.3 * g.normal(size=(2, 6, 24))
    z = np.asarray(r(z))  # the inputs as written, so both sides start from the same numbers
    mask = np.zeros((2, 6, 24))
    mask[0, 0, :8] = 1          # a run ends at 7, generated to the end
    mask[0, 1, 15:] = 1         # generated frames enter a run at 15
    mask[0, 2, 12] = 1          # a keyframe
    mask[0, 3, [0, 20]] = 1     # a keyframe on frame 0 and one near the end
    mask[1, 0, :6] = 1
    mask[1, 0, 10:14] = 1       # a gap of 4 frames (6..9), shorter than the width: W = 3
    mask[1, 0, 15:] = 1         # a gap of one frame (14): no offset
    mask[1, 1, :] = 1           # fixed on every frame: no join
    mask[1, 2, 3:5] = 1         # a run of two frames
    return {"width": JOIN_WIDTH, "z": z.tolist(), "mask": mask.astype(int).tolist(),
            "out": r(blend_joins(z, mask, JOIN_WIDTH))}


def _keep_cases(clip, spec, skeleton, r) -> list[dict]:
    out = []
    for pieces, frames, names in KEEP_CASES:
        ch = None if names is None else joint_channels(spec, skeleton, names)
        x_known, mask = keep_mask(clip, pieces, FT, frames, ch)
        x_ctx, ctx = context_guide(clip, pieces, FT, frames, CONTEXT_WIDTH)
        out.append({"pieces": [list(p) for p in pieces], "frames": frames, "joints": names,
                    "fixed_frames": [int(i) for i in np.flatnonzero(mask.max(axis=0) > 0)],
                    "fixed_channels": [int(c) for c in np.flatnonzero(mask.max(axis=1) > 0)],
                    "mask": mask.astype(int).tolist(), "x_known": r(x_known),
                    "context": {"width": CONTEXT_WIDTH, "frames": [int(i) for i in np.flatnonzero(ctx.max(axis=0) > 0)],
                                "x_guide": r(x_ctx)}})
    return out


def _refused(clip) -> list[dict]:
    out = []
    for pieces, frames, why in REFUSED:
        try:
            keep_mask(clip, pieces, FT, frames)
        except UserError:
            out.append({"pieces": [list(p) for p in pieces], "frames": frames, "why": why})
            continue
        raise AssertionError(f"keep_mask accepted {pieces} for {frames} frames ({why})")
    return out


def _paths(manifest: dict, clip: np.ndarray, r) -> dict:
    feats, norm = manifest["features"], manifest["normalization"]
    x = clip * np.asarray(norm["std"])[:, None] + np.asarray(norm["mean"])[:, None]
    speed, phi = clip_travel(x, feats)
    u = speed / FT
    rows = [s for s in feats["slices"] if s["kind"] in ("root_velocity", "yaw_rate")]
    channels = [c for s in rows for c in range(s["offset"], s["offset"] + s["size"])]
    out = {"clip_travel": {"speed_per_frame": float(f"{speed:.12g}"), "phi": float(f"{phi:.12g}"),
                           "speed_per_second": float(f"{u:.12g}")}, "channels": channels, "cases": []}
    u = float(f"{u:.7g}")  # as written, so the web side starts from the same numbers
    for name, pts, closed, frames in [("line", line_points(u * FT * 15 + 1.0), False, 16),  # 1 unit to spare
                                      ("circle:20", circle_points(20.0), True, 16),
                                      ("points", np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 30.0]]), False, 12)]:
        xk, mask, start = path_root(pts, frames, FT, u, feats, norm, phi, closed)
        out["cases"].append({"path": name, "points": r(pts), "closed": closed, "frames": frames, "speed": u,
                             "phi": float(f"{phi:.12g}"), "x_known": r(xk[channels]),
                             "values": r((xk * np.asarray(norm["std"])[:, None] + np.asarray(norm["mean"])[:, None])[channels]),
                             "mask_channels": [int(c) for c in np.flatnonzero(mask.max(axis=1) > 0)],
                             "start": {"position": r(start["position"]), "yaw": float(f"{start['yaw']:.12g}")}})
    return out


def inpaint_vectors(diff: Diffusion, ref, clip: np.ndarray, manifest: dict, spec, seed: int, batch: int,
                    frames: int, steps: int, r) -> dict:
    """The document of inpaint.json; ref: the float64 reference net, clip: the tiny model's
    normalized clip (C, 48), r: the 7-digit rounding of vectors_sampler."""
    skeleton = manifest["skeleton"]
    C = clip.shape[0]
    g = np.random.default_rng(3)
    x0s, known = g.normal(size=(2, 3, 4)), g.normal(size=(2, 3, 4))
    m = (g.uniform(size=(2, 3, 4)) < 0.5).astype(float)
    x_known, mask = run_mask(clip, frames, spec, skeleton)
    xk_b, m_b = np.repeat(x_known[None], batch, 0), np.repeat(mask[None], batch, 0)
    from ..learn.inpaint import Inpaint, keep_guide

    pieces = [(10 * FT, 12 * FT, 2 * FT), (40 * FT, 41 * FT, 14 * FT)] + SPINE_PIECE[0]
    # as build_request: every kept piece guides its neighbourhood with the source's frames there (here within
    # RUN_CONTEXT frames, so that the clip window still starts frame 0 and the start's blend meets it), and its own frames
    x_guide, guide = merge(context_guide(clip, pieces, FT, frames, RUN_CONTEXT), keep_guide(clip, pieces, FT, frames))
    req = Inpaint(xk_b, m_b, None, np.repeat(x_guide[None], batch, 0), np.repeat(guide[None], batch, 0),
                  join_width(manifest))  # the joins of every replaced x0 blended, as sample_features sets it
    noise_fn = lambda k: rng.batch_noise(seed, k, batch, C, frames)  # noqa: E731
    ddim = diff.ddim_sample(ref, noise_fn, steps=steps, eta=0.0, inpaint=req)
    dpm = dpmpp2m_sample(diff, ref, noise_fn, steps, inpaint=req)
    t0 = variety_step(0.5, diff.T)
    clean = req.blend_start(start_clean(start_windows(clip, seed, batch, frames), req))
    x_start = diff.q_sample(clean, np.full(batch, t0), noise_fn(0))
    sdedit = diff.ddim_sample(ref, noise_fn, steps=steps, eta=0.0, x_start=x_start, t_start=t0, inpaint=req)
    parts = [{"joints": n, "channels": joint_channels(spec, skeleton, n).tolist(),
              "meeting_channels": meeting_channels(spec, skeleton, n).tolist()} for n in JOINT_SETS]
    return {
        "about": ("trainer/learn/inpaint.py, inpaint_parts.py, inpaint_path.py and 'Conditioning by inpainting' of "
                  "shared/DIFFUSION.md; net = tiny/model.onnx, clip = the tiny model's normalized clip (C x 48, in "
                  "sdedit.json run.clip), frame_time 1/30. keep: keep_mask(clip, pieces (seconds), frames, "
                  "joint_channels(joints) or all) -> mask and x_known (C x frames); refused: requests keep_mask "
                  "must refuse; joint_channels / meeting_channels: channel indices; paths: path_root(points, frames, "
                  "frame_time, speed, features, normalization, phi, closed) -> x_known on `channels` (root_velocity "
                  "then yaw_rate rows, normalized; values: the same denormalized, file units and radians per frame; a circle's points are from its definition, the rounded ones here are for reading), mask_channels, start; inpaint_x0: x0, x_known, mask, out (2 x 3 x 4); "
                  "runs: seed 7, B = 2, 16 frames, the mask below on every sample, join_width = join_width(the tiny manifest) (every replaced x0 and the SDEdit start's clean motion blended): ddim (5 steps, eta 0), dpmpp2m "
                  "(5 calls), sdedit (variety 0.5 -> t0, 5 DDIM steps from q_sample(start_clean(clip windows, the request "
                  "with its guide) blended against start_mask (the mask and the guide), t0, draw 0)); guide: merge(context_guide(clip, "
                  "the whole pieces and the Spine piece, context_width), keep_guide(clip, the same pieces)) -> x_guide and guide (C x frames; only "
                  "the SDEdit start reads them); runs.context_width: that width; keep[].context: context_guide(clip, pieces, frames, width) -> the guided output frames and x_guide; final: the returned normalized motion (B x C x L)"),
        "frame_time": FT,
        "keep": _keep_cases(clip, spec, skeleton, r),
        "refused": _refused(clip),
        "joint_sets": parts,
        "paths": _paths(manifest, clip, r),
        "joins": _joins(r),
        "inpaint_x0": {"x0": r(x0s), "x_known": r(known), "mask": m.astype(int).tolist(),
                       "out": r(inpaint_x0(x0s, known, m))},
        "runs": {"seed": seed, "batch": batch, "frames": frames, "channels": C, "steps": steps,
                 "join_width": join_width(manifest), "context_width": RUN_CONTEXT,
                 "mask_pieces": {"whole": [[10 * FT, 12 * FT, 2 * FT], [40 * FT, 41 * FT, 14 * FT]],
                                 "joints": {"pieces": [list(p) for p in SPINE_PIECE[0]], "names": SPINE_PIECE[1]}},
                 "x_known": r(x_known), "mask": mask.astype(int).tolist(),
                 "x_guide": r(x_guide), "guide": guide.astype(int).tolist(),
                 "ddim": {"final": r(ddim)}, "dpmpp2m": {"final": r(dpm)},
                 "sdedit": {"variety": 0.5, "t0": t0, "x_start": r(x_start), "final": r(sdedit)}},
    }
