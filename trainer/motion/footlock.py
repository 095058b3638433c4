"""Foot locking: planted feet held where they landed, the legs bent by IK to reach them.

foot_lock(motion, reference) is the whole clean-up; web/src/core/footlock.ts is the same code in
TypeScript and shared/FOOTLOCK.md the rule both follow. Steps, per leg (trainer.motion.contacts):
1. The planted frames of each of the foot's points (contacts.planted_frames).
2. hold_offsets: one offset (F, 3) for the whole foot. A point holds a target from the frame it
   lands; the offset is sum_i w_i (target_i - p_i) / max(sum_i w_i, 1) over the holding points,
   p_i the point's position before locking and w_i its weight: 1 while planted, then down to 0 in
   a straight line over the B = max(1, round(BLEND_SECONDS x fps)) frames after it lifts. A
   landing point's target is chosen so that the offset does not change on its landing frame (no
   pop going in); the ramp after lifting is the blend out. The leash: a target that ends up
   farther than LEASH x c from its point (the generated foot slid away under it) is dragged
   along to that distance, which bounds how far a leg is pulled from its generated pose.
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


def hold_offsets(p: np.ndarray, planted: np.ndarray, blend: int, leash: float,
                 dragged: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The foot's offset (F, 3) and its largest point weight (F,) from the positions p (F, P, 3) of
    its points before locking, their planted frames (F, P) bool, the blend-out length in frames
    and the leash in file units (rule 2 of the module). dragged: an optional (F, P) bool array it
    fills with the frames on which the leash drags each point's target (what the evaluation
    counts; the result does not depend on it)."""
    F, P, _ = p.shape
    offset, weight = np.zeros((F, 3)), np.zeros(F)
    target = np.zeros((P, 3))
    held = np.zeros(P, dtype=bool)   # holding a target (planted or blending out)
    since = np.zeros(P, dtype=np.int64)  # frames since it lifted (0 while planted)
    for t in range(F):
        w = np.zeros(P)
        new = []
        for i in range(P):
            if planted[t, i]:
                if held[i] and since[i] == 0:
                    w[i] = 1.0
                else:
                    new.append(i)
            elif held[i]:
                since[i] += 1
                if since[i] > blend:
                    held[i] = False
                else:
                    w[i] = 1.0 - since[i] / (blend + 1.0)
        d = target - p[t]
        far = np.linalg.norm(d, axis=-1)
        pull = held & (far > leash)
        if pull.any():  # the leash: a target stays within `leash` of its point, dragged along
            d[pull] *= (leash / far[pull])[:, None]
            target[pull] = p[t, pull] + d[pull]
        if dragged is not None:
            dragged[t] = pull
        S = (w[:, None] * d).sum(axis=0)
        W = float(w.sum())
        before = S / max(W, 1.0)
        if new:
            n = len(new)
            d_new = (before * (W + n) - S) / n
            for i in new:
                target[i] = p[t, i] + d_new
                held[i], since[i], w[i] = True, 0, 1.0
            S = S + n * d_new
            W += n
        offset[t] = S / max(W, 1.0)
        weight[t] = w.max() if P else 0.0
    return offset, weight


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
