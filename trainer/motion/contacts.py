"""Feet and planted frames: which limb ends are feet, and when each of their points is on the ground.

The rule (shared/FOOTLOCK.md; web/src/core/contacts.ts is the same code in TypeScript):
- Points are the joints then the End Sites (joint order), as trainer.motion.fk.motion_positions.
- c = CONTACT_FRACTION x the skeleton's rest size (file units), the contact channels' threshold.
- A ground point is a non-root point whose lowest height over the reference clip comes within c of
  the clip's lowest point (the rule of the contact channels and of the skate metric).
- A limb is a leaf joint (no child joint) with three rotation channels; its tip is whichever of
  the leaf and its End Site is a ground point and meets the landing rule below (height and speed)
  on more frames of the reference (a tie: the End Site). The limb is a foot when its tip is a ground point that
  stands still on the ground in the reference: of the frames where the tip is within
  ENTER_HEIGHT c of its floor, a STILL_QUANTILE share or more move at most STILL_SPEED c per
  second (the linear percentile of numpy). A leg that shares a joint with an earlier one (file
  order) is dropped; tips whose legs end at the same foot joint make one foot.
- Its leg goes up from the leaf to the joint where the leg meets the body: it stops below the
  first joint that is the root, has no three-axis rotation channels, or has two or more child
  branches of two joints or more that are not wholly made of ground points (a chicken's toes
  belong to its foot, a spider's legs to its body). A leg needs two joints (one segment) to bend.
- The foot joint is the leaf, moved up the leg while the joint above it is a ground point, but
  never higher than the leg's third joint (its second on a two-joint leg), so that at least two
  segments (one on a short leg) bend. The foot's points are its tips.
- A point is planted at frame t (hysteresis, speeds by central differences as np.gradient):
  it becomes planted when its height is within ENTER_HEIGHT c of its floor (its lowest height in
  the reference) and its speed is at most ENTER_SPEED c per second; it stays planted while
  within EXIT_HEIGHT c and at most EXIT_SPEED c per second.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .features import CONTACT_FRACTION
from .motion import Skeleton

ENTER_HEIGHT = 0.25  # x c: a point lands within this of its floor ...
ENTER_SPEED = 4.0    # x c per second: ... moving at most this fast
EXIT_HEIGHT = 0.5    # x c: and stays planted while within this, however fast
STILL_QUANTILE = 0.25  # a limb end is a foot when this share of its frames near its floor in the
STILL_SPEED = 1.25     # reference clip move at most this x c per second


@dataclass
class Leg:
    """One leg. chain: joint indices from the top (below where the leg meets the body) down to the
    foot joint (chain[-1]), at least two. points: the foot's ground points, indices into the
    joints-then-End-Sites array (J + E). floors: (len(points),) each point's lowest height in the
    reference clip, file units. points are the foot's limb tips."""

    chain: list[int]
    points: list[int]
    floors: list[float]


@dataclass
class Feet:
    """The feet of one skeleton: up_axis 1 (Y) or 2 (Z), threshold c in file units, the legs."""

    up_axis: int
    threshold: float
    legs: list[Leg]

    def to_json(self) -> dict:
        return {"up_axis": self.up_axis, "threshold": self.threshold,
                "legs": [{"chain": l.chain, "points": l.points, "floors": l.floors} for l in self.legs]}


def point_joints(skel: Skeleton) -> list[int]:
    """(J + E,) the joint each point belongs to: a joint itself, an End Site its parent joint."""
    ep, _ = skel.end_site_list()
    return list(range(skel.num_joints)) + [int(e) for e in ep]


def _three_axis(skel: Skeleton, j: int) -> bool:
    order = skel.rotation_order(j)
    return len(order) == 3 and len(set(order)) == 3


def _subtree_sizes(parents: np.ndarray) -> list[int]:
    sizes = [1] * len(parents)
    for j in range(len(parents) - 1, 0, -1):
        sizes[int(parents[j])] += sizes[j]
    return sizes


def _grounded(skel: Skeleton, ground: np.ndarray, children: list[list[int]]) -> list[bool]:
    """(J,) whether every point of each joint's subtree (its joints and End Sites) is a ground point."""
    owner = point_joints(skel)
    out = [bool(ground[j]) for j in range(skel.num_joints)]
    for k in range(skel.num_joints, len(owner)):
        out[owner[k]] = out[owner[k]] and bool(ground[k])
    for j in range(skel.num_joints - 1, 0, -1):
        p = int(skel.parents[j])
        out[p] = out[p] and out[j]
    return out


def leg_chain(skel: Skeleton, leaf: int, children: list[list[int]], sizes: list[int], grounded: list[bool]) -> list[int]:
    """Joints from below where the leg meets the body down to `leaf`: up from the leaf while the
    next joint up is not the root, has three rotation axes and has fewer than two child branches
    of two joints or more that are not wholly on the ground (toes are part of the foot)."""
    chain, a = [leaf], int(skel.parents[leaf])
    while a > 0 and _three_axis(skel, a) and sum(1 for ch in children[a] if sizes[ch] >= 2 and not grounded[ch]) < 2:
        chain.insert(0, a)
        a = int(skel.parents[a])
    return chain


