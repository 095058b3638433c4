"""Motion features (trainer/motion/features.py): the layout its docstring and shared/FEATURES.md describe,
the three representations and two root encodings, static and animated positions, contacts, the up
axis, and the lossless BVH -> features -> BVH round trip on every corpus file (float64 and the
float32 the model sees)."""
from __future__ import annotations

import json
import re

import jsonschema
import numpy as np
import pytest
from conftest import CORPUS_FILES, CORPUS_NAMES, REPO, corpus_motion

from trainer.motion import features as feat
from trainer.motion.bvh import parse_bvh, write_bvh
from trainer.motion.features import FeatureSpec, decode, detect_up_axis, encode, make_spec
from trainer.motion.fk import fk, motion_positions
from trainer.motion.motion import Motion, Skeleton, from_local_transforms, local_transforms
from trainer.motion.rotations import axis_angle_matrix
from trainer.contract.vectors import small_motion

CONFIGS = [(r, e) for r in ("6d", "quaternion", "euler") for e in ("heading", "world")]
LONG = [n for n in CORPUS_NAMES if CORPUS_FILES[n][2] >= 2]
KINDS = ["root_height", "root_velocity", "yaw_rate", "root_rotation", "rotation", "position", "contact"]
KICK = "Bandai-Namco-Research-Motiondataset/dataset-1_kick_normal_001.bvh"


def schema() -> dict:
    return json.loads((REPO / "shared" / "manifest.schema.json").read_text())


def fk_all(skel: Skeleton, trans: np.ndarray, rots: np.ndarray) -> np.ndarray:
    """(F, J + E, 3) joints then End Sites."""
    from trainer.motion.fk import end_site_positions

    pos, glob = fk(skel.parents, trans, rots)
    return np.concatenate([pos, end_site_positions(skel, pos, glob)], axis=1)


# --------------------------------------------------------------------------------------------
# The documented layout.
# --------------------------------------------------------------------------------------------

def test_docstring_lists_the_slice_kinds_in_code_order():
    doc = feat.__doc__
    listed = re.findall(r"^- (\w+) \(", doc.split("Slice kinds, in this order:")[1], flags=re.M)
    assert listed == KINDS
    assert schema()["$defs"]["slice"]["properties"]["kind"]["enum"] == KINDS
    m = corpus_motion(KICK)  # has every kind: an animated non-root position and ground joints
    spec = make_spec(m, contacts=True)
    order = [s.kind for s in spec.slices]
    assert [k for k in KINDS if k in order] == list(dict.fromkeys(order)) == KINDS
    assert all(order.index(k) <= i for i, k in enumerate(order))  # grouped, in the listed order
    for rep, size in [("6d", 6), ("quaternion", 4), ("euler", 3)]:
        assert f'{size} for "{rep}"' in doc and feat.REPRESENTATION_SIZE[rep] == size


def test_features_md_documents_every_kind_and_parameter():
    text = (REPO / "shared" / "FEATURES.md").read_text()
    for word in KINDS + ["6d", "quaternion", "euler", "heading", "world", "static_positions", "start",
                         "contact_threshold", "ground_height", "heading_axis", "up_axis"]:
        assert f"`{word}`" in text, word
    assert f"{feat.STATIC_TOLERANCE:g}" in text and f"{feat.CONTACT_FRACTION:g}" in text


@pytest.mark.parametrize("rep,enc", CONFIGS)
def test_layout_sizes_offsets_and_schema(rep, enc):
    m = small_motion(20)
    spec = make_spec(m, rep, enc, up_axis=1, contacts=True)
    R = feat.REPRESENTATION_SIZE[rep]
    off = 0
    for s in spec.slices:
        assert s.offset == off
        off += s.size
        assert s.size == {"root_height": 1, "root_velocity": 2, "yaw_rate": 1, "root_rotation": R,
                          "rotation": R, "position": 3, "contact": 1}[s.kind]
    assert off == spec.num_channels
    assert (spec.slice("yaw_rate") is not None) == (enc == "heading")
    rotated = [s.joint for s in spec.of_kind("rotation")]
    assert rotated == [j for j in range(1, m.skeleton.num_joints) if m.skeleton.rotation_order(j)]
    x, start = encode(m, spec)
    assert x.shape == (spec.num_channels, 20) and x.dtype == np.float64
    sch = schema()
    jsonschema.validate(spec.to_json(), {"$ref": "#/$defs/features", "$defs": sch["$defs"]})
    jsonschema.validate(start, sch["properties"]["start"] | {"$defs": sch["$defs"]})
    back = FeatureSpec.from_json(json.loads(json.dumps(spec.to_json())))
    assert back == spec


