"""Conditioning by inpainting (trainer/learn/inpaint*.py, shared/DIFFUSION.md): the rule in every
sampler, the masks of a request, paths, the sample command's options and the golden vectors, on
the committed tiny model (shared/vectors/tiny) with its clip as the model folder's clip."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from trainer.__main__ import main
from trainer.contract.vectors import VECTORS_DIR, small_motion
from trainer.errors import UserError
from trainer.learn import rng
from trainer.learn.diffusion import Diffusion
from trainer.learn.edit_request import build_request, parse_keep
from trainer.learn.inpaint import (Inpaint, check_pieces, context_guide, inpaint_x0, keep_guide, keep_mask, merge, own_guide,
                                   start_clean, start_mask)
from trainer.learn.inpaint_joins import join_width
from trainer.learn.inpaint_parts import combine_parts, joint_channels, meeting_channels
from trainer.learn.inpaint_path import WALKS, circle_points, clip_travel, path_note, path_root, walk_share
from trainer.learn.manifest import load_model_dir
from trainer.learn.sample import OnnxNet, clip_features, restore_locked, sample_features, sample_motions
from trainer.learn.solvers import dpmpp2m_sample
from trainer.motion.bvh import read_bvh, save_bvh
from trainer.motion.features import FeatureSpec, decode, encode
from trainer.motion.fk import fk
from trainer.motion.motion import Skeleton, local_transforms

VEC = json.loads((VECTORS_DIR / "inpaint.json").read_text())
FT = 1.0 / 30.0


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory) -> Path:
    """The tiny model with its clip (small_motion(48)) as clip.bvh and clip.f32."""
    d = tmp_path_factory.mktemp("tiny") / "tiny"
    d.mkdir()
    shutil.copy(VECTORS_DIR / "tiny" / "model.onnx", d / "model.onnx")
    manifest = json.loads((VECTORS_DIR / "tiny" / "manifest.json").read_text())
    motion = small_motion(48)
    x, _ = encode(motion, FeatureSpec.from_json(manifest["features"]))
    z = (x - np.asarray(manifest["normalization"]["mean"])[:, None]) / np.asarray(manifest["normalization"]["std"])[:, None]
    (d / "clip.f32").write_bytes(np.ascontiguousarray(z, dtype="<f4").tobytes())
    save_bvh(motion, d / "clip.bvh")
    manifest["clip"] = {"bvh": "clip.bvh", "features": "clip.f32"}
    (d / "manifest.json").write_text(json.dumps(manifest))
    return d


@pytest.fixture(scope="module")
def tiny(model_dir):
    manifest, onnx = load_model_dir(model_dir)
    return manifest, OnnxNet(onnx), clip_features(model_dir, manifest)


def _counting(net):
    calls = []

    def f(x, t):
        calls.append(float(t[0]))
        return net(x, t)
    return f, calls


def test_inpaint_x0_selects_the_known_values_exactly():
    v = VEC["inpaint_x0"]
    out = inpaint_x0(np.array(v["x0"]), np.array(v["x_known"]), np.array(v["mask"]))
    np.testing.assert_allclose(out, v["out"], rtol=1e-6)
    m = np.array(v["mask"]) > 0
    assert np.array_equal(out[m], np.array(v["x_known"])[m]) and np.array_equal(out[~m], np.array(v["x0"])[~m])


def test_keep_mask_joint_channels_and_refusals_match_the_vectors(tiny):
    manifest, _, clip = tiny
    spec = FeatureSpec.from_json(manifest["features"])
    for case in VEC["keep"]:
        ch = None if case["joints"] is None else joint_channels(spec, manifest["skeleton"], case["joints"])
        x_known, mask = keep_mask(clip, [tuple(p) for p in case["pieces"]], FT, case["frames"], ch)
        assert mask.astype(int).tolist() == case["mask"], case["pieces"]
        np.testing.assert_allclose(x_known, case["x_known"], rtol=1e-6, atol=1e-9)
        x_ctx, ctx = context_guide(clip, [tuple(p) for p in case["pieces"]], FT, case["frames"], case["context"]["width"])
        assert np.flatnonzero(ctx.max(axis=0) > 0).tolist() == case["context"]["frames"], case["pieces"]
        np.testing.assert_allclose(x_ctx, case["context"]["x_guide"], rtol=1e-6, atol=1e-9)
    # an in-between: output frames 0..3 are source 3..6, 11..14 are source 30..33
    x_known, mask = keep_mask(clip, [(0.1, 0.2, 0.0), (1.0, 1.1, 0.35)], FT, 16)
    assert np.array_equal(x_known[:, 11:15], clip[:, 30:34]) and np.array_equal(x_known[:, :4], clip[:, 3:7])
    assert mask[:, 4:11].sum() == 0 and mask[:, 15].sum() == 0
    for case in VEC["refused"]:
        with pytest.raises(UserError, match="--keep"):
            keep_mask(clip, [tuple(p) for p in case["pieces"]], FT, case["frames"])
    for case in VEC["joint_sets"]:
        assert joint_channels(spec, manifest["skeleton"], case["joints"]).tolist() == case["channels"]
        assert meeting_channels(spec, manifest["skeleton"], case["joints"]).tolist() == case["meeting_channels"]
    # Tail's subtree is Tail alone; the root's slices only when the root is named
    assert joint_channels(spec, manifest["skeleton"], ["Tail"]).tolist() == list(range(28, 34))
    assert joint_channels(spec, manifest["skeleton"], ["Root"]).tolist() == list(range(37))
    with pytest.raises(UserError, match="--joints Tial: no such joint"):
        joint_channels(spec, manifest["skeleton"], ["Tial"])


def test_paths_match_the_vectors_and_the_decoded_root_walks_them(tiny):
    manifest, _, clip = tiny
    feats, norm = manifest["features"], manifest["normalization"]
    spec, skel = FeatureSpec.from_json(feats), Skeleton.from_json(manifest["skeleton"])
    mean, std = np.asarray(norm["mean"])[:, None], np.asarray(norm["std"])[:, None]
    speed, phi = clip_travel(clip * std + mean, feats)
    assert speed == pytest.approx(VEC["paths"]["clip_travel"]["speed_per_frame"], rel=1e-6)  # clip.f32 is float32
    assert phi == pytest.approx(VEC["paths"]["clip_travel"]["phi"], rel=1e-6)
    for case in VEC["paths"]["cases"]:
        pts = circle_points(20.0) if case["path"] == "circle:20" else np.array(case["points"])
        x_known, mask, start = path_root(pts, case["frames"], FT, case["speed"], feats, norm, case["phi"], case["closed"])
        np.testing.assert_allclose(x_known[VEC["paths"]["channels"]], case["x_known"], rtol=1e-6, atol=1e-6)
        assert np.flatnonzero(mask.max(axis=1)).tolist() == case["mask_channels"] == [1, 2, 3]
        assert start["yaw"] == pytest.approx(case["start"]["yaw"], abs=1e-9)
        # decode: the clip's body with the path's root channels; the root sits on the path at s_i
        L = case["frames"]
        z = np.where(mask > 0, x_known, clip[:, :L])
        trans, _ = decode(z * std + mean, spec, skel, start)
        ground = trans[:, 0, [0, 2]]  # Y-up: side = +X, forward0 = +Z
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ground, axis=0), axis=1))])
        # the root's steps are chords of the polyline: as long as the arc on a straight path, shorter round a corner
        assert s[-1] == pytest.approx(case["speed"] * FT * (L - 1), rel=1e-9 if case["path"] == "line" else 1e-3)
        if case["path"] == "circle:20":
            r = np.linalg.norm(ground - [20.0, 0.0], axis=1)
            assert np.all(np.abs(r - 20.0) < 20.0 * (1 - np.cos(np.pi / 128)) + 1e-9)
        else:
            k = np.minimum(np.searchsorted(np.cumsum(seg), s, side="left"), len(seg) - 1)
            a, b = pts[k], pts[k + 1]
            cross = (b - a)[:, 0] * (ground - a)[:, 1] - (b - a)[:, 1] * (ground - a)[:, 0]
            np.testing.assert_allclose(cross / seg[k], 0.0, atol=1e-9)  # on the segment's line
    with pytest.raises(UserError, match="at least two distinct points"):
        path_root([[1.0, 2.0], [1.0, 2.0]], 8, FT, 10.0, feats, norm)
    with pytest.raises(UserError, match="the path is only"):
        path_root([[0.0, 0.0], [0.0, 1.0]], 16, FT, 30.0, feats, norm)
    assert np.allclose(circle_points(5.0)[0], circle_points(5.0)[-1])


def test_a_path_turns_through_its_corners_not_at_them(tiny):
    """The heading is the path's direction smoothed over TURN_SECONDS: a right-angle corner is
    turned over several frames (the unsmoothed heading turned it in one), the whole turn is kept,
    and on a circle of many frames per chord the yaw rate is steady instead of a spike per corner."""
    manifest, _, _ = tiny
    feats, norm = manifest["features"], manifest["normalization"]
    yaw = next(s for s in feats["slices"] if s["kind"] == "yaw_rate")["offset"]
    mean, std = norm["mean"][yaw], norm["std"][yaw]
    L, speed = 60, 1.0
    x, _, start = path_root([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]], L, FT, speed, feats, norm)
    rate = x[yaw] * std + mean  # radians per frame
    assert start["yaw"] == pytest.approx(0.0, abs=1e-6)  # leaves along forward0
    assert rate[:-1].sum() == pytest.approx(np.pi / 2, abs=1e-3)  # ends facing along side
    assert np.abs(rate).max() < 0.2 * np.pi / 2  # no frame turns more than a fifth of the corner
    x, _, _ = path_root(circle_points(1.0), 300, FT, 0.2, feats, norm, closed=True)  # about 6 frames per chord
    rate = (x[yaw] * std + mean)[10:-10]
    assert rate.min() > 0.9 * rate.mean() and rate.max() < 1.1 * rate.mean()


def _request(manifest, clip, n, frames):
    spec = FeatureSpec.from_json(manifest["features"])
    whole = keep_mask(clip, [(10 * FT, 12 * FT, 2 * FT), (40 * FT, 41 * FT, 14 * FT)], FT, frames)
    part = keep_mask(clip, [(0.8, 1.0, 0.2)], FT, frames, joint_channels(spec, manifest["skeleton"], ["Spine"]))
    from trainer.learn.inpaint import merge

    x_known, mask = merge(whole, part)
    return Inpaint.for_batch(x_known, mask, n)


@pytest.mark.parametrize("mode", ["ddim", "dpmpp2m", "ancestral"])
def test_every_sampler_returns_the_fixed_values_with_the_same_network_calls(tiny, mode):
    manifest, net, clip = tiny
    req = _request(manifest, clip, 2, 16)
    steps = 5 if mode != "ancestral" else 50
    counted, calls = _counting(net)
    z = sample_features(manifest, counted, 2, 16, steps, 7, mode=mode, inpaint=req)
    plain_net, plain_calls = _counting(net)
    plain = sample_features(manifest, plain_net, 2, 16, steps, 7, mode=mode)
    m = req.mask > 0
    tol = 0.0 if mode != "ancestral" else 1e-12  # ancestral returns the t = 0 posterior mean, coef1 = 1 up to rounding
    assert np.abs(z[m] - req.x_known[m]).max() <= tol
    assert calls == plain_calls  # an edit costs exactly the calls of an unconditioned variation
    free = ~m
    assert not np.allclose(z[free], plain[free], atol=1e-3)  # the generated part saw the fixed values
    zero = Inpaint(np.full_like(req.x_known, 5.0), np.zeros_like(req.mask))
    assert np.array_equal(sample_features(manifest, net, 2, 16, steps, 7, mode=mode, inpaint=zero), plain)


def test_python_runs_match_the_golden_vectors(tiny):
    manifest, net, clip = tiny
    run = VEC["runs"]
    pieces = [tuple(p) for p in run["mask_pieces"]["whole"] + run["mask_pieces"]["joints"]["pieces"]]
    x_guide, guide = merge(context_guide(clip, pieces, FT, run["frames"], run["context_width"]),
                           keep_guide(clip, pieces, FT, run["frames"]))
    assert np.array_equal(guide, np.array(run["guide"]))
    np.testing.assert_allclose(x_guide, run["x_guide"], atol=1e-6)
    req = Inpaint.for_batch(np.array(run["x_known"]), np.array(run["mask"]), run["batch"], None,
                            (np.array(run["x_guide"]), np.array(run["guide"])))
    assert run["join_width"] == join_width(manifest)
    req.width = run["join_width"]  # as sample_features sets it: every replaced x0's joins blended
    assert np.array_equal(req.mask[0], _request(manifest, clip, 1, 16).mask[0])
    diff = Diffusion.from_json(manifest["diffusion"])
    C, L, B = run["channels"], run["frames"], run["batch"]
    noise_fn = lambda k: rng.batch_noise(run["seed"], k, B, C, L)  # noqa: E731
    np.testing.assert_allclose(diff.ddim_sample(net, noise_fn, run["steps"], inpaint=req), run["ddim"]["final"], atol=1e-4)
    np.testing.assert_allclose(dpmpp2m_sample(diff, net, noise_fn, run["steps"], inpaint=req), run["dpmpp2m"]["final"],
                               atol=1e-4)
    z = sample_features(manifest, net, B, L, run["steps"], run["seed"], variety=run["sdedit"]["variety"], clip=clip,
                        inpaint=req)
    np.testing.assert_allclose(z, run["sdedit"]["final"], atol=1e-4)


def _fk(manifest, z, start=None):
    spec, skel = FeatureSpec.from_json(manifest["features"]), Skeleton.from_json(manifest["skeleton"])
    norm = manifest["normalization"]
    x = z * np.asarray(norm["std"])[:, None] + np.asarray(norm["mean"])[:, None]
    trans, rots = decode(x, spec, skel, start)
    return fk(skel.parents, trans, rots)


def test_kept_frames_come_back_in_fk_after_smoothing_and_decoding(tiny):
    """An in-between with smoothing 1.5: the kept frames' poses about the root equal the source's
    within 1e-3 rest sizes (here to rounding), and the second piece's root path is the source's
    after aligning its first frame's position and heading."""
    manifest, net, clip = tiny
    rest = Skeleton.from_json(manifest["skeleton"]).rest_size()
    x_known, mask = keep_mask(clip, [(0.0, 0.2, 0.0), (1.0, 1.2, 0.6)], FT, 30)
    req = Inpaint.for_batch(x_known, mask, 2)
    motions = sample_motions(manifest, net, 2, 30, 5, 1, smoothing=1.5, inpaint=req)
    src_pos, src_glob = _fk(manifest, clip)
    for m in motions:
        trans, rots = local_transforms(m)
        pos, glob = fk(Skeleton.from_json(manifest["skeleton"]).parents, trans, rots)
        for a, o, n in [(0, 0, 7), (30, 18, 7)]:
            got, want = pos[o:o + n], src_pos[a:a + n]
            rel = lambda p, g: np.einsum("fba,fjb->fja", g[:, 0], p - p[:, :1])  # noqa: E731
            assert np.abs(rel(got, glob[o:o + n]) - rel(want, src_glob[a:a + n])).max() < 1e-3 * rest
            # root path: align the first frame's ground position and heading (the rotation about up)
            def ground(p, g):
                fwd = g[:, 0] @ np.array([0.0, 0.0, 1.0])  # any horizontal-ish axis gives the same yaw change
                yaw = np.arctan2(fwd[:, 0], fwd[:, 2])
                d = p[:, 0] - p[0, 0]
                c, s = np.cos(-yaw[0]), np.sin(-yaw[0])
                return np.stack([c * d[:, 0] + s * d[:, 2], d[:, 1], -s * d[:, 0] + c * d[:, 2]], -1)
            assert np.abs(ground(got, glob[o:o + n]) - ground(want, src_glob[a:a + n])).max() < 1e-3 * rest