def _speeds(p: np.ndarray, fps: float) -> np.ndarray:
    """(F, P) speeds in file units per second of positions p (F, P, 3), by np.gradient."""
    v = np.gradient(p, axis=0) if p.shape[0] > 1 else np.zeros_like(p)
    return np.linalg.norm(v, axis=-1) * fps


def quantile(x: np.ndarray, q: float) -> float:
    """numpy's default (linear) percentile of a non-empty 1-D array, q in [0, 1]."""
    x = np.sort(np.asarray(x, dtype=np.float64))
    pos = q * (len(x) - 1)
    lo = int(np.floor(pos))
    hi = min(lo + 1, len(x) - 1)
    return float(x[lo] + (x[hi] - x[lo]) * (pos - lo))


def find_feet(skel: Skeleton, ref_points: np.ndarray, up_axis: int, fps: float) -> tuple[Feet | None, str]:
    """The feet of `skel` from a reference clip's point positions ref_points (F, J + E, 3), file
    units, at `fps` (rule in the module docstring). Returns (Feet, "") or (None, a one-line reason)."""
    J = skel.num_joints
    owner = point_joints(skel)
    ref = np.asarray(ref_points, dtype=np.float64)
    low = ref[..., up_axis].min(axis=0)  # (J + E,)
    c = CONTACT_FRACTION * skel.rest_size()
    ground = low - low.min() <= c
    ground[0] = False
    sizes = _subtree_sizes(skel.parents)
    children: list[list[int]] = [[] for _ in range(J)]
    for j in range(1, J):
        children[int(skel.parents[j])].append(j)
    grounded = _grounded(skel, ground, children)
    feet: dict[int, tuple[list[int], list[int]]] = {}  # foot joint -> (leg chain, tips)
    used: set[int] = set()
    near = still = 0
    speeds = _speeds(ref, fps)  # (F, J + E)
    stands = (ref[..., up_axis] - low <= ENTER_HEIGHT * c) & (speeds <= ENTER_SPEED * c)  # the landing rule
    for leaf in range(1, J):
        candidates = [k for k in range(len(owner)) if owner[k] == leaf and ground[k]]  # the leaf, its End Site
        if children[leaf] or not candidates or not _three_axis(skel, leaf):
            continue
        counts = [int(stands[:, k].sum()) for k in candidates]
        tip = candidates[len(counts) - 1 - int(np.argmax(counts[::-1]))]  # most often standing; a tie: the End Site
        near += 1
        h = ref[:, tip, up_axis] - low[tip]
        low_frames = h <= ENTER_HEIGHT * c
        if quantile(speeds[low_frames, tip], STILL_QUANTILE) > STILL_SPEED * c:
            continue
        still += 1
        chain = leg_chain(skel, leaf, children, sizes, grounded)
        if len(chain) < 2:
            continue
        lowest = 2 if len(chain) >= 3 else 1
        f = len(chain) - 1
        while f - 1 >= lowest and ground[chain[f - 1]]:
            f -= 1
        foot = chain[f]
        if foot in feet:
            feet[foot][1].append(tip)
        elif not used & set(chain[:f + 1]):
            feet[foot] = (chain[:f + 1], [tip])
            used |= set(chain[:f + 1])
    legs = [Leg(ch, tips, [float(low[k]) for k in tips]) for _, (ch, tips) in sorted(feet.items())]
    if not legs:
        if near == 0:
            return None, "no feet: no limb end comes near the ground"
        if still == 0:
            return None, "no feet: no limb end near the ground ever stands still on it in the clip"
        return None, "no feet: no limb end standing on the ground has a leg of two joints above it to bend"
    return Feet(int(up_axis), float(c), legs), ""


def planted_frames(points: np.ndarray, feet: Feet, fps: float) -> list[np.ndarray]:
    """Per leg, (F, P) bool: whether each of its points is planted at each frame (the hysteresis
    rule of the module docstring). points: (F, J + E, 3) positions of the motion, file units."""
    c, up = feet.threshold, feet.up_axis
    out = []
    for leg in feet.legs:
        p = np.asarray(points, dtype=np.float64)[:, leg.points]  # (F, P, 3)
        F = p.shape[0]
        h = p[..., up] - np.asarray(leg.floors)
        speed = _speeds(p, fps)
        enter = (h <= ENTER_HEIGHT * c) & (speed <= ENTER_SPEED * c)
        stay = h <= EXIT_HEIGHT * c
        on = np.zeros_like(enter)
        state = np.zeros(enter.shape[1], dtype=bool)
        for t in range(F):
            state = enter[t] | (state & stay[t])
            on[t] = state
        out.append(on)
    return out