def test_bad_parameters_are_refused():
    m = small_motion(5)
    with pytest.raises(ValueError, match="representation"):
        make_spec(m, "matrix")
    with pytest.raises(ValueError, match="root_encoding"):
        make_spec(m, root_encoding="local")
    spec = make_spec(m)
    with pytest.raises(ValueError, match="channels"):
        decode(np.zeros((spec.num_channels + 1, 5)), spec, m.skeleton)


# --------------------------------------------------------------------------------------------
# Up axis.
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", CORPUS_NAMES)
def test_up_axis_of_the_corpus(name):
    """zombie.bvh is Z-up (its root travels along Y, feet on z ~ 0); every other file is Y-up."""
    assert detect_up_axis(corpus_motion(name)) == (2 if name == "AnimatedDrawings/zombie.bvh" else 1)


def test_zombie_walks_on_a_z_up_ground():
    m = corpus_motion("AnimatedDrawings/zombie.bvh")
    travel = np.ptp(motion_positions(m)[:, 0], axis=0)
    assert travel[1] > 5 * max(travel[0], travel[2])
    spec = make_spec(m)
    assert spec.up_axis == 2 and abs(spec.ground_height) < 0.05 * m.skeleton.rest_size()


def test_up_axis_override():
    m = corpus_motion("ganimator/normal.bvh")
    assert make_spec(m, up_axis=2).up_axis == 2 and make_spec(m).up_axis == 1


# --------------------------------------------------------------------------------------------
# Lossless round trip on the corpus.
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", LONG)
def test_round_trip_is_lossless_on_the_corpus(name):
    """BVH -> features -> BVH: FK of every joint and End Site within 1e-4 of the rest size, for
    every representation and root encoding, in float64 and through float32."""
    m = corpus_motion(name)
    skel = m.skeleton
    size = skel.rest_size()
    ref = motion_positions(m)
    up = detect_up_axis(m)
    for rep, enc in CONFIGS:
        spec = make_spec(m, rep, enc, up_axis=up)
        x, start = encode(m, spec)
        trans, rots = decode(x, spec, skel, start)
        out = from_local_transforms(skel, trans, rots, m.frame_time)
        if (rep, enc) == ("6d", "heading"):
            out = parse_bvh(write_bvh(out))  # the full path, through BVH text
        err64 = np.abs(motion_positions(out) - ref).max() / size
        err32 = np.abs(fk_all(skel, *decode(x.astype(np.float32), spec, skel, start)) - ref).max() / size
        # Static positions come back as the middle of their range (<= STATIC_TOLERANCE / 2 each);
        # the BVH text adds 6-decimal rounding.
        assert err64 < 1e-5, (rep, enc, err64)
        assert err32 < 1e-4, (rep, enc, err32)


@pytest.mark.parametrize("enc", ["heading", "world"])
def test_no_root_drift_over_4000_frames(enc):
    m = corpus_motion("ManipNet/cup1.bvh")
    assert m.num_frames == 4000
    spec = make_spec(m, "6d", enc)
    x, start = encode(m, spec)
    ref = motion_positions(m)[:, 0]
    size = m.skeleton.rest_size()
    for dtype, tol in [(np.float64, 1e-10), (np.float32, 1e-5)]:
        trans, rots = decode(x.astype(dtype), spec, m.skeleton, start)
        err = np.linalg.norm(fk_all(m.skeleton, trans, rots)[:, 0] - ref, axis=-1) / size
        assert err.max() < tol and err[-1] < tol, (dtype, err.max())