def test_restore_locked_puts_the_fixed_rotations_back_on_fixed_frames(tiny):
    manifest, net, clip = tiny
    x_known, mask = keep_mask(clip, [(0.0, 0.1, 0.2)], FT, 16,
                              joint_channels(FeatureSpec.from_json(manifest["features"]), manifest["skeleton"], ["Head"]))
    req = Inpaint.for_batch(x_known, mask, 1)
    gen = sample_motions(manifest, net, 1, 16, 5, 2, inpaint=req)[0]
    locked = type(gen)(skeleton=gen.skeleton, data=gen.data + 7.0, frame_time=gen.frame_time)  # "locking" moved everything
    back = restore_locked([locked], [gen], manifest, req)[0]
    _, r_gen = local_transforms(gen)
    _, r_back = local_transforms(back)
    _, r_locked = local_transforms(locked)
    head = 3
    np.testing.assert_allclose(r_back[6:10, head], r_gen[6:10, head], atol=1e-9)  # Head fixed on frames 6..9
    np.testing.assert_allclose(r_back[:6, head], r_locked[:6, head], atol=1e-9)  # elsewhere: as locked
    np.testing.assert_allclose(r_back[:, 1], r_locked[:, 1], atol=1e-9)  # Spine not fixed: as locked


def test_combine_parts_takes_the_picked_part_and_frees_the_join(tiny):
    manifest, _, clip = tiny
    spec = FeatureSpec.from_json(manifest["features"])
    a, b = clip[:, :16], clip[:, 20:36]
    x_known, mask = combine_parts(a, b, spec, manifest["skeleton"], ["Neck:1"])
    picked = joint_channels(spec, manifest["skeleton"], ["Neck:1"])
    assert np.array_equal(x_known[picked], a[picked]) and np.array_equal(x_known[:4], b[:4])
    free = np.flatnonzero(mask.min(axis=1) == 0).tolist()
    assert free == meeting_channels(spec, manifest["skeleton"], ["Neck:1"]).tolist() == [*range(10, 22), 34, 35, 36]


