"""Tempo augmentation: the training clip played faster and slower, as extra crop sources.

A single clip shows each movement at one speed, so a model trained on it can only recombine
the clip's pieces at that speed: a kick is always the same kick. With TrainConfig.tempo = a > 0
the clip is also resampled (trainer.motion.resample) to play at TEMPO_COUNT speeds spread evenly in
log-speed over [1 / (1 + a), 1 + a], and each version is encoded with the clip's own feature
spec and normalisation; crops are drawn from all versions (trainer.learn.crops.segment_start_weights),
so the model learns each movement at several speeds and samples can vary timing as well as order.

Speed s: the version lasts 1 / s of the clip; its per-frame root displacements are s times the
clip's (resampling keeps the poses and the path, only the timing changes). Speed 1 is the clip.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..motion.features import FeatureSpec, encode
from ..motion.motion import Motion

TEMPO_COUNT = 5  # speeds, the clip's own included (odd, so speed 1 is one of them)


def tempo_speeds(tempo: float, count: int = TEMPO_COUNT) -> np.ndarray:
    """(count,) speeds, ascending, geometric from 1 / (1 + tempo) to 1 + tempo; [1.0] for tempo 0."""
    if tempo <= 0:
        return np.ones(1)
    return np.exp(np.linspace(-np.log1p(tempo), np.log1p(tempo), count))


def at_speed(motion: Motion, speed: float) -> Motion:
    """The motion played `speed` times as fast, at its own frame rate: about F / speed frames."""
    from ..motion.resample import resample

    if speed == 1.0:
        return motion
    return resample(dataclasses.replace(motion, frame_time=motion.frame_time / speed), motion.fps)


def tempo_features(motion: Motion, spec: FeatureSpec, speeds: np.ndarray) -> list[np.ndarray]:
    """Raw features (C, F_s) float64 of the motion at each speed (trainer.motion.features.encode)."""
    return [encode(at_speed(motion, float(s)), spec)[0] for s in speeds]
