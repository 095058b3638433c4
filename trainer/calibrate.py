"""Output smoothing matched to the clip: the sigma that manifest.sampling.smoothing gets.

The final x0 of the sampler carries frame-to-frame noise the clip does not have, and how much
depends on the clip and on the receptive field: a short view (a clip that repeats itself, see
trainer.repetition) gives the jerkiest samples. After training, calibrate_smoothing samples a few
motions the way the app does by default (50 DDIM steps, seed 0, the clip's length), smooths
them with each candidate sigma (trainer.smoothing) and keeps the smallest sigma whose jitter
ratio (trainer.metrics.jitter_ratio: mean joint acceleration, samples over clip) is at most
TARGET_JITTER, i.e. samples as smooth as the clip itself. The network is run once; only the
cheap smoothing and FK are repeated per candidate.
"""
from __future__ import annotations

from .motion import Motion

SIGMAS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)  # candidates, frames
TARGET_JITTER = 1.0
SAMPLES = 3


def calibrate_smoothing(manifest: dict, net, clip_motion: Motion, n: int = SAMPLES, steps: int = 50, seed: int = 0,
                        target: float = TARGET_JITTER, sigmas=SIGMAS) -> tuple[float, list[list[float]]]:
    """(sigma, [[sigma, jitter ratio], ...]) for the model of `manifest` run by `net`
    (trainer.sample.OnnxNet or any net(x, t) -> x0) against the training clip (at training fps).
    The largest candidate when none reaches the target."""
    from .metrics import jitter_ratio, metric_positions
    from .sample import sample_features, to_motion
    from .smoothing import smooth_time

    frames = int(manifest["training"]["clip_frames"])
    z = sample_features(manifest, net, n, frames, steps, seed)
    pos_in = metric_positions(clip_motion)
    table = []
    for s in sigmas:
        zs = smooth_time(z, s)
        ratio = jitter_ratio(pos_in, [metric_positions(to_motion(manifest, zs[b])) for b in range(n)])
        table.append([float(s), round(float(ratio), 4)])
        if ratio <= target:
            return float(s), table
    return float(sigmas[-1]), table