def test_an_sdedit_start_takes_the_fixed_values_then_the_guide_then_the_clip():
    g = np.random.default_rng(1)
    clip, known, x_guide = g.normal(size=(3, 2, 3, 5))
    mask, guide = np.zeros((2, 3, 5)), np.zeros((2, 3, 5))
    mask[:, 0, :2] = 1
    guide[:, :, 1:4] = 1  # overlaps the mask on frame 1 of channel 0: the fixed value wins
    out = start_clean(clip, Inpaint(known, mask, None, x_guide, guide))
    want = np.where(mask > 0, known, np.where(guide > 0, x_guide, clip))
    assert np.array_equal(out, want) and not np.array_equal(out, start_clean(clip, Inpaint(known, mask)))
    with pytest.raises(ValueError, match="together"):
        Inpaint(known, mask, None, x_guide, None)


def test_context_guide_continues_each_piece_as_its_source_did():
    clip = np.arange(2 * 20, dtype=np.float64).reshape(2, 20)  # channel c, source frame s: 20 c + s
    # a keyframe (source 10 at output 5) and a piece (source 2..4 at output 9..11), width 2, 14 frames
    x_guide, guide = context_guide(clip, [(10 * FT, 10 * FT, 5 * FT), (2 * FT, 4 * FT, 9 * FT)], FT, 14, 2)
    on = np.flatnonzero(guide[0] > 0)
    assert on.tolist() == [3, 4, 6, 7, 8, 12, 13] and np.array_equal(guide[0], guide[1])
    # before the keyframe: source 8, 9; after it: 11, 12; output 7 is 2 after the keyframe and 2 before the
    # piece: the earlier piece wins the tie (source 12); output 8 is nearer the piece (source 1); after it 5, 6
    assert x_guide[0, on].tolist() == [8, 9, 11, 12, 1, 5, 6] and x_guide[1, on].tolist() == [28, 29, 31, 32, 21, 25, 26]
    # the source's ends bound the context; a piece mapping the whole output leaves none
    x_guide, guide = context_guide(clip, [(FT, 3 * FT, 0.0)], FT, 8, 3)
    assert np.flatnonzero(guide[0]).tolist() == [3, 4, 5] and x_guide[0, 3:6].tolist() == [4, 5, 6]
    _, edge = context_guide(clip, [(0.0, 2 * FT, 2 * FT)], FT, 5, 3)  # before it: source -1, -2: none
    assert not edge.any()
    assert not context_guide(clip, [(0.0, 7 * FT, 0.0)], FT, 8, 3)[1].any()