def test_decode_without_start_begins_at_the_origin_facing_forward():
    m = small_motion(30)
    for enc in ("heading", "world"):
        spec = make_spec(m, "6d", enc, up_axis=1)
        x, start = encode(m, spec)
        trans, rots = decode(x, spec, m.skeleton)
        assert trans[0, 0, 0] == 0 and trans[0, 0, 2] == 0
        assert trans[0, 0, 1] == pytest.approx(m.data[0, 1])  # height kept
        if enc == "heading":
            assert feat.heading_angle(rots[0, 0], np.array(spec.heading_axis), 1) == pytest.approx(0, abs=1e-12)
        # the same motion up to a rotation about up and a shift: the shape of the path is kept
        t1, r1 = decode(x, spec, m.skeleton, start)
        p0, p1 = fk(m.skeleton.parents, trans, rots)[0], fk(m.skeleton.parents, t1, r1)[0]
        d0 = np.linalg.norm(p0[1:] - p0[:-1], axis=-1)
        assert np.allclose(d0, np.linalg.norm(p1[1:] - p1[:-1], axis=-1), atol=1e-9)


def test_heading_features_ignore_where_the_clip_stands_and_faces():
    """Turning the whole clip about the up axis and moving it on the ground changes only the start
    state under "heading"; under "world" the root velocity turns with it."""
    m = corpus_motion("ganimator/normal.bvh")
    skel = m.skeleton
    trans, rots = local_transforms(m)
    turn = axis_angle_matrix(1, 2.0)
    t2, r2 = trans.copy(), rots.copy()
    t2[:, 0] = trans[:, 0] @ turn.T + np.array([300.0, 0.0, -120.0])
    r2[:, 0] = turn @ rots[:, 0]
    moved = from_local_transforms(skel, t2, r2, m.frame_time)
    spec = make_spec(m, "6d", "heading")
    (x1, s1), (x2, s2) = encode(m, spec), encode(moved, spec)
    assert np.abs(x1 - x2).max() < 1e-8
    assert np.angle(np.exp(1j * (s2["yaw"] - s1["yaw"] - 2.0))) == pytest.approx(0, abs=1e-9)
    spec_w = make_spec(m, "6d", "world")
    w1, w2 = encode(m, spec_w)[0], encode(moved, spec_w)[0]
    v = spec_w.slice("root_velocity")
    vel1, vel2 = w1[v.offset:v.offset + 2], w2[v.offset:v.offset + 2]
    assert np.abs(vel1 - vel2).max() > 0.1 * np.abs(vel1).max()


# --------------------------------------------------------------------------------------------
# Static and animated positions.
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["ganimator/idle1.bvh", "Anytop/Chicken_IdlePecking.bvh", "ganimator/walking.bvh"])
def test_static_positions_are_dropped_and_restored(name):
    """Files with position channels on (nearly) every joint: those that vary by at most
    STATIC_TOLERANCE x rest size (file jitter of 1e-15..4e-5 units) are dropped and come back
    within half of that; the others keep a position slice."""
    m = corpus_motion(name)
    skel = m.skeleton
    tol = feat.STATIC_TOLERANCE * skel.rest_size()
    spec = make_spec(m)
    trans, _ = local_transforms(m)
    static = {int(j) for j, _, _ in spec.static_positions}
    animated = {s.joint for s in spec.of_kind("position")}
    with_channels = {j for j in range(1, skel.num_joints) if skel.position_axes(j)}
    assert static | animated == with_channels and not static & animated
    assert len(static) > len(animated)
    for j in with_channels:
        assert (np.ptp(trans[:, j], axis=0).max() <= tol) == (j in static), skel.names[j]
    x, start = encode(m, spec)
    dtrans, _ = decode(x, spec, skel, start)
    assert np.abs(dtrans[:, 1:] - trans[:, 1:]).max() <= 0.5 * tol * (1 + 1e-9)


def test_exactly_constant_positions_come_back_exactly():
    m = small_motion(12)  # Neck:1: x animated, y and z constant
    spec = make_spec(m, up_axis=1)
    neck = m.skeleton.names.index("Neck:1")
    assert [s.joint for s in spec.of_kind("position")] == [neck]
    m2 = Motion(m.skeleton, m.data.copy(), m.frame_time)
    m2.data[:, 9] = 0.25  # now x is constant too
    spec2 = make_spec(m2, up_axis=1)
    assert spec2.of_kind("position") == [] and spec2.static_positions == [[neck, 0, 0.25], [neck, 1, 8.0], [neck, 2, 1.0]]
    trans, _ = decode(encode(m2, spec2)[0], spec2, m2.skeleton)
    assert np.all(trans[:, neck] == [0.25, 8.0, 1.0])


