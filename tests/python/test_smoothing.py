"""Temporal smoothing of sampled features (trainer/learn/smoothing.py)."""
import numpy as np

from trainer.learn.smoothing import gaussian_weights, smooth_time


def test_weights_are_a_normalized_gaussian():
    w = gaussian_weights(1.0)
    assert len(w) == 7 and np.isclose(w.sum(), 1.0) and np.allclose(w, w[::-1])
    assert np.argmax(w) == 3


def test_smoothing_removes_frame_noise_and_keeps_slow_motion():
    rng = np.random.default_rng(0)
    t = np.arange(200)
    slow = np.sin(2 * np.pi * t / 60)
    noisy = slow + 0.05 * rng.normal(size=t.shape)
    s = smooth_time(noisy[None], 1.0)[0]
    jitter = lambda x: np.abs(np.diff(x, 2)).mean()  # noqa: E731
    assert jitter(s) < 0.3 * jitter(noisy)
    rms = lambda x: np.sqrt(np.mean(x * x))  # noqa: E731
    assert rms(s - slow) < 0.6 * rms(noisy - slow)  # closer to the slow motion than the input was


def test_edges_and_circular_and_zero_sigma():
    z = np.arange(10, dtype=np.float64)[None, None]
    assert np.array_equal(smooth_time(z, 0.0), z)
    edge = smooth_time(z, 1.0)
    assert np.allclose(edge[..., 3:7], z[..., 3:7])  # linear ramps pass through a symmetric kernel
    assert edge[..., 0] > 0  # the held first frame pulls frame 0 up
    circ = smooth_time(z, 1.0, circular=True)
    assert np.isclose(circ.mean(), z.mean())  # circular smoothing keeps the mean
    assert circ[..., 0] > edge[..., 0]  # frame 0 sees frames 7-9 through the wrap


def test_smoothing_for_reads_the_table_per_variety_and_falls_back_to_the_single_sigma():
    from trainer.learn.smoothing import smoothing_for

    sampling = {"smoothing": 1.5, "smoothing_by_variety": [[0.5, 0.0], [0.9, 1.0], [0.97, 1.5], [1.0, 3.0]]}
    assert smoothing_for(sampling, 0.97) == 1.5  # a candidate's own sigma at its variety
    assert smoothing_for(sampling, 1.0) == 3.0 and smoothing_for(sampling, 0.2) == 0.0  # held at the ends
    assert np.isclose(smoothing_for(sampling, 0.7), 0.5) and np.isclose(smoothing_for(sampling, 0.985), 2.25)
    assert smoothing_for({"smoothing": 2.0}, 0.3) == 2.0 and smoothing_for({}, 0.3) == 0.0