def test_context_guide_without_a_width_guides_every_frame_the_source_has():
    """What a request uses: two keyframes (source 10 at output 2, source 15 at output 11), 14 frames; the
    gap between them goes from the first one's continuation to the second one's halfway."""
    clip = np.arange(2 * 20, dtype=np.float64).reshape(2, 20)
    x_guide, guide = context_guide(clip, [(10 * FT, 10 * FT, 2 * FT), (15 * FT, 15 * FT, 11 * FT)], FT, 14)
    on = np.flatnonzero(guide[0] > 0)
    assert on.tolist() == [0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 12, 13]
    assert x_guide[0, on].tolist() == [8, 9, 11, 12, 13, 14, 11, 12, 13, 14, 16, 17]
    assert np.array_equal(context_guide(clip, [(10 * FT, 10 * FT, 2 * FT), (15 * FT, 15 * FT, 11 * FT)], FT, 14, 3)[1][0] > 0,
                          np.isin(np.arange(14), [0, 1, 3, 4, 5, 8, 9, 10, 12, 13]))  # a width leaves the middle out


def test_an_sdedit_start_blends_the_clip_window_against_the_guide_too():
    """start_mask: the mask and the guide; blend_start blends the clip window's side where a guided
    stretch meets it, so the start continues the guide instead of stepping away from it."""
    L = 12
    known, mask = np.zeros((1, 1, L)), np.zeros((1, 1, L))
    mask[..., 4] = 1  # a keyframe at 4 ...
    x_guide, guide = np.zeros((1, 1, L)), np.zeros((1, 1, L))
    guide[..., 2:4] = guide[..., 5:7] = 1  # ... with its context 2..3 and 5..6
    x_guide[..., 2:7] = known[..., 2:7] = np.arange(5.0)[None, None] * 0.1 + 1.0
    req = Inpaint(known, mask, None, x_guide, guide, width=3)
    assert np.array_equal(start_mask(req), np.maximum(mask, guide))
    z = start_clean(np.zeros((1, 1, L)), req)  # 0 on the clip window, 1.0 .. 1.4 on the guided run
    out = req.blend_start(z)
    assert np.array_equal(out[..., 2:7], z[..., 2:7])  # the guided and kept values are never changed
    assert abs(out[0, 0, 7] - 1.5) < 1e-12 and abs(out[0, 0, 1] - 0.9) < 1e-12  # the window lands on the run's continuation
    assert not np.array_equal(req.blend(z)[..., 5:7], z[..., 5:7])  # the mask alone would move the guided frames


