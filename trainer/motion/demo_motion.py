"""The project's own default motion: a procedural eight-legged spider, written as BVH.

    python -m trainer demo-motion OUT.bvh [--seconds 16] [--seed 0]

Everything here is made by this file, so the clip is licence-clean. Conventions: Y up, the spider
faces +Z at rest with its left side on +X, units are centimetres, the ground is y = 0, and every
non-root joint has 3 rotation channels in ZXY order (the root adds 3 position channels).

How the clip is made, top to bottom:
1. A timeline of moves (walk with speed changes and turns, a pause, a rear-up, walk on), each
   move giving a stride frequency (Hz), a stride length (cm per cycle) and a turn (degrees).
2. The gait phase phi(t) (cycles) integrates the frequency; it stands still while the spider
   stands, and each walking stretch is rescaled so that it stops with all eight feet down.
   The body's base pose (position, heading) advances with phi, so nothing moves while phi rests.
3. Alternating tetrapod gait: legs L1 R2 L3 R4 swing while R1 L2 R3 L4 stand, then the other way.
   Each stance plants the foot where the leg's neutral spot will be at mid-stance.
4. Body bob and sway follow the phase; breathing, small leg adjustments while idle; in the
   rear-up the body pitches up and the front legs leave the ground and wave.
5. Analytic IK per leg (hip yaw, then a planar femur-tibia solve with the tarsus at a chosen
   slant) turns each foot target into joint rotations; the planted feet do not slide.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bvh import save_bvh
from ..errors import UserError
from .motion import Motion, Skeleton, from_local_transforms
from .rotations import axis_angle_matrix

MIN_SECONDS, MAX_SECONDS = 10.0, 20.0
UP = np.array([0.0, 1.0, 0.0])
ROOT_CHANNELS = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
JOINT_CHANNELS = ["Zrotation", "Xrotation", "Yrotation"]

# Legs: name, rest azimuth (degrees from forward, positive towards the spider's left), length
# scale (legs I and IV are the longest, as in real spiders), phase offset within its gait group.
LEGS = [
    ("L1", 32.0, 1.12, 0.00), ("L2", 68.0, 1.00, 0.52), ("L3", 108.0, 0.92, 0.04), ("L4", 148.0, 1.06, 0.56),
    ("R1", -32.0, 1.12, 0.50), ("R2", -68.0, 1.00, 0.02), ("R3", -108.0, 0.92, 0.54), ("R4", -148.0, 1.06, 0.06),
]
SEGMENTS = ("Coxa", "Femur", "Tibia", "Tarsus")
SEG_LEN = np.array([1.5, 6.2, 6.2, 4.0])  # cm, times the leg's length scale
HIP_RADIUS = 2.1  # cm from the thorax centre to each coxa joint
NEUTRAL_REACH = 9.6  # cm, femur joint to foot, horizontally, at the neutral stance (times scale)
BODY_HEIGHT = 5.0  # cm, root above the ground when standing
SWING = 0.36  # fraction of a gait cycle a foot is in the air
STOP_PHASES = (0.46, 0.96)  # phase fractions at which all eight feet are down (see LEGS offsets)
TARSUS_SLANT = np.radians(-68.0)  # tarsus angle from horizontal when the foot is on the ground
FRONT_LEGS = (0, 4)  # L1, R1


@dataclass
class SpiderClip:
    """A generated clip and what the generator knows about it.

    motion: the BVH motion. contacts: (F, 8) bool, foot planted on the ground, legs in LEGS order.
    segments: [(kind, start seconds, end seconds)] with kind "walk", "pause" or "rear".
    """

    motion: Motion
    contacts: np.ndarray
    segments: list[tuple[str, float, float]]


def spider_skeleton() -> Skeleton:
    """Root, Thorax, 8 legs of Coxa/Femur/Tibia/Tarsus (End Site at each tip), two pedipalps of
    two segments, and the Abdomen: 39 joints, 11 End Sites, in BVH file order."""
    names, parents, offsets, end_sites = ["Root", "Thorax"], [-1, 0], [np.zeros(3), np.array([0.0, 0.0, 1.0])], {}
    for leg, az, scale, _ in LEGS:
        d = _leg_dir(az)
        parent, off = 1, HIP_RADIUS * d
        for seg, length in zip(SEGMENTS, SEG_LEN):
            names.append(leg + seg)
            parents.append(parent)
            offsets.append(off)
            parent, off = len(names) - 1, length * scale * d
        end_sites[parent] = off
    for side, sx in (("L", 1.0), ("R", -1.0)):
        names += [side + "Palp1", side + "Palp2"]
        parents += [1, len(names) - 2]
        offsets += [np.array([0.6 * sx, -0.3, 2.2]), np.array([0.3 * sx, -0.3, 1.5])]
        end_sites[len(names) - 1] = np.array([0.1 * sx, -0.4, 1.3])
    names.append("Abdomen")
    parents.append(0)
    offsets.append(np.array([0.0, 0.4, -1.6]))
    end_sites[len(names) - 1] = np.array([0.0, 0.9, -7.0])
    channels = [list(ROOT_CHANNELS)] + [list(JOINT_CHANNELS) for _ in names[1:]]
    return Skeleton(names=names, parents=np.array(parents), offsets=np.array(offsets), channels=channels,
                    end_sites=end_sites)


def _leg_dir(az_deg: float) -> np.ndarray:
    a = np.radians(az_deg)
    return np.array([np.sin(a), 0.0, np.cos(a)])


def _rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation by `angle` (F,) radians about the unit `axis` (3,); (F, 3, 3)."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _smooth(x: np.ndarray, width: int) -> np.ndarray:
    """Two passes of a centred moving average of `width` frames, edges held; (N,) -> (N,)."""
    for _ in range(2):
        pad = np.concatenate([np.full(width, x[0]), x, np.full(width, x[-1])])
        x = np.convolve(pad, np.ones(width) / width, mode="same")[width:-width]
    return x


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


# ---------------------------------------------------------------- 1. timeline
def _timeline(seconds: float, rng: np.random.Generator) -> list[tuple[str, float, float, float, float]]:
    """Moves [(kind, seconds, frequency Hz, stride cm, turn degrees)]; the pause and the rear-up
    have fixed lengths and the three walking stretches share the rest of the clip."""
    j = lambda v, r=0.12: v * (1.0 + rng.uniform(-r, r))  # noqa: E731  seeded jitter
    walks = [  # (fraction of the stretch, frequency, stride, turn)
        [(0.30, j(1.2), j(5.0), 0.0), (0.25, j(2.0), j(7.5), j(10.0, 1)), (0.45, j(1.6), j(5.5), j(105.0))],
        [(0.35, j(2.3), j(8.0), j(-10.0, 1)), (0.20, j(1.3), j(5.0), 0.0), (0.45, j(1.5), j(5.0), j(-130.0))],
        [(0.30, j(1.1), j(4.5), 0.0), (0.40, j(2.0), j(7.5), j(45.0)), (0.30, j(1.6), j(6.0), j(-25.0))],
    ]
    pause, rear = j(2.0, 0.1), j(2.6, 0.1)
    weights = np.array([j(4.5), j(3.5), j(3.4)])
    lengths = weights / weights.sum() * (seconds - pause - rear)
    moves = []
    for k, (stretch, length) in enumerate(zip(walks, lengths)):
        moves += [("walk", frac * length, f, s, t) for frac, f, s, t in stretch]
        if k == 0:
            moves.append(("pause", pause, 0.0, 0.0, 0.0))
        elif k == 1:
            moves.append(("rear", rear, 0.0, 0.0, 0.0))
    return moves


# ---------------------------------------------------------------- 2. phase and base path
def _gait(moves, n: int, fps: float):
    """Per frame (n frames): gait phase phi (cycles), stride frequency (Hz), turn (degrees per
    cycle), base position (n, 3) cm on the ground and heading (n,) radians. Frames past the
    timeline repeat its last move."""
    ends = np.cumsum([m[1] for m in moves])
    t = np.arange(n) / fps
    idx = np.minimum(np.searchsorted(ends, t, side="right"), len(moves) - 1)
    freq = np.array([moves[i][2] for i in idx])
    stride = np.array([moves[i][3] if moves[i][2] else 0.0 for i in idx])
    turn = np.array([moves[i][4] / max(moves[i][1] * moves[i][2], 1e-9) for i in idx])
    width = max(int(round(0.25 * fps)), 1)
    freq, turn = _smooth(freq, width), _smooth(turn, width)
    stride = _smooth(np.where(freq > 0, stride, 0), width)
    # Rescale each walking stretch that ends in a stop so that phi stops with every foot down.
    dphi = freq / fps
    phi0, start = STOP_PHASES[0], 0
    stopped = dphi == 0
    for i in range(1, n):
        if stopped[i] and not stopped[i - 1]:
            run_end = phi0 + dphi[start:i].sum()
            cands = np.floor(run_end) + np.array([[k + q for q in STOP_PHASES] for k in (-1, 0, 1)]).ravel()
            cands = cands[cands > phi0 + 0.5 * (run_end - phi0)]
            target = cands[np.argmin(np.abs(cands - run_end))]
            dphi[start:i] *= (target - phi0) / (run_end - phi0)
        if not stopped[i] and stopped[i - 1]:
            start, phi0 = i, STOP_PHASES[0] + np.sum(dphi[:i])
    phi = STOP_PHASES[0] + np.concatenate([[0.0], np.cumsum(dphi[:-1])])
    heading = np.radians(np.concatenate([[0.0], np.cumsum((turn * dphi)[:-1])]))
    fwd = np.stack([np.sin(heading), np.zeros(n), np.cos(heading)], axis=-1)
    pos = np.concatenate([np.zeros((1, 3)), np.cumsum((fwd * (stride * dphi)[:, None])[:-1], axis=0)])
    return phi, dphi * fps, turn, pos, heading


def _base_pose_at(phi_q, phi, pos, heading):
    """Base position (Q, 3) and heading (Q,) at gait phases phi_q, interpolated along the path."""
    keep = np.concatenate([[True], np.diff(phi) > 1e-12])
    p, ps, hs = phi[keep], pos[keep], heading[keep]
    out = np.stack([np.interp(phi_q, p, ps[:, a]) for a in range(3)], axis=-1)
    return out, np.interp(phi_q, p, hs)


def _yaw(heading: np.ndarray) -> np.ndarray:
    return axis_angle_matrix(1, heading)


# ---------------------------------------------------------------- 3. feet
def _neutral_foot(leg: int) -> np.ndarray:
    """Neutral foot spot relative to the base path point (on the ground under the root), in the
    heading frame; (3,) cm. Radial from the thorax centre, which is 1 cm ahead of the root."""
    _, az, scale, _ = LEGS[leg]
    reach = HIP_RADIUS + scale * (SEG_LEN[0] + NEUTRAL_REACH)
    return np.array([0.0, 0.0, 1.0]) + reach * _leg_dir(az)


def _feet(phi, path, heading, t, adjust):
    """World foot targets (F, 8, 3) and contacts (F, 8) from the gait.

    adjust: {leg: (t0, t1, delta (3,))} small idle steps: the foot lifts at t0 and re-plants
    `delta` away at t1, staying there until its next swing.
    """
    F = len(phi)
    feet, contact = np.zeros((F, 8, 3)), np.zeros((F, 8), dtype=bool)
    for leg, (_, _, _, off) in enumerate(LEGS):
        p = phi - off
        k = np.floor(p)
        u = p - k
        neutral = _neutral_foot(leg)
        def target(cyc):
            bp, bh = _base_pose_at(cyc + off + (1 + SWING) / 2, phi, path, heading)
            return bp + np.einsum("fab,b->fa", _yaw(bh), neutral)
        cur, prev = target(k), target(k - 1)
        t0, t1, delta = adjust.get(leg, (np.inf, np.inf, np.zeros(3)))
        k_adj = k[np.searchsorted(t, t0)] if np.isfinite(t0) else np.nan
        ramp = np.clip((t - t0) / (t1 - t0), 0, 1) if np.isfinite(t0) else np.zeros(F)
        cur = cur + np.where(k == k_adj, ramp, 0.0)[:, None] * delta
        prev = prev + (k - 1 == k_adj)[:, None] * delta
        w = np.clip(u / SWING, 0, 1)
        h = 0.5 - 0.5 * np.cos(np.pi * w)
        lift = (1.2 + 0.25 * np.linalg.norm(cur - prev, axis=-1)) * np.sin(np.pi * w)
        swing = u < SWING
        pos = np.where(swing[:, None], prev + h[:, None] * (cur - prev), cur)
        pos[:, 1] = np.where(swing, lift, 0.0) + np.where(k == k_adj, 1.0 * np.sin(np.pi * ramp), 0.0)
        feet[:, leg] = pos
        contact[:, leg] = ~swing & ~((k == k_adj) & (ramp > 0) & (ramp < 1))
    return feet, contact


# ---------------------------------------------------------------- 5. IK
def _leg_ik(leg: int, foot_local: np.ndarray, slant: np.ndarray) -> list[np.ndarray]:
    """Local rotations (F, 3, 3) of Coxa, Femur, Tibia, Tarsus putting the tip at `foot_local`
    (F, 3), given in the thorax frame; `slant` (F,) is the tarsus angle from the leg's horizontal
    (radians, negative points down). Targets out of reach are clamped to the nearest reach."""
    _, az, scale, _ = LEGS[leg]
    d = _leg_dir(az)
    lc, lf, lb, lt = SEG_LEN * scale
    v = foot_local - HIP_RADIUS * d
    yaw = np.arctan2(v[:, 0], v[:, 2]) - np.radians(az)
    yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
    r = np.hypot(v[:, 0], v[:, 2]) - lc
    px, py = r - lt * np.cos(slant), v[:, 1] - lt * np.sin(slant)  # tarsus base, femur joint at 0
    D = np.clip(np.hypot(px, py), abs(lf - lb) + 1e-6, lf + lb - 1e-6)
    a1 = np.arctan2(py, px) + np.arccos(np.clip((lf * lf + D * D - lb * lb) / (2 * lf * D), -1, 1))
    a2 = np.arctan2(py - lf * np.sin(a1), px - lf * np.cos(a1))
    hinge = np.cross(d, UP)  # rotating the leg direction about it by +angle raises the leg
    return [axis_angle_matrix(1, yaw), _rodrigues(hinge, a1), _rodrigues(hinge, a2 - a1),
            _rodrigues(hinge, slant - a2)]


def _euler_zxy(z, x, y) -> np.ndarray:
    """(F,) degrees each -> (F, 3, 3) = Rz Rx Ry."""
    return axis_angle_matrix(2, np.radians(z)) @ axis_angle_matrix(0, np.radians(x)) @ axis_angle_matrix(1, np.radians(y))


def _window(t, t0, t1, ramp):
    """0 outside [t0, t1], 1 inside, smooth ramps of `ramp` seconds at both ends; (F,)."""
    return _smoothstep((t - t0) / ramp) * _smoothstep((t1 - t) / ramp)


# ---------------------------------------------------------------- assemble
def generate_spider(seconds: float = 16.0, fps: float = 30, seed: int = 0) -> SpiderClip:
    """The whole clip: round(seconds * fps) frames. Deterministic for a seed."""
    if not MIN_SECONDS <= seconds <= MAX_SECONDS:
        raise UserError(f"--seconds: expected {MIN_SECONDS:g} to {MAX_SECONDS:g}, got {seconds:g}")
    if not 10 <= fps <= 120:
        raise UserError(f"--fps: expected 10 to 120, got {fps:g}")
    if int(seed) != seed or seed < 0:
        raise UserError(f"--seed: expected a whole number >= 0, got {seed}")
    rng = np.random.default_rng(seed)
    moves = _timeline(seconds, rng)
    F = int(round(seconds * fps))
    pad = int(round(2.0 * fps))  # frames past the end, so the last steps land where they would
    phi, freq, turn, path, heading = _gait(moves, F + pad, fps)
    t = np.arange(F + pad) / fps
    segs, t0 = [], 0.0
    for m in moves:
        segs.append((m[0], float(t0), float(t0 + m[1])))
        t0 += m[1]
    pause = next(s for s in segs if s[0] == "pause")
    rear = next(s for s in segs if s[0] == "rear")
    ph = rng.uniform(0, 2 * np.pi, size=8)

    # Idle adjustments: two legs (not front ones) each take a small step during the pause.
    adjust = {}
    legs = rng.choice([1, 2, 3, 5, 6, 7], size=2, replace=False)
    span = pause[2] - pause[1]
    for n, leg in enumerate(legs):
        a = pause[1] + span * (0.3 + 0.3 * n)
        ang = rng.uniform(0, 2 * np.pi)
        adjust[int(leg)] = (a, a + 0.35, 1.4 * np.array([np.cos(ang), 0.0, np.sin(ang)]))
    feet, contact = _feet(phi, path, heading, t, adjust)

    # Body: bob and sway with the gait, lean into turns, breathing, the rear-up.
    act = np.clip(freq / 2.0, 0, 1)
    w_rear = _window(t, rear[1] + 0.1, rear[2] - 0.1, 0.7)
    w_front = _window(t, rear[1] + 0.5, rear[2] - 0.5, 0.45)
    breath = np.sin(2 * np.pi * 0.45 * t + ph[0])
    wave = 2 * np.pi * 1.3 * (t - rear[1])
    turn_rate = turn * freq  # degrees per second
    fwd = np.stack([np.sin(heading), np.zeros_like(t), np.cos(heading)], axis=-1)
    root_pos = path + fwd * (-1.2 * w_rear)[:, None]
    root_pos[:, 1] = (BODY_HEIGHT - 0.5 * act + 0.3 * act * np.cos(4 * np.pi * (phi - 0.15))
                      + 0.12 * breath + 2.4 * w_rear)
    root_rot = _yaw(heading) @ _euler_zxy(-0.06 * turn_rate, -34.0 * w_rear + 2.0 * act, 0 * t)
    thorax_rot = _euler_zxy(2.5 * act * np.sin(2 * np.pi * phi), 0 * t, 2.0 * act * np.sin(2 * np.pi * phi + 0.6))
    abdomen_rot = _euler_zxy(-2.0 * act * np.sin(2 * np.pi * phi - 0.5),
                             3.0 * breath - 4.0 * w_rear + 1.5 * act * np.cos(4 * np.pi * phi),
                             -3.5 * act * np.sin(2 * np.pi * phi - 0.9) - 0.08 * turn_rate)

    skel = spider_skeleton()
    J = skel.num_joints
    trans = np.broadcast_to(skel.offsets, (len(t), J, 3)).copy()
    rots = np.broadcast_to(np.eye(3), (len(t), J, 3, 3)).copy()
    trans[:, 0] = root_pos
    rots[:, 0], rots[:, 1], rots[:, J - 1] = root_rot, thorax_rot, abdomen_rot
    th_rot = root_rot @ thorax_rot
    th_pos = root_pos + np.einsum("fab,b->fa", root_rot, skel.offsets[1])

    # Front legs: in the rear-up they leave their planted spot for a waving pose in the body frame.
    for leg in FRONT_LEGS:
        sx = 1.0 if LEGS[leg][0][0] == "L" else -1.0
        wv = wave + (0.0 if sx > 0 else np.pi)
        local = np.stack([sx * (4.8 + 1.0 * np.sin(wv)), 4.5 + 3.0 * np.sin(wv), 10.5 + 1.8 * np.cos(wv)], axis=-1)
        air = th_pos + np.einsum("fab,fb->fa", th_rot, local)
        feet[:, leg] = feet[:, leg] + w_front[:, None] * (air - feet[:, leg])
        contact[:, leg] &= w_front <= 0
    for leg in range(8):
        local = np.einsum("fba,fb->fa", th_rot, feet[:, leg] - th_pos)
        slant = TARSUS_SLANT + (np.radians(60.0) * w_front if leg in FRONT_LEGS else 0.0) + 0.35 * (feet[:, leg, 1] / 3.0)
        for s, R in enumerate(_leg_ik(leg, local, np.broadcast_to(slant, t.shape))):
            rots[:, 2 + 4 * leg + s] = R

    # Pedipalps: small feeling motions, raised and waving in the rear-up.
    for n, sx in enumerate((1.0, -1.0)):
        j = 2 + 4 * 8 + 2 * n
        feel = np.sin(2 * np.pi * 0.9 * t + ph[1 + n])
        rots[:, j] = _euler_zxy(0 * t, 12 + 6 * feel - 50 * w_rear + 15 * w_rear * np.sin(wave + n * np.pi),
                                sx * (5 + 4 * np.sin(2 * np.pi * 0.6 * t + ph[3 + n])))
        rots[:, j + 1] = _euler_zxy(0 * t, 25 + 8 * feel + 10 * w_rear, 0 * t)

    motion = from_local_transforms(skel, trans[:F], rots[:F], 1.0 / fps)
    return SpiderClip(motion=motion, contacts=contact[:F], segments=segs)


def make_spider(seconds: float = 16.0, fps: float = 30, seed: int = 0) -> Motion:
    """The spider clip as a Motion (see generate_spider)."""
    return generate_spider(seconds, fps, seed).motion


def add_arguments(parser) -> None:
    parser.add_argument("out", metavar="OUT.bvh", help="where to write the BVH file")
    parser.add_argument("--seconds", type=float, default=16.0, help="clip length in seconds, 10 to 20")
    parser.add_argument("--fps", type=float, default=30, help="frames per second")
    parser.add_argument("--seed", type=int, default=0, help="random seed; the same seed gives the same clip")


def run(args) -> int:
    motion = make_spider(args.seconds, args.fps, args.seed)
    save_bvh(motion, args.out)
    print(f"wrote {args.out}: {motion.num_frames} frames at {motion.fps:g} fps, "
          f"{motion.skeleton.num_joints} joints")
    return 0
