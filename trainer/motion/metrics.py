"""Quality metrics of generated motions against the one training clip.

Everything is measured on FK joint and End Site positions divided by the skeleton's rest size
(Skeleton.rest_size(), the diagonal of the rest pose's bounding box), after resampling every
motion to 30 fps, so the numbers do not depend on the file's units or frame rate.

Two ways of looking at a motion:
- windows: a window of w frames is moved on the ground plane so that its first frame's root is
  at the origin horizontally (height kept) and faces forward0 (+Z for Y-up, +Y for Z-up; see
  trainer.motion.features). Root travel inside the window counts; where the clip stands and which way
  it faces do not. The distance of two windows is the root-mean-square joint distance over all
  their frames and joints, in rest sizes.
- poses: each frame on its own, joints relative to the root with the heading removed; the cost
  of two frames is their RMS joint distance.
Heading is the yaw about the up axis of the root's local axis that stays most horizontal in the
INPUT (the same axis is used for the samples).

score() returns (all floats):
- coverage: GANimator's (evaluate.py), per sample then averaged: for each sample, the share of
  the input's 30-frame windows whose nearest 30-frame window in that sample is closer than 0.05;
  the mean over the samples. 1 = every sample shows every part of the input.
- coverage_union: the same share with the nearest window taken over all samples together (a
  window counts when any sample reproduces it); >= coverage.
- local_diversity: mean over the generated 15-frame windows of the distance to the nearest
  input 15-frame window. 0 = every short piece is copied from the input.
- global_diversity: GANimator's patched nearest neighbour on poses: the cheapest cut of a
  generated motion into segments of at least 30 frames, each aligned with a contiguous piece of
  the input, as cost per frame; mean over samples. 0 = a re-cut of the input in long pieces.
- jitter_ratio: mean norm of the second difference of joint positions, generated over input.
- skate_ratio: foot sliding, generated over input (skate_ratio(): the horizontal speed of the
  input's ground points while they are down).
- reproduction_score, diversity_score, harmonic_mean: SinMDM's combined score (24-frame
  windows), see sinmdm_scores().
"""
from __future__ import annotations

import numpy as np

from ..errors import UserError
from .features import CONTACT_FRACTION, detect_up_axis, heading_angle, up_rotation
from .fk import end_site_positions, fk
from .motion import Motion, local_transforms
from .resample import resample

METRIC_FPS = 30.0
Track = tuple[np.ndarray, np.ndarray]  # (positions (F, K, 3) in rest sizes, heading (F,) radians)


# ---------------------------------------------------------------------------------------------
# Geometry: normalized positions, heading, windows and poses
# ---------------------------------------------------------------------------------------------

def root_heading_axis(motion: Motion, up_axis: int) -> np.ndarray:
    """(3,) the root's local axis (a unit coordinate axis) that stays most horizontal over the
    motion: the one whose mean |component along up| is smallest (as trainer.motion.features.make_spec)."""
    _, rots = local_transforms(motion)
    tilt = np.abs(rots[:, 0, up_axis, :]).mean(axis=0)  # |(R e_k) . up| per local axis k
    return np.eye(3)[int(np.argmin(tilt))]


def at_metric_fps(motion: Motion, fps: float = METRIC_FPS) -> Motion:
    """The motion resampled to `fps` (unchanged when it runs within 0.1% of that rate)."""
    if abs(motion.fps - fps) <= 1e-3 * fps:  # 0.1%: files write 0.033333 for 1/30
        return motion
    return resample(motion, fps)


def normalized_track(motion: Motion, heading_axis: np.ndarray, up_axis: int) -> Track:
    """Joint then End Site positions in rest sizes (F, K, 3), and the root heading (F,) radians."""
    pos, glob = rest_size_positions(motion)
    return pos, heading_angle(glob[:, 0], heading_axis, up_axis)