def test_a_body_part_starts_the_rest_from_the_same_moment_of_its_source(tiny):
    """--joints: the request guides every channel of the kept frames with the source, so an SDEdit
    start begins the generated rest in step with the kept part (docs/editing.md: a start from
    another moment of the clip made the rest fight the part); --combine-with guides the meeting
    joints from the values combine_parts holds there."""
    manifest, _, clip = tiny
    S = clip.shape[1]
    req = build_request(manifest, clip, S + 12, ["0.2:0.8@0.2"], joints="Neck:1")  # source 6..24 at output 6..24
    x_guide, guide = req.guide
    frames = np.flatnonzero(guide.max(axis=0) > 0)  # the piece's frames and its context (as far as the source goes)
    assert frames.tolist() == list(range(S)) and guide[:, frames].min() == 1  # every channel
    assert req.mask[:, 6:25].min() == 0  # which the mask does not all fix
    np.testing.assert_array_equal(x_guide[:, frames], clip[:, frames])  # the piece keeps the source's timing here
    start = start_clean(np.zeros((2,) + req.mask.shape), req.inpaint(2))
    np.testing.assert_array_equal(start[:, :, frames], np.repeat(clip[None, :, frames], 2, 0))
    assert not start[:, :, S:].any()  # frames beyond the source start from the clip windows (zeros here)
    x_known, mask = combine_parts(clip[:, :16], clip[:, 20:36], FeatureSpec.from_json(manifest["features"]),
                                  manifest["skeleton"], ["Neck:1"])
    xg, gd = own_guide(x_known, mask)
    assert np.array_equal(gd, 1.0 - mask) and np.array_equal(xg, x_known)


