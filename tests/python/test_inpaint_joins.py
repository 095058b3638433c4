"""Seamless joins by inertialization (trainer/learn/inpaint_joins.py, shared/DIFFUSION.md
"Conditioning by inpainting", "Joins"): kept values exact, the join lands on the kept run's own
continuation, the offset fades over the width, nothing changes without a join, and sample_motions
applies it after smoothing."""
from __future__ import annotations

import json

import numpy as np
import pytest

from trainer.contract.vectors import VECTORS_DIR
from trainer.learn.inpaint import Inpaint, keep_mask, restore_fixed
from trainer.learn.inpaint_joins import blend_joins, ease, join_width, restore_and_blend, row_offsets
from trainer.learn.manifest import load_model_dir
from trainer.learn.sample import OnnxNet, clip_features, sample_features, sample_motions, to_motion
from trainer.learn.smoothing import smooth_time
from trainer.motion.motion import local_transforms

from test_inpaint import model_dir  # noqa: F401  (the tiny model folder fixture)

VEC = json.loads((VECTORS_DIR / "inpaint.json").read_text())["joins"]


def _signal(L: int, seed: int = 0) -> np.ndarray:
    t = np.arange(L)
    return np.sin(0.3 * t + seed) + 0.02 * t


def test_ease_is_one_then_zero_with_flat_ends():
    u = np.linspace(0.0, 1.0, 1001)
    e = ease(u)
    assert e[0] == 1.0 and e[-1] == 0.0 and ease(np.array([1.5]))[0] == 0.0
    assert np.all(np.diff(e) <= 0.0)
    slope = np.gradient(e, u)
    assert abs(slope[0]) < 1e-2 and abs(slope[-1]) < 1e-2 and np.abs(slope).max() < 1.876


def test_join_width_is_the_receptive_field_less_one():
    assert join_width({"model": {"receptive_field": 13}}) == 12
    assert join_width({"model": {"receptive_field": 85}}) == 84
    assert join_width({"model": {"receptive_field": 1}}) == 1


def test_a_kept_run_ending_lands_its_continuation_and_the_offset_fades():
    L, k, W = 40, 9, 8
    kept = _signal(L)
    x = kept.copy()
    x[k + 1:] += 3.0  # the generated frames jump away from the kept run
    on = np.zeros(L, bool)
    on[:k + 1] = True
    z = blend_joins(x[None, None], on[None, None].astype(float), W)[0, 0]
    assert np.array_equal(z[:k + 1], x[:k + 1])
    assert z[k + 1] == pytest.approx(2 * x[k] - x[k - 1], abs=1e-12)  # the kept run's own next step
    assert np.array_equal(z[k + W + 1:], x[k + W + 1:])  # faded out after W frames
    # every step of the result is within the generated steps plus the offset's largest slope
    steps, gen_steps = np.abs(np.diff(z[k:])), np.abs(np.diff(kept[k:]))
    assert steps.max() <= gen_steps.max() + 3.0 * 1.875 / W + 1e-12
    assert np.abs(np.diff(x[k:])).max() > 3.0 - 0.5  # and it was a real seam before


def test_a_generated_run_entering_a_kept_run_is_mirrored():
    L, s, W = 30, 20, 6
    x = _signal(L, 1)
    x[:s] -= 2.0
    on = np.zeros(L, bool)
    on[s:] = True
    off = row_offsets(x, on, W)
    assert np.all(off[s:] == 0.0) and np.all(off[:s - W] == 0.0)
    assert x[s - 1] + off[s - 1] == pytest.approx(x[s] - (x[s + 1] - x[s]), abs=1e-12)


def test_two_joins_of_a_short_gap_add_and_both_land():
    L, W = 24, 12
    x = _signal(L, 2)
    on = np.zeros(L, bool)
    on[:8], on[14:] = True, True  # a gap of 6 generated frames (8..13): W becomes 5 on both sides
    x[8:14] += np.array([1.0, -0.5, 2.0, 0.3, -1.0, 0.7])
    z = blend_joins(x[None, None], on[None, None].astype(float), W)[0, 0]
    assert z[8] == pytest.approx(2 * x[7] - x[6], abs=1e-12)
    assert z[13] == pytest.approx(2 * x[14] - x[15], abs=1e-12)
    assert np.array_equal(z[on], x[on])