def test_animated_non_root_positions_are_kept():
    """The kick file's Hips (a child of the root) has position channels that really move."""
    m = corpus_motion(KICK)
    skel = m.skeleton
    spec = make_spec(m)
    hips = skel.names.index("Hips")
    assert skel.parents[hips] == 0 and spec.slice("position", hips) is not None
    trans, _ = local_transforms(m)
    assert np.ptp(trans[:, hips], axis=0).max() > 10
    x, start = encode(m, spec)
    s = spec.slice("position", hips)
    assert np.array_equal(x[s.offset:s.offset + 3], trans[:, hips].T)
    dtrans, _ = decode(x, spec, skel, start)
    assert np.abs(dtrans[:, hips] - trans[:, hips]).max() < 1e-12


# --------------------------------------------------------------------------------------------
# Contacts.
# --------------------------------------------------------------------------------------------

def stepping_clip() -> tuple[Motion, np.ndarray]:
    """A root gliding forward with a foot that plants (still, on the ground) and swings, a hand that
    stays high, and a tail tip that drags on the ground while moving. Returns the motion and the
    frames where the foot is planted."""
    F = 120
    skel = Skeleton(["root", "foot", "hand", "tail"], np.array([-1, 0, 0, 0]),
                    np.array([[0.0, 0, 0], [0, -50, 0], [20, 30, 0], [0, -50, -40]]),
                    [["Xposition", "Yposition", "Zposition"]] + [["Xposition", "Yposition", "Zposition"]] * 3)
    t = np.arange(F)
    root = np.stack([np.zeros(F), np.full(F, 50.0), 2.0 * t], -1)
    phase = (t // 20) % 2  # 0: planted, 1: swinging
    foot = np.zeros((F, 3))
    z = 0.0
    for f in range(F):
        if phase[f] == 1:
            z += 4.0
        foot[f] = [10.0, 15.0 * np.sin(np.pi * (f % 20) / 20) if phase[f] else 0.0, z]
    hand = root + [20, 30, 0]
    tail = root + [0, -50, -40]
    data = np.concatenate([root, foot - root, hand - root, tail - root], axis=1)
    return Motion(skel, data, 1 / 30), phase == 0


def test_contacts_mark_a_planted_foot():
    m, planted = stepping_clip()
    spec = make_spec(m, up_axis=1, contacts=True)
    assert [s.joint for s in spec.of_kind("contact")] == [1, 3]  # the hand never nears the ground
    x, _ = encode(m, spec)
    foot = x[spec.slice("contact", 1).offset]
    inner = planted & np.roll(planted, 1) & np.roll(planted, -1)  # away from phase changes
    assert np.all(foot[inner] == 1)
    assert np.all(foot[~planted] == 0)
    assert np.all(x[spec.slice("contact", 3).offset] == 0)  # on the ground but sliding
    assert set(np.unique(x[[s.offset for s in spec.of_kind("contact")]])) <= {0.0, 1.0}
    trans, rots = decode(x, spec, m.skeleton, encode(m, spec)[1])  # contacts are ignored on decode
    assert np.abs(fk_all(m.skeleton, trans, rots) - motion_positions(m)).max() < 1e-9


@pytest.mark.parametrize("name,feet", [("ganimator/normal.bvh", ("LeftToeBase", "RightToeBase")),
                                       ("AnimatedDrawings/zombie.bvh", ("LeftToeBase", "RightToeBase")),
                                       ("ganimator/Gangnam-Style.bvh", ("mixamorig:LeftToe_End", "mixamorig:RightToe_End"))])
def test_contacts_on_walking_clips(name, feet):
    m = corpus_motion(name)
    spec = make_spec(m, contacts=True)
    names = [m.skeleton.names[s.joint] for s in spec.of_kind("contact")]
    assert set(names) == set(feet)  # heads and hands do not reach the ground
    x, _ = encode(m, spec)
    for s in spec.of_kind("contact"):
        assert 0.2 < x[s.offset].mean() < 0.9, (m.skeleton.names[s.joint], x[s.offset].mean())