def test_a_path_on_a_clip_whose_root_does_not_walk_says_its_feet_slide(tiny):
    """walk_share: how much of its track the root covers one way (the heading frame's); below WALKS a
    path request's line says the body is carried along the path (docs/editing.md: the chicken's feet
    slide 2.7-4.5 x its clip's)."""
    manifest, _, clip = tiny
    feats, norm = manifest["features"], manifest["normalization"]
    o = next(s for s in feats["slices"] if s["kind"] == "root_velocity")["offset"]
    mean, std = np.asarray(norm["mean"])[:, None], np.asarray(norm["std"])[:, None]
    F = clip.shape[1]
    walk, sway = clip * std + mean, clip * std + mean
    walk[o:o + 2], sway[o:o + 2] = 0.0, 0.0
    walk[o + 1] = 0.05  # forward every frame
    sway[o + 1] = np.where(np.arange(F) % 2, -0.05, 0.05)  # forward and back
    n = F - 1
    assert walk_share(walk, feats) == pytest.approx(1.0) and walk_share(sway, feats) == pytest.approx((n % 2) / n)
    assert walk_share(np.zeros_like(walk), feats) == 0.0
    assert path_note(WALKS) == "" and "does not walk (its steps lead one way on 30% of its track)" in path_note(0.3)
    lines = [build_request(manifest, (x - mean) / std, F, path="line").line for x in (walk, sway)]
    assert "does not walk" not in lines[0]
    assert lines[1].endswith(path_note((n % 2) / n)) and "feet slide" in lines[1]


