"""Foot locking: planted feet held still within a leash, the legs bent by IK to reach them.

foot_lock(motion, reference) is the whole clean-up; web/src/core/footlock.ts is the same code in
TypeScript and shared/FOOTLOCK.md the rule both follow. Steps, per leg (trainer.motion.contacts):
1. The planted frames of each of the foot's points (contacts.planted_frames).
2. hold_offsets: one offset (F, 3) for the whole foot, sum_i w_i (target_i - p_i) /
   max(sum_i w_i, 1) over its points, p_i the point's position before locking. Each contact (a
   run of planted frames of a point, taken by first frame) holds a target path within LEASH x c
   of the point (contact_path: the forward leash pass from where the point lands, with the
   foot's offset as held then, or the backward pass from that pass's end, whichever stays closer
   to the point on average), weight 1 on its frames, blending in over the B = max(1,
   round(BLEND_SECONDS x fps)) frames before it and out over the B after (1 - k / (B + 1) on the
   k-th), its first and last targets held there (dragged to within the leash); where contacts of
   a point overlap, the larger weight. The leash bounds how far a leg is pulled from its
   generated pose.
3. The offset never moves a foot down (its up component is at least 0), so that no part of the
   foot goes deeper below the ground than generated. The foot joint's target is its position
   plus the offset; FABRIK solves the leg from the top
   (fixed) with the pose's bend kept (trainer.motion.ik); each leg joint is swung onto its solved
   segment and the foot joint keeps its global rotation, so the foot and all below it move by the
   offset alone. The root and every joint off the legs keep their channels exactly.
A frame whose solve is not finite keeps its pose before locking (never NaN).
Heights and "down" are along the up axis (1: Y, 2: Z, the manifest's features.up_axis) and the
knees' last-resort bend is the parent's forward0 (+Z for Y-up, +Y for Z-up); everything else is
vectors and distances, so a Z-up clip locks as the same clip turned Y-up does.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import rotations as rot
from .contacts import Feet, Leg, find_feet, planted_frames
from .features import FORWARD0, detect_up_axis
from .fk import end_site_positions, fk
from .ik import IK_TOLERANCE, chain_rotations, fabrik, keep_bend
from .motion import Motion, Skeleton, local_transforms, rest_positions

BLEND_SECONDS = 0.1  # the blend out after a point lifts
STRAIGHT = 1e-3     # x its reach: a leg bent less than this across its line counts as straight
LEASH = 0.5         # x c: how far a held target may trail its point before it is dragged along


@dataclass
class LockReport:
    """What foot_lock did. applied: False when it left the motion unchanged, message says why
    (one line). legs: number of legs; planted: share of (leg, frame) pairs with a non-zero offset
    weight; reach_error: largest distance from a foot joint to its target after the solve, file
    units (0 when every target is reached)."""

    applied: bool
    message: str
    legs: int = 0
    planted: float = 0.0
    reach_error: float = 0.0


def blend_frames(fps: float) -> int:
    """B, the frames of the blend out at `fps`."""
    return max(1, int(round(BLEND_SECONDS * fps)))


def contacts(planted: np.ndarray) -> list[tuple[int, int, int]]:
    """The contacts of a foot's points: (first frame, end frame (exclusive), point) per run of
    planted frames of a point in `planted` (F, P), by first frame then point."""
    out = []
    for i in range(planted.shape[1]):
        m = np.concatenate([[False], planted[:, i].astype(bool), [False]])
        out += [(int(a), int(b), i) for a, b in zip(np.flatnonzero(m[1:] & ~m[:-1]), np.flatnonzero(~m[1:] & m[:-1]))]
    return sorted(out)


def leash_pass(q: np.ndarray, start: np.ndarray, leash: float) -> np.ndarray:
    """(n, 3) a target for each of the positions q (n, 3), in their order: `start` held while
    within `leash` of the position, else dragged along to that distance."""
    out = np.empty_like(q)
    T = np.array(start, dtype=np.float64)
    for t in range(len(q)):
        d = T - q[t]
        far = float(np.linalg.norm(d))
        if far > leash:
            T = q[t] + d * (leash / far)
        out[t] = T
    return out


def contact_path(q: np.ndarray, start: np.ndarray, leash: float) -> np.ndarray:
    """(n, 3) the held target over one contact, q (n, 3) its point's positions before locking: the
    forward pass from `start` (leash_pass), and the backward pass from the forward pass's last
    target (leash_pass over q reversed), whichever stays closer to q on average (a tie: the
    forward pass). For a foot that drifts one way the backward pass holds it twice as long."""
    fwd = leash_pass(q, start, leash)
    back = leash_pass(q[::-1], fwd[-1], leash)[::-1]
    near = lambda path: float(np.linalg.norm(path - q, axis=-1).mean())  # noqa: E731
    return back if near(back) < near(fwd) else fwd


def hold_offsets(p: np.ndarray, planted: np.ndarray, blend: int, leash: float,
                 dragged: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The foot's offset (F, 3) and its largest point weight (F,) from the positions p (F, P, 3) of
    its points before locking, their planted frames (F, P) bool, the blend length in frames and
    the leash in file units (rule 2 of the module). dragged: an optional (F, P) bool array it
    fills with the frames on which a held target moves on to the next frame's (the leash drags
    it; what the evaluation counts; the result does not depend on it)."""
    F, P, _ = p.shape
    W = np.zeros((F, P))     # each point's weight per frame
    D = np.zeros((F, P, 3))  # its target minus its position
    if dragged is not None:
        dragged[:] = False
    for s, e, i in contacts(planted):
        w = W[s]
        start = p[s, i] + (w[:, None] * D[s]).sum(axis=0) / max(float(w.sum()), 1.0)  # with the foot as held
        path = contact_path(p[s:e, i], start, leash)
        for t in range(max(0, s - blend), min(F, e + blend)):
            k = s - t if t < s else (t - e + 1 if t >= e else 0)
            wt = 1.0 - k / (blend + 1.0)
            if wt > W[t, i]:
                d = path[min(max(t - s, 0), e - s - 1)] - p[t, i]
                far = float(np.linalg.norm(d))
                W[t, i], D[t, i] = wt, d * (leash / far) if far > leash else d  # blending: within the leash too
        if dragged is not None:
            dragged[s:e - 1, i] |= np.any(path[1:] != path[:-1], axis=-1)
    offset = (W[..., None] * D).sum(axis=1) / np.maximum(W.sum(axis=1), 1.0)[:, None]
    return offset, (W.max(axis=1) if P else np.zeros(F))