def rest_size_positions(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Joint then End Site positions divided by the rest size (F, K, 3), and the joints' global
    rotations (F, J, 3, 3) from trainer.motion.fk."""
    trans, rots = local_transforms(motion)
    pos, glob = fk(motion.skeleton.parents, trans, rots)
    pos = np.concatenate([pos, end_site_positions(motion.skeleton, pos, glob)], axis=1)
    return pos / motion.skeleton.rest_size(), glob


def aligned_windows(pos: np.ndarray, theta: np.ndarray, up_axis: int, w: int, stride: int = 1) -> np.ndarray:
    """Every w-frame window starting at frames 0, stride, 2*stride, ..., moved so that its first
    frame's root (joint 0) is at the origin horizontally, facing forward0.

    pos: (F, K, 3); theta: (F,) heading in radians. Returns (N, w * K * 3), N = (F - w) // stride + 1.
    """
    F, K, _ = pos.shape
    starts = np.arange(0, F - w + 1, stride)
    win = np.lib.stride_tricks.sliding_window_view(pos, w, axis=0)[starts]  # (N, K, 3, w)
    win = win.transpose(0, 3, 1, 2).reshape(len(starts), w * K, 3)
    origin = pos[starts, 0].copy()
    origin[:, up_axis] = 0.0
    Rinv = up_rotation(up_axis, -theta[starts])  # (N, 3, 3)
    out = (win - origin[:, None, :]) @ Rinv.transpose(0, 2, 1)  # row vectors: p @ R^T = (R p)^T
    return out.reshape(len(starts), w * K * 3)


def heading_free_poses(pos: np.ndarray, theta: np.ndarray, up_axis: int) -> np.ndarray:
    """Per-frame poses: joints relative to the root, heading removed. (F, K, 3) -> (F, K * 3)."""
    rel = pos - pos[:, :1]
    out = np.einsum("fab,fkb->fka", up_rotation(up_axis, -theta), rel)
    return out.reshape(pos.shape[0], -1)


def rms_distances(A: np.ndarray, B: np.ndarray, points: int) -> np.ndarray:
    """Pairwise RMS distances (Na, Nb) between rows of A (Na, D) and B (Nb, D), each row holding
    `points` 3D points: sqrt(|a - b|^2 / points), computed as |a|^2 + |b|^2 - 2 a.b in float64."""
    mean = A.mean(axis=0)  # a common shift leaves distances unchanged and keeps the sums small
    A, B = A - mean, B - mean
    sq = (A * A).sum(axis=1)[:, None] + (B * B).sum(axis=1)[None, :] - 2.0 * (A @ B.T)
    return np.sqrt(np.maximum(sq, 0.0) / points)


# ---------------------------------------------------------------------------------------------
# Patched nearest neighbour (GANimator)
# ---------------------------------------------------------------------------------------------

def patched_nn(cost: np.ndarray, tmin: int) -> float:
    """GANimator's patched nearest neighbour, as cost per frame.

    cost: (L, Lt) cost of generated frame i against input frame j. The generated motion is cut
    into consecutive segments of at least `tmin` frames; a segment gen[l:i] is aligned with some
    input piece inp[k:k + i - l] and costs sum_m cost[l + m, k + m]. Returns the cheapest total
    over all cuts and alignments divided by L (GANimator's G[L] / L).

    Dynamic programming over diagonals d = k - l: with A[i, d] = sum_{m < i} cost[m, m + d] a
    segment costs A[i, d] - A[l, d] (valid when k = l + d >= 0 and i + d <= Lt), so
    g(i) = min_d (A[i, d] + min_{l <= i - tmin, l >= -d} (g(l) - A[l, d])), kept as a running
    minimum over l: O(L * (L + Lt)) in numpy.
    """
    cost = np.asarray(cost, dtype=np.float64)
    L, Lt = cost.shape
    if L < tmin or Lt < tmin:
        raise ValueError(f"patched nearest neighbour needs both motions at least {tmin} frames long, got {L} and {Lt}")
    dvals = np.arange(-(L - 1), Lt)  # every diagonal d = j - i
    D = len(dvals)
    diag = np.zeros((L, D))
    m = np.arange(L)[:, None]
    j = m + dvals[None, :]
    ok = (j >= 0) & (j < Lt)
    diag[ok] = cost[np.broadcast_to(m, j.shape)[ok], j[ok]]
    A = np.concatenate([np.zeros((1, D)), np.cumsum(diag, axis=0)], axis=0)  # (L + 1, D)
    g = np.full(L + 1, np.inf)
    g[0] = 0.0
    best = np.full(D, np.inf)  # min over admitted l of g(l) - A[l, d], only where d >= -l
    for i in range(tmin, L + 1):
        l = i - tmin
        if np.isfinite(g[l]):
            cand = np.where(dvals >= -l, g[l] - A[l], np.inf)
            np.minimum(best, cand, out=best)
        valid = dvals <= Lt - i
        g[i] = np.min(np.where(valid, A[i] + best, np.inf))
    return float(g[L] / L)


# ---------------------------------------------------------------------------------------------
# SinMDM's combined score
# ---------------------------------------------------------------------------------------------

def frechet_distance(X1: np.ndarray, X2: np.ndarray) -> float:
    """Fréchet distance of the Gaussians fitted to the rows of X1 (n1, D) and X2 (n2, D):
    |mu1 - mu2|^2 + tr S1 + tr S2 - 2 tr (S1^1/2 S2 S1^1/2)^1/2, S the np.cov covariance (1/(n-1)).

    Exact in the full D dimensions without forming a D x D matrix: with centred Y = X - mu and
    S = Y^T Y / (n - 1), the eigenvalues of S1 S2 are the squared singular values of
    M = Y1 Y2^T / sqrt((n1 - 1)(n2 - 1)), so the trace of the square root is the nuclear norm of M
    (the sum of its singular values; taken from an SVD of M, not from the eigenvalues of M M^T,
    whose round-off near zero would show up magnified by the square root)."""
    Y1, Y2 = X1 - X1.mean(axis=0), X2 - X2.mean(axis=0)
    c1, c2 = max(len(X1) - 1, 1), max(len(X2) - 1, 1)
    dm = X1.mean(axis=0) - X2.mean(axis=0)
    cross = np.linalg.svd(Y1 @ Y2.T, compute_uv=False).sum() / np.sqrt(c1 * c2)
    fd = dm @ dm + (Y1 * Y1).sum() / c1 + (Y2 * Y2).sum() / c2 - 2.0 * cross
    return float(max(fd, 0.0))


def _mean_pair_distance(A: np.ndarray, points: int) -> float:
    """Mean RMS distance over all pairs of distinct rows of A (N, D); 0 for fewer than 2 rows."""
    n = len(A)
    if n < 2:
        return 0.0
    return float(rms_distances(A, A, points)[np.triu_indices(n, 1)].mean())


def _mean_matched_distance(A: np.ndarray, B: np.ndarray, points: int) -> float:
    """Mean RMS distance between row r of A and row r of B, over the rows both have."""
    n = min(len(A), len(B))
    diff = A[:n] - B[:n]
    return float(np.sqrt((diff * diff).sum(axis=1) / points).mean())


def _harmonic(values: list[float]) -> float:
    return 0.0 if min(values) <= 0.0 else len(values) / sum(1.0 / v for v in values)


def sinmdm_scores(inp: Track, gens: list[Track], up_axis: int, w: int = 24) -> dict:
    """SinMDM's reproduction / diversity trade-off, on aligned w-frame windows.

    Our reading of SinMDM (Raab et al., "Single Motion Diffusion", ICLR 2024; code
    github.com/SinMDM/SinMDM eval/eval_humanml.py and eval/eval_mixamo.py, and the authors'
    answer in that repository's issue #26 on how the harmonic mean is formed):
    - SiFID: per sample, the Fréchet distance between the statistics of the input's windows and
      of the sample's windows (every start frame), averaged over samples. SinMDM fits the
      Gaussians to windows embedded by a learned HumanML3D evaluator; no such evaluator exists
      for an arbitrary skeleton, so we fit them to the aligned windows themselves.
    - intra diversity: distance between two windows of the same motion. SinMDM draws two random
      offsets per sample; we average over all pairs of windows starting every w/2 frames, which
      is deterministic. intra_diversity_diff = |intra(samples) - intra(input)|.
    - inter diversity: distance between different samples. SinMDM's Mixamo code compares sample
      i with sample i-1 (cyclically) frame by frame; we compare their windows at the same start
      frames (every w/2 frames). With one sample, i-1 is the sample itself and it is 0, as there.
    - normalization to "higher is better" in [0, 1]: SinMDM divides by fixed norm values v (the
      90th percentile over many architectures): x / v for inter diversity and (v - x) / v for
      SiFID and the intra diff. We have no such population, so v comes from the input itself:
      v_SiFID = tr(S_input), the Fréchet distance a generator frozen at the input's mean window
      gets; v_inter = v_intra = intra(input), i.e. two independent motions should differ as much
      as two windows of the input do. Each normalized score is clipped to [0, 1].
    - harmonic_mean is SinMDM's: 3 / (1/sifid_n + 1/inter_n + 1/intra_diff_n).
    We report reproduction_score = sifid_n and diversity_score = the harmonic mean of inter_n
    and intra_diff_n, so harmonic_mean = 3 / (1/reproduction_score + 2/diversity_score).
    """
    K = inp[0].shape[1]
    points = w * K
    stride = max(1, w // 2)
    X = aligned_windows(*inp, up_axis, w)
    sifid = float(np.mean([frechet_distance(X, aligned_windows(*g, up_axis, w)) for g in gens]))
    Y = X - X.mean(axis=0)
    sifid_ref = float((Y * Y).sum() / max(len(X) - 1, 1))
    sparse = [aligned_windows(*g, up_axis, w, stride) for g in gens]
    gt_intra = _mean_pair_distance(aligned_windows(*inp, up_axis, w, stride), points)
    intra = float(np.mean([_mean_pair_distance(s, points) for s in sparse]))
    inter = float(np.mean([_mean_matched_distance(sparse[i], sparse[i - 1], points) for i in range(len(sparse))]))
    sifid_n = float(np.clip(1.0 - sifid / sifid_ref, 0.0, 1.0)) if sifid_ref > 0 else float(sifid == 0.0)
    if gt_intra > 0:
        inter_n = float(np.clip(inter / gt_intra, 0.0, 1.0))
        intra_n = float(np.clip(1.0 - abs(intra - gt_intra) / gt_intra, 0.0, 1.0))
    else:  # a frozen input: nothing to vary
        inter_n, intra_n = 0.0, float(intra == 0.0)
    # SiFID and its reference are sums over all w * K * 3 numbers of a window; reported per
    # point (mean squared distance in rest sizes) so they read like the other distances.
    return {
        "reproduction_score": sifid_n,
        "diversity_score": _harmonic([inter_n, intra_n]),
        "harmonic_mean": _harmonic([sifid_n, inter_n, intra_n]),
        "sifid": sifid / points,
        "sifid_reference": sifid_ref / points,
        "inter_diversity": inter,
        "intra_diversity": intra,
        "input_intra_diversity": gt_intra,
    }


# ---------------------------------------------------------------------------------------------
# The whole score
# ---------------------------------------------------------------------------------------------

def mean_jitter(pos: np.ndarray, frames: np.ndarray | None = None) -> tuple[float, int]:
    """Sum of |p[t+1] - 2 p[t] + p[t-1]| over frames and joints, and how many terms; pos (F, K, 3).
    frames: (F,) bool, only the accelerations centred on these frames (None: all)."""
    if pos.shape[0] < 3:
        return 0.0, 0
    acc = np.linalg.norm(pos[2:] - 2.0 * pos[1:-1] + pos[:-2], axis=-1)  # centred on frames 1..F-2
    if frames is not None:
        acc = acc[frames[1:-1]]
    return float(acc.sum()), int(acc.size)


def jitter_ratio(pos_in: np.ndarray, pos_gen: list[np.ndarray]) -> float:
    """Mean joint acceleration of the generated tracks over the input's, each the mean over all
    its frames and joints; positions (F, K, 3) in rest sizes at one frame rate (metric_positions)."""
    s_in, n_in = mean_jitter(pos_in)
    sums = [mean_jitter(p) for p in pos_gen]
    jit_in = s_in / max(n_in, 1)
    jit_gen = sum(s for s, _ in sums) / max(sum(n for _, n in sums), 1)
    return float(jit_gen / jit_in) if jit_in > 0 else (1.0 if jit_gen == 0 else float("inf"))


# The contact channels' rule (trainer.motion.features, c = CONTACT_FRACTION rest sizes), in rest sizes:
SKATE_NEAR = CONTACT_FRACTION        # ground points: their lowest point comes within c of the lowest of all
SKATE_HEIGHT = CONTACT_FRACTION / 4  # a ground point is planted within c / 4 of its own lowest height in the input


def standing_speeds(pos: np.ndarray, points: np.ndarray, up: int, floor, fps: float = METRIC_FPS,
                    height: float = SKATE_HEIGHT) -> np.ndarray:
    """The horizontal speeds (rest sizes per second) of `points` from frame t to t + 1 over the
    (t, point) pairs where the point is within `height` of its `floor` at frame t: what foot_skate
    sums. pos (F, K, 3) in rest sizes at `fps`; floor: a height in rest sizes, one per point or one
    for all. Returns (pairs,)."""
    if pos.shape[0] < 2 or len(points) == 0:
        return np.zeros(0)
    p = pos[:, points]
    planar = [a for a in range(3) if a != up]
    on = p[:-1, :, up] - np.asarray(floor, dtype=np.float64) <= height  # (F-1, P)
    speed = np.linalg.norm(np.diff(p[..., planar], axis=0), axis=-1) * fps
    return speed[on]


def foot_skate(pos: np.ndarray, points: np.ndarray, up: int, floor, fps: float = METRIC_FPS,
               height: float = SKATE_HEIGHT) -> tuple[float, int]:
    """Foot sliding: the sum of standing_speeds (the horizontal speeds of `points` on the frames
    each is within `height` of its `floor`) and how many (t, point) pairs they are."""
    speeds = standing_speeds(pos, points, up, floor, fps, height)
    return float(speeds.sum()), int(speeds.size)


def ground_points(pos_in: np.ndarray, up: int) -> tuple[np.ndarray, np.ndarray]:
    """The skate metric's points of an input (F, K, 3) in rest sizes: (indices of the points whose
    lowest height comes within SKATE_NEAR of the input's lowest point, their lowest heights)."""
    floor = pos_in[..., up].min(axis=0)  # (K,)
    points = np.flatnonzero(floor - floor.min() <= SKATE_NEAR)
    return points, floor[points]


def skate_ratio(pos_in: np.ndarray, pos_gen: list[np.ndarray], up: int, fps: float = METRIC_FPS) -> float:
    """Mean sliding speed of the generated motions' planted points over the input's (foot_skate),
    with the rule of trainer.motion.features' contact channels: the points are those whose lowest height
    in the input comes within SKATE_NEAR of the input's lowest point, and each is planted within
    SKATE_HEIGHT of its own lowest height in the input. Positions (F, K, 3) in rest sizes at `fps`
    (metric_positions). 1 = as planted as the clip; nan when the input's planted points never move."""
    points, floor = ground_points(pos_in, up)
    s_in, n_in = foot_skate(pos_in, points, up, floor, fps)
    sums = [foot_skate(p, points, up, floor, fps) for p in pos_gen]
    n_gen = sum(n for _, n in sums)
    if s_in == 0:  # no planted frame, or no sliding on any
        return float("nan")
    gen = sum(s for s, _ in sums) / n_gen if n_gen else 0.0
    return float(gen / (s_in / n_in))


def metric_positions(motion: Motion, fps: float = METRIC_FPS) -> np.ndarray:
    """Joint then End Site positions in rest sizes (F, K, 3) at `fps`: what score() measures jitter on."""
    return rest_size_positions(at_metric_fps(motion, fps))[0]


def tracks(input_motion: Motion, samples: list[Motion], up_axis: int | None, fps: float,
           need: int) -> tuple[Track, list[Track], int]:
    """(input track, sample tracks, up axis) as score() measures them: every motion at `fps`, the
    samples' heading taken about the input's root axis. UserError naming the motion when a skeleton
    differs or a motion is shorter than `need` frames."""
    if not samples:
        raise ValueError("the metrics need at least one generated sample")
    inp = at_metric_fps(input_motion, fps)
    gens = [at_metric_fps(s, fps) for s in samples]
    J = inp.skeleton.num_joints
    for k, g in enumerate(gens):
        if g.skeleton.num_joints != J or len(g.skeleton.end_sites) != len(inp.skeleton.end_sites):
            raise UserError(f"sample {k}: its skeleton has {g.skeleton.num_joints} joints, the input's has {J}")
    up = detect_up_axis(inp) if up_axis is None else int(up_axis)
    axis = root_heading_axis(inp, up)
    for name, m in [("the input", inp)] + [(f"sample {k}", g) for k, g in enumerate(gens)]:
        if m.num_frames < need:
            raise UserError(f"{name} has {m.num_frames} frames at {fps:g} fps; the metrics need at least {need}")
    return normalized_track(inp, axis, up), [normalized_track(g, axis, up) for g in gens], up


def coverage(input_motion: Motion, samples: list[Motion], up_axis: int | None = None, *,
             coverage_frames: int = 30, coverage_threshold: float = 0.05, fps: float = METRIC_FPS) -> list[float]:
    """score()'s coverage alone, one value per sample (score's coverage is their mean): the share
    of the input's windows whose nearest window in the sample is closer than the threshold."""
    t_in, t_gen, up = tracks(input_motion, samples, up_axis, fps, coverage_frames)
    return tracks_coverage(t_in, t_gen, up, coverage_frames, coverage_threshold)


def tracks_coverage(t_in: Track, t_gen: list[Track], up: int, coverage_frames: int = 30,
                    coverage_threshold: float = 0.05) -> list[float]:
    """coverage() of tracks already made by tracks() (the input's and the samples'), one value per sample."""
    K = t_in[0].shape[1]
    cov_in = aligned_windows(*t_in, up, coverage_frames)
    return [float(np.mean(rms_distances(cov_in, aligned_windows(*t, up, coverage_frames),
                                        coverage_frames * K).min(axis=1) < coverage_threshold)) for t in t_gen]


def global_diversity(input_motion: Motion, samples: list[Motion], up_axis: int | None = None, *,
                     patch_frames: int = 30, fps: float = METRIC_FPS) -> list[float]:
    """score()'s global diversity alone, one value per sample (score's global_diversity is their
    mean): GANimator's patched nearest neighbour cost per frame of the sample against the input,
    on heading-free poses, in rest sizes (0 = the input's poses in the input's order)."""
    t_in, t_gen, up = tracks(input_motion, samples, up_axis, fps, patch_frames)
    return tracks_global_diversity(t_in, t_gen, up, patch_frames)


def tracks_global_diversity(t_in: Track, t_gen: list[Track], up: int, patch_frames: int = 30) -> list[float]:
    """global_diversity() of tracks already made by tracks() (the input's and the samples'), one value per sample."""
    K = t_in[0].shape[1]
    poses_in = heading_free_poses(*t_in, up)
    return [patched_nn(rms_distances(heading_free_poses(*t, up), poses_in, K), patch_frames) for t in t_gen]


def score(input_motion: Motion, samples: list[Motion], up_axis: int | None = None, *,
          coverage_frames: int = 30, coverage_threshold: float = 0.05, local_frames: int = 15,
          patch_frames: int = 30, sinmdm_frames: int = 24, fps: float = METRIC_FPS) -> dict:
    """Score generated `samples` against the training clip `input_motion` (same skeleton).

    Every motion is resampled to `fps` first. up_axis: 1 (Y-up) or 2 (Z-up); None detects it from
    the input (trainer.motion.features.detect_up_axis). Returns floats: coverage (per sample,
    averaged), coverage_union, global_diversity,
    local_diversity, jitter_ratio, skate_ratio, reproduction_score, diversity_score, harmonic_mean, plus the
    raw SinMDM terms (sifid, sifid_reference, inter_diversity, intra_diversity,
    input_intra_diversity). Distances are RMS joint distances in rest sizes.
    """
    need = max(coverage_frames, local_frames, patch_frames, sinmdm_frames)
    t_in, t_gen, up = tracks(input_motion, samples, up_axis, fps, need)
    K = t_in[0].shape[1]

    # coverage and local diversity: nearest windows, one sample at a time
    cov_in = aligned_windows(*t_in, up, coverage_frames)
    loc_in = aligned_windows(*t_in, up, local_frames)
    nearest_cov = np.full(len(cov_in), np.inf)
    local, per_sample = [], []
    for t in t_gen:
        nearest = rms_distances(cov_in, aligned_windows(*t, up, coverage_frames), coverage_frames * K).min(axis=1)
        per_sample.append(float(np.mean(nearest < coverage_threshold)))
        np.minimum(nearest_cov, nearest, out=nearest_cov)
        local.append(rms_distances(aligned_windows(*t, up, local_frames), loc_in, local_frames * K).min(axis=1))
    local_diversity = float(np.concatenate(local).mean())

    # global diversity: patched nearest neighbour on heading-free poses
    global_div = tracks_global_diversity(t_in, t_gen, up, patch_frames)

    out = {
        "coverage": float(np.mean(per_sample)),
        "coverage_union": float(np.mean(nearest_cov < coverage_threshold)),
        "global_diversity": float(np.mean(global_div)),
        "local_diversity": local_diversity,
        "jitter_ratio": jitter_ratio(t_in[0], [t[0] for t in t_gen]),
        "skate_ratio": skate_ratio(t_in[0], [t[0] for t in t_gen], up),
    }
    out.update(sinmdm_scores(t_in, t_gen, up, sinmdm_frames))
    return out