def test_request_defaults_length_to_fit_pieces_and_reads_a_source_bvh(tiny, model_dir, tmp_path):
    manifest, _, clip = tiny
    req = build_request(manifest, clip, None, ["0:0.5@1.5"])
    assert req.frames == 61 and "16 of 61 frames fixed" in req.line  # 1.5 s + 16 frames beyond the 48-frame clip
    assert build_request(manifest, clip, None, ["0:0.5@0"]).frames == 48
    src = small_motion(48)
    src.data[:, 1] += 3.0  # higher root
    save_bvh(src, tmp_path / "src.bvh")
    own = build_request(manifest, clip, 20, ["0.2:0.3@0"], source=str(tmp_path / "src.bvh"))
    assert own.x_known[0, 0] > build_request(manifest, clip, 20, ["0.2:0.3@0"]).x_known[0, 0]
    assert parse_keep("1:2.5@0.25") == (1.0, 2.5, 0.25)
    with pytest.raises(UserError, match="overlaps"):
        check_pieces([(0, 0.2, 0), (0.5, 0.6, 0.2)], FT, 48, 30)


def _cli(model_dir, out, *extra):
    return main(["sample", str(model_dir), "--n", "2", "--steps", "4", "--seed", "3", "--out", str(out), *extra])


def test_cli_keeps_frames_and_prints_what_is_fixed(model_dir, tmp_path, capsys):
    out = tmp_path / "o"
    assert _cli(model_dir, out, "--keep", "0:0.3@0", "--keep", "1.0:1.2@1.0", "--seconds", "2", "--smoothing", "1") == 0
    said = capsys.readouterr().out
    assert "inpainting: 17 of 60 frames fixed (17 whole)" in said
    manifest, _ = load_model_dir(model_dir)
    clip = read_bvh(model_dir / "clip.bvh")
    rest = clip.skeleton.rest_size()
    _, src_glob = fk(clip.skeleton.parents, *local_transforms(clip))
    for f in sorted(out.glob("*.bvh")):
        m = read_bvh(f)
        assert m.num_frames == 60
        pos, glob = fk(m.skeleton.parents, *local_transforms(m))
        spos, sglob = fk(clip.skeleton.parents, *local_transforms(clip))
        rel = lambda p, g: np.einsum("fba,fjb->fja", g[:, 0], p - p[:, :1])  # noqa: E731
        assert np.abs(rel(pos[30:37], glob[30:37]) - rel(spos[30:37], sglob[30:37])).max() < 1e-3 * rest
        assert np.abs(rel(pos[:10], glob[:10]) - rel(spos[:10], sglob[:10])).max() < 1e-3 * rest


BAD = [
    (["--keep", "0:2@0"], "--keep 0:2@0: the source is 48 frames"),
    (["--keep", "0:1@0", "--seconds", "0.5"], "ask for a longer --seconds"),
    (["--keep", "0:0.5@0", "--keep", "1:1.2@0.4"], "overlaps another --keep piece"),
    (["--keep", "0:0.5@0", "--joints", "Spine,Nope"], "--joints Nope: no such joint"),
    (["--keep", "0:0.5"], "expected SRC_START:SRC_END@OUT_START"),
    (["--path", "circle:-3"], "the radius must be"),
    (["--path", "zigzag"], "expected line, circle:RADIUS or points:FILE.json"),
    (["--path", "line", "--speed", "0"], "--speed is 0"),
    (["--joints", "Spine"], "--joints Spine: applies to --keep"),
]