def _across(v: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """(F, 3) the part of v (F, 3) across the line from the chain's top to its end."""
    axis = Q[:, -1] - Q[:, 0]
    axis = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
    return v - np.sum(v * axis, axis=-1, keepdims=True) * axis


def bend_reference(skel: Skeleton, leg: Leg, Q: np.ndarray, parent_glob: np.ndarray, up_axis: int) -> np.ndarray:
    """(F, 3) the way the leg Q (F, n, 3) bends before the solve, across its top-to-end line: the
    sum of its inner joints' offsets from the top; where the pose holds the leg straight (across
    part at most STRAIGHT x its reach), the rest pose's, turned by the top's parent's global
    rotation parent_glob (F, 3, 3); where that is straight too, the parent's forward axis (+Z
    for Y-up, +Y for Z-up: knees bend forward)."""
    reach = np.linalg.norm(Q[:, -1] - Q[:, 0], axis=-1)
    bend = _across((Q[:, 1:-1] - Q[:, :1]).sum(axis=1), Q)
    rest = rest_positions(skel)[leg.chain]
    rest_bend = _across(parent_glob @ (rest[1:-1] - rest[:1]).sum(axis=0), Q)
    forward = _across(parent_glob @ FORWARD0[up_axis], Q)
    out = np.where((np.linalg.norm(rest_bend, axis=-1) <= STRAIGHT * reach)[:, None], forward, rest_bend)
    return np.where((np.linalg.norm(bend, axis=-1) <= STRAIGHT * reach)[:, None], out, bend)


def pre_bend(Q: np.ndarray, bend: np.ndarray, need: np.ndarray) -> np.ndarray:
    """The chain Q (F, n, 3) with its inner joints moved by STRAIGHT x its reach along `bend` (F, 3)
    on the frames that `need` (F,) a solve and hold it straight, so that FABRIK folds it that way
    and not back on itself."""
    reach = np.linalg.norm(Q[:, -1] - Q[:, 0], axis=-1)
    straight = np.linalg.norm(_across((Q[:, 1:-1] - Q[:, :1]).sum(axis=1), Q), axis=-1) <= STRAIGHT * reach
    nb = np.linalg.norm(bend, axis=-1)
    move = need & straight & (nb > 1e-12)
    out = np.array(Q, dtype=np.float64)
    if move.any():
        step = (STRAIGHT * reach[move] / nb[move])[:, None] * bend[move]
        out[move, 1:-1] += step[:, None]
    return out


def lock_pose(skel: Skeleton, trans: np.ndarray, rots: np.ndarray, feet: Feet, fps: float,
              leash: float = LEASH) -> tuple[np.ndarray, LockReport]:
    """Local rotations (F, J, 3, 3) with the feet locked, from local translations trans (F, J, 3)
    and rotations rots (F, J, 3, 3) at `fps`; leash in units of c (rule 2 of the module); the
    report of what was done (applied False: nothing planted)."""
    pos, glob = fk(skel.parents, trans, rots)
    points = np.concatenate([pos, end_site_positions(skel, pos, glob)], axis=1)
    out = np.array(rots, dtype=np.float64)
    blend = blend_frames(fps)
    masks = planted_frames(points, feet, fps)
    held, reach = 0, 0.0
    for leg, planted in zip(feet.legs, masks):
        offset, weight = hold_offsets(points[:, leg.points], planted, blend, leash * feet.threshold)
        offset[:, feet.up_axis] = np.maximum(offset[:, feet.up_axis], 0.0)  # never down: no deeper in the ground
        idx = np.flatnonzero(weight > 0)
        held += len(idx)
        if len(idx) == 0:
            continue
        ch = leg.chain
        top_parent = int(skel.parents[ch[0]])
        G = glob[idx, top_parent] if top_parent >= 0 else np.broadcast_to(np.eye(3), (len(idx), 3, 3))
        Q = pos[idx][:, ch]
        L = np.linalg.norm(trans[idx][:, ch[1:]], axis=-1)
        target = Q[:, -1] + offset[idx]
        bend = bend_reference(skel, leg, Q, G, feet.up_axis)
        need = np.linalg.norm(target - Q[:, -1], axis=-1) > IK_TOLERANCE * L.sum(axis=1)
        solved = keep_bend(fabrik(pre_bend(Q, bend, need), L, target), bend)
        new = chain_rotations(G, rots[idx][:, ch], trans[idx][:, ch[1:]], glob[idx, ch[-1]], solved)
        ok = np.all(np.isfinite(new), axis=(1, 2, 3)) & np.all(np.isfinite(solved), axis=(1, 2))
        for k, j in enumerate(ch):
            out[idx[ok], j] = new[ok, k]
        if ok.any():
            reach = max(reach, float(np.linalg.norm(solved[ok, -1] - target[ok], axis=-1).max()))
    F = trans.shape[0]
    share = held / max(F * len(feet.legs), 1)
    if held == 0:
        return out, LockReport(False, "foot locking does not apply: no foot is ever planted", len(feet.legs))
    msg = f"foot locking: {len(feet.legs)} feet, planted on {100 * share:.0f}% of their frames"
    return out, LockReport(True, msg, len(feet.legs), share, reach)


def with_rotations(motion: Motion, rots: np.ndarray, joints: list[int]) -> Motion:
    """The motion with the rotation channels of `joints` rewritten from local rotations rots
    (F, J, 3, 3), Euler angles continuous from the motion's own frame 0; every other channel kept."""
    skel = motion.skeleton
    data = motion.data.copy()
    starts = skel.channel_offsets()
    for j in joints:
        cols = [starts[j] + k for k, c in enumerate(skel.channels[j]) if c.endswith("rotation")]
        data[:, cols] = rot.matrix_to_euler_continuous(rots[:, j], skel.rotation_order(j), first=data[0, cols])
    return Motion(skeleton=skel, data=data, frame_time=motion.frame_time)


def foot_lock(motion: Motion, reference: Motion | None = None, up_axis: int | None = None,
              leash: float = LEASH) -> tuple[Motion, LockReport]:
    """The motion with its planted feet locked, and the report. reference: the training clip
    whose heights find the feet and their floors (same skeleton; default: the motion itself);
    up_axis: 1 (Y-up) or 2 (Z-up) (default: detected from the reference); leash: in units of c
    (hold_offsets). A skeleton with no feet and a motion that never plants a foot come back
    unchanged, the report saying why."""
    ref = motion if reference is None else reference
    if ref.skeleton.num_joints != motion.skeleton.num_joints:
        raise ValueError(f"the reference has {ref.skeleton.num_joints} joints, the motion {motion.skeleton.num_joints}")
    up = detect_up_axis(ref) if up_axis is None else int(up_axis)
    if up not in (1, 2):
        raise ValueError(f"up_axis must be 1 (Y) or 2 (Z), not {up_axis}")
    skel = motion.skeleton
    rtrans, rrots = local_transforms(ref)
    rpos, rglob = fk(skel.parents, rtrans, rrots)
    feet, why = find_feet(skel, np.concatenate([rpos, end_site_positions(skel, rpos, rglob)], axis=1), up, ref.fps)
    if feet is None:
        return motion, LockReport(False, f"foot locking does not apply: {why}")
    trans, rots = local_transforms(motion)
    new, report = lock_pose(skel, trans, rots, feet, motion.fps, leash)
    if not report.applied:
        return motion, report
    joints = sorted({j for leg in feet.legs for j in leg.chain})
    return with_rotations(motion, new, joints), report