def test_a_keyframe_is_passed_through_along_its_neighbours_step():
    L, k, W = 30, 15, 6
    x = _signal(L, 3)
    x[k] += 1.5  # the keyframe sits off the generated curve
    on = np.zeros(L, bool)
    on[k] = True
    z = blend_joins(x[None, None], on[None, None].astype(float), W)[0, 0]
    assert z[k] == x[k]
    assert z[k + 1] - z[k] == pytest.approx(z[k] - z[k - 1], abs=1e-12)  # no kink at the keyframe
    assert z[k + 1] - z[k] == pytest.approx(0.5 * (x[k + 1] - x[k - 1]), abs=1e-12)


def test_kept_values_exact_and_nothing_changes_without_a_join():
    g = np.random.default_rng(0)
    z = g.normal(size=(2, 5, 30))
    z[0, 0, 3] = -0.0
    mask = np.zeros_like(z)
    mask[:, :3, 4:10] = 1.0   # a piece on three channels
    mask[1, 4, :] = 1.0       # a channel fixed on every frame (a body part or a path): no join
    out = blend_joins(z, mask, 7)
    assert np.array_equal(out[mask > 0.5], z[mask > 0.5])
    assert not np.array_equal(out[:, :3], z[:, :3])
    assert np.array_equal(out[:, 3], z[:, 3]) and np.array_equal(out[1, 4], z[1, 4])
    assert np.signbit(out[0, 0, 3])  # untouched values keep their bits, -0.0 included
    for m in (np.zeros_like(z), np.ones_like(z)):
        same = blend_joins(z, m, 7)
        assert np.array_equal(same, z) and np.array_equal(np.signbit(same), np.signbit(z))
    assert np.array_equal(blend_joins(z, mask, 0), z)
    with pytest.raises(ValueError):
        blend_joins(z, mask[:, :, :5], 7)


def test_the_vectors_case_matches():
    """The join-blend case of shared/vectors/inpaint.json (the web side checks the same numbers)."""
    z, mask = np.asarray(VEC["z"]), np.asarray(VEC["mask"], dtype=float)
    got = blend_joins(z, mask, VEC["width"])
    assert np.abs(got - np.asarray(VEC["out"])).max() < 1e-6
    assert np.array_equal(got[mask > 0.5], z[mask > 0.5])


@pytest.fixture(scope="module")
def tiny(model_dir):  # noqa: F811
    manifest, onnx = load_model_dir(model_dir)
    return manifest, OnnxNet(onnx), clip_features(model_dir, manifest)


def test_sample_motions_blends_the_joins_after_smoothing(tiny):
    manifest, net, clip = tiny
    L, n = 30, 2
    x_known, mask = keep_mask(clip, [(0.0, 0.2, 0.0), (1.0, 1.2, 0.6)], 1.0 / 30.0, L)
    req = Inpaint.for_batch(x_known, mask, n)
    motions = sample_motions(manifest, net, n, L, 5, 1, smoothing=1.5, inpaint=req)
    z = smooth_time(sample_features(manifest, net, n, L, 5, 1, inpaint=req), 1.5)
    blended, plain = restore_and_blend(z, req, join_width(manifest)), restore_fixed(z, req)
    assert np.array_equal(blended[req.mask > 0.5], plain[req.mask > 0.5])
    assert np.abs(blended - plain).max() > 1e-6  # the tiny model's joins are not seamless by themselves
    for b, m in enumerate(motions):
        want, other = to_motion(manifest, blended[b], req.start), to_motion(manifest, plain[b], req.start)
        got_rots, want_rots, other_rots = local_transforms(m)[1], local_transforms(want)[1], local_transforms(other)[1]
        assert np.abs(got_rots - want_rots).max() < 1e-9
        assert np.abs(got_rots - other_rots).max() > 1e-6


def test_an_all_zero_mask_is_the_unconditioned_sample_bit_for_bit(tiny):
    manifest, net, clip = tiny
    C, L, n = clip.shape[0], 20, 2
    none = sample_motions(manifest, net, n, L, 5, 3, smoothing=1.0)
    zero = sample_motions(manifest, net, n, L, 5, 3, smoothing=1.0,
                          inpaint=Inpaint(np.zeros((n, C, L)), np.zeros((n, C, L))))
    for a, b in zip(none, zero):
        for u, v in zip(local_transforms(a), local_transforms(b)):
            assert np.array_equal(u, v)