@pytest.mark.parametrize("extra,message", BAD)
def test_cli_refuses_bad_requests_in_one_line_and_writes_nothing(model_dir, tmp_path, capsys, extra, message):
    out = tmp_path / "o"
    assert _cli(model_dir, out, *extra) == 1
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and not out.exists()


def test_cli_refuses_bad_paths_and_sources(model_dir, tmp_path, capsys):
    one = tmp_path / "one.json"
    one.write_text(json.dumps([[0, 0]]))
    assert _cli(model_dir, tmp_path / "a", "--path", f"points:{one}") == 1
    assert "at least two distinct points" in capsys.readouterr().err
    other = small_motion(20)
    other.skeleton.names[4] = "Tail2"
    save_bvh(other, tmp_path / "other.bvh")
    assert _cli(model_dir, tmp_path / "b", "--keep", "0:0.2@0", "--source", str(tmp_path / "other.bvh")) == 1
    assert "not on the model's skeleton" in capsys.readouterr().err
    short = tmp_path / "short.json"
    short.write_text(json.dumps({"points": [[0, 0], [0, 1]]}))
    assert _cli(model_dir, tmp_path / "c", "--path", f"points:{short}", "--speed", "30") == 1
    assert "the path is only 1 long" in capsys.readouterr().err
    assert not any((tmp_path / d).exists() for d in "abc")


def test_cli_path_follows_a_circle(model_dir, tmp_path, capsys):
    out = tmp_path / "p"
    assert _cli(model_dir, out, "--path", "circle:20", "--speed", "30", "--seconds", "1") == 0
    assert "inpainting: the root follows the path circle:20 on all 30 frames" in capsys.readouterr().out
    for f in out.glob("*.bvh"):
        m = read_bvh(f)
        ground = m.data[:, [0, 2]]  # the root's X and Z position channels
        r = np.linalg.norm(ground - [20.0, 0.0], axis=1)
        assert np.abs(r - 20.0).max() < 1e-3 * m.skeleton.rest_size() + 20.0 * (1 - np.cos(np.pi / 128))


def test_cli_combines_a_part_of_the_source_with_the_rest_of_another_motion(model_dir, tmp_path, capsys):
    other = small_motion(40)
    other.data[:, -3:] += 20.0  # the Tail turned 20 degrees about each of its axes
    save_bvh(other, tmp_path / "other.bvh")
    out = tmp_path / "c"
    assert _cli(model_dir, out, "--combine-with", str(tmp_path / "other.bvh"), "--joints", "Neck:1", "--no-foot-lock") == 0
    said = capsys.readouterr().out
    assert "Neck:1 (and below) from the clip with the rest of" in said and "40 frames" in said
    _, clip_rots = local_transforms(read_bvh(model_dir / "clip.bvh"))
    _, other_rots = local_transforms(read_bvh(tmp_path / "other.bvh"))
    files = sorted(out.glob("*.bvh"))
    assert len(files) == 2
    for f in files:
        m = read_bvh(f)
        _, rots = local_transforms(m)
        assert m.num_frames == 40
        # Head (3) lies in the picked part below the meeting joints (Spine, Neck:1); the Tail (4) is the rest.
        assert np.abs(rots[:, 3] - clip_rots[:40, 3]).max() < 1e-3
        assert np.abs(rots[:, 4] - other_rots[:, 4]).max() < 1e-3
        assert np.abs(rots[:, 4] - clip_rots[:40, 4]).max() > 0.1


@pytest.mark.parametrize("extra,message", [
    (["--combine-with", "B"], "--combine-with B: needs --joints"),
    (["--combine-with", "B", "--joints", "Neck:1", "--keep", "0:0.5@0"], "so --keep does not apply"),
    (["--combine-with", "B", "--joints", "Nope"], "--joints Nope: no such joint"),
    (["--combine-with", "B", "--joints", "Neck:1", "--seconds", "1.5"], "shorter than the 45 frames asked for"),
])
def test_cli_refuses_bad_combinations_in_one_line(model_dir, tmp_path, capsys, extra, message):
    save_bvh(small_motion(40), tmp_path / "B")
    extra = [str(tmp_path / "B") if e == "B" else e for e in extra]
    message = message.replace("--combine-with B", f"--combine-with {tmp_path / 'B'}")
    out = tmp_path / "o"
    assert _cli(model_dir, out, *extra) == 1
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and not out.exists()
