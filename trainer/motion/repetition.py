"""How much a clip repeats itself, and the receptive field that follows from it.

repetition(motion) is the share of the clip's half-second windows that have a near twin
elsewhere in the clip: another window, not overlapping it, closer than TWIN_DISTANCE in the
window distance of trainer.motion.metrics (joint positions in rest sizes at 30 fps, each window moved
so that its first frame's root is at the origin facing forward). A walk of several steps or an
idle with repeated pecks scores high; a dance that never does the same thing twice scores low.

Why it picks the receptive field: a single-example model varies the clip only where its view
(the receptive field) is ambiguous, where the same context occurs at two places with different
futures. A clip full of twins has such places at any scale, so a short view is enough to stay
seamless and leaves the most room to recombine; with a long view the model learns the one
path through the clip and copies it. A clip with few twins must be seen longer to be
reproduced at all. TrainConfig.rf_fraction = 0 (the default) uses rf_fraction_for(repetition).
"""
from __future__ import annotations

import math

import numpy as np

from .motion import Motion

WINDOW_SECONDS = 0.5      # the window a twin must match (15 frames at 30 fps)
TWIN_DISTANCE = 0.05      # rest sizes: the coverage threshold of trainer.motion.metrics
MAX_WINDOWS = 1500        # longer clips are compared at a stride (cost grows with its square)

# rf_fraction = max(RF_SCALE * (1 - repetition), RF_MIN), fitted on the four clips of
# docs/quality.md (see "Receptive field from repetition" there).
RF_SCALE = 0.35
RF_MIN = 0.02


def repetition(motion: Motion, up_axis: int | None = None) -> float:
    """Share in [0, 1] of the clip's WINDOW_SECONDS windows with a non-overlapping twin closer
    than TWIN_DISTANCE. 0 for a clip too short to hold two windows. up_axis: 1 | 2 | None
    (detect, trainer.motion.features.detect_up_axis)."""
    from .features import detect_up_axis
    from .metrics import aligned_windows, at_metric_fps, normalized_track, rms_distances, root_heading_axis

    m = at_metric_fps(motion)
    w = max(2, round(WINDOW_SECONDS * m.fps))
    if m.num_frames < 2 * w:
        return 0.0
    up = detect_up_axis(m) if up_axis is None else int(up_axis)
    pos, theta = normalized_track(m, root_heading_axis(m, up), up)
    stride = max(1, math.ceil((m.num_frames - w + 1) / MAX_WINDOWS))
    win = aligned_windows(pos, theta, up, w, stride)
    starts = np.arange(len(win)) * stride
    twins = np.zeros(len(win), dtype=bool)
    for i0 in range(0, len(win), 256):  # rows in blocks: memory 256 x N
        d = rms_distances(win[i0:i0 + 256], win, w * pos.shape[1])
        overlap = np.abs(starts[i0:i0 + 256, None] - starts[None, :]) < w
        d[overlap] = np.inf
        twins[i0:i0 + 256] = d.min(axis=1) < TWIN_DISTANCE
    return float(twins.mean())


def rf_fraction_for(rep: float) -> float:
    """The receptive field, as a share of the clip's frames, for a clip of repetition `rep`."""
    return float(max(RF_MIN, RF_SCALE * (1.0 - rep)))
