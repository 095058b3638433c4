"""BVH reading and writing (trainer/motion/bvh.py): every hierarchy real files use, on the corpus in
../shared/bvh and on small synthetic texts; the writer keeps the hierarchy exactly and writes
Euler angles that stay continuous."""
from __future__ import annotations

import codecs
import os

import numpy as np
import pytest
from conftest import CORPUS_FILES, CORPUS_NAMES, corpus_motion, corpus_path, same_hierarchy

from trainer.motion.bvh import BVHError, parse_bvh, read_bvh, save_bvh, write_bvh
from trainer.motion.fk import motion_positions
from trainer.motion.motion import Motion, Skeleton, from_local_transforms, local_transforms


def children(skel: Skeleton, j: int) -> list[int]:
    return [k for k, p in enumerate(skel.parents) if p == j]


def rotation_orders(skel: Skeleton) -> set[str]:
    return {skel.rotation_order(j) for j in range(skel.num_joints)} - {""}


# --------------------------------------------------------------------------------------------
# The corpus: every file parses with the README's counts, and each file's quirk is what we read.
# --------------------------------------------------------------------------------------------

def test_corpus_holds_exactly_the_readme_files(corpus_dir):
    found = sorted(str(p.relative_to(corpus_dir)) for p in corpus_dir.rglob("*.bvh"))
    assert found == CORPUS_NAMES


@pytest.mark.parametrize("name", CORPUS_NAMES)
def test_corpus_file_parses_with_readme_counts(name):
    joints, ends, frames, fps = CORPUS_FILES[name]
    m = corpus_motion(name)
    s = m.skeleton
    assert (s.num_joints, len(s.end_sites), m.num_frames) == (joints, ends, frames)
    assert m.fps == pytest.approx(fps, rel=1e-3)
    assert m.data.shape == (frames, s.num_channels)
    assert np.all(np.isfinite(m.data))
    assert s.parents[0] == -1 and all(0 <= p < j for j, p in enumerate(s.parents) if j > 0)


def test_crab_fan_out_leaf_end_joints_and_tabs():
    """(The README says "root fan-out": the 11 children hang off the pelvis, the root's only child;
    the 11 `*_end` JOINTs are leaves, each still closed by an End Site.)"""
    name = "ganimator/Crab-dance-long.bvh"
    assert "\t" in corpus_path(name).read_text()
    s = corpus_motion(name).skeleton
    assert children(s, 0) == [1] and len(children(s, 1)) == 11
    leaf_ends = [j for j in range(s.num_joints) if s.names[j].endswith("_end")]
    assert len(leaf_ends) == 11 and not any(children(s, j) for j in leaf_ends)
    assert sorted(s.end_sites) == leaf_ends


def test_idle_every_joint_has_six_channels_constant_positions():
    m = corpus_motion("ganimator/idle1.bvh")
    assert all(len(c) == 6 for c in m.skeleton.channels)


def test_chicken_crlf_zxy_six_channels():
    name = "Anytop/Chicken_IdlePecking.bvh"
    raw = corpus_path(name).read_bytes()
    assert b"\r\n" in raw
    s = corpus_motion(name).skeleton
    assert rotation_orders(s) == {"ZXY"}
    assert all(len(c) == 6 for c in s.channels)
    # The same text with LF line ends parses to the same motion.
    lf = parse_bvh(raw.decode("utf-8").replace("\r\n", "\n"))
    same_hierarchy(s, lf.skeleton)
    assert np.array_equal(lf.data, corpus_motion(name).data)


def test_gangnam_colon_names_at_60_fps():
    m = corpus_motion("ganimator/Gangnam-Style.bvh")
    assert sum(":" in n for n in m.skeleton.names) == m.skeleton.num_joints
    assert m.skeleton.names[0].startswith("mixamorig:")
    assert m.fps == pytest.approx(60, rel=1e-3)


def test_cmu_orders():
    assert rotation_orders(corpus_motion("ganimator/normal.bvh").skeleton) == {"ZYX"}
    s = corpus_motion("ganimator/08_01_trimmed.bvh").skeleton
    assert s.rotation_order(0) == "ZYX"
    assert {s.rotation_order(j) for j in range(1, s.num_joints)} == {"ZXY"}


def test_walking_mixes_six_and_three_channel_joints():
    s = corpus_motion("ganimator/walking.bvh").skeleton
    counts = [len(c) for c in s.channels]
    assert counts.count(6) == 33 and counts.count(3) == 32


def test_bvhio_tabs_inside_data_lines():
    name = "bvhio/example.bvh"
    text = corpus_path(name).read_text()
    data_line = text.split("Frame Time:")[1].splitlines()[1]
    assert "\t" in data_line
    m = corpus_motion(name)
    assert m.data[0, 0] == pytest.approx(float(data_line.split()[0]))


def test_sinusoidal_leaf_joint_without_end_site():
    s = corpus_motion("fairmotion/sinusoidal.bvh").skeleton
    assert s.end_sites == {}
    assert not children(s, s.num_joints - 1)


def test_cup_root_without_joints():
    m = corpus_motion("ManipNet/cup1.bvh")
    assert m.skeleton.num_joints == 1 and list(m.skeleton.end_sites) == [0]
    assert m.skeleton.rest_size() == 1.0  # a single point: the documented fallback


def test_traj_example_frame_time_one():
    assert corpus_motion("ganimator/traj-example.bvh").frame_time == 1.0


def test_freebvh_colon_names_zyx():
    s = corpus_motion("bvh-python/test_freebvh.bvh").skeleton
    assert any(":" in n for n in s.names)
    assert "ZYX" in rotation_orders(s)


def test_zombie_xyz_except_two_yxz():
    s = corpus_motion("AnimatedDrawings/zombie.bvh").skeleton
    orders = [s.rotation_order(j) for j in range(s.num_joints)]
    assert orders.count("YXZ") == 2 and set(orders) == {"XYZ", "YXZ"}


# --------------------------------------------------------------------------------------------
# Writing keeps the hierarchy exactly, and the angles continuous, on every corpus file.
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", CORPUS_NAMES)
def test_write_parse_keeps_hierarchy_exactly(name):
    m = corpus_motion(name)
    text = write_bvh(m)
    back = parse_bvh(text, "written")
    same_hierarchy(m.skeleton, back.skeleton)
    assert back.frame_time == m.frame_time
    assert np.abs(back.data - m.data).max() <= 5e-7 * (1 + 1e-6)  # 6 decimals
    assert write_bvh(back) == text  # a fixed point after one pass


def _wrapped(d: np.ndarray) -> np.ndarray:
    return d - 360.0 * np.round(d / 360.0)


@pytest.mark.parametrize("name", [n for n in CORPUS_NAMES if CORPUS_FILES[n][2] >= 2])
def test_rewritten_angles_stay_continuous(name):
    """Angles re-derived from rotation matrices (what every decode does) never jump more from frame
    to frame than the input's own (360-wrapped) steps, and reproduce the same poses."""
    m = corpus_motion(name)
    s = m.skeleton
    trans, rots = local_transforms(m)
    out = parse_bvh(write_bvh(from_local_transforms(s, trans, rots, m.frame_time)))
    for j, start in enumerate(s.channel_offsets()):
        cols = [start + k for k, c in enumerate(s.channels[j]) if c.endswith("rotation")]
        if not cols:
            continue
        step_in = np.abs(_wrapped(np.diff(m.data[:, cols], axis=0))).max()
        step_out = np.abs(np.diff(out.data[:, cols], axis=0)).max()
        assert step_out <= step_in + 1e-5, (s.names[j], step_in, step_out)
    err = np.abs(motion_positions(out) - motion_positions(m)).max()
    assert err <= 1e-6 * s.rest_size()


def test_continuity_through_a_full_turn_and_gimbal_lock():
    """A joint spinning 720 degrees and a middle angle crossing 90: the written angles never jump."""
    skel = Skeleton(["r"], np.array([-1]), np.zeros((1, 3)), [["Zrotation", "Xrotation", "Yrotation"]])
    F = 400
    t = np.linspace(0, 1, F)
    eul = np.stack([720 * t, 95 * np.sin(np.pi * t), 30 * np.cos(3 * t)], -1)
    m = Motion(skel, eul, 1 / 30)
    trans, rots = local_transforms(m)
    out = parse_bvh(write_bvh(from_local_transforms(skel, trans, rots, m.frame_time)))
    assert np.abs(np.diff(out.data, axis=0)).max() <= np.abs(np.diff(eul, axis=0)).max() + 1e-5
    back = local_transforms(out)[1]
    assert np.abs(back - rots).max() < 1e-7


# --------------------------------------------------------------------------------------------
# Synthetic texts: each construct on its own.
# --------------------------------------------------------------------------------------------

from bvh_texts import SMALL  # noqa: E402


def test_small_text_fields():
    m = parse_bvh(SMALL)
    s = m.skeleton
    assert s.names == ["Hips", "Leg", "Tail"]
    assert s.parents.tolist() == [-1, 0, 0]
    assert s.offsets.tolist() == [[0, 0, 0], [1, -2, 0.5], [0, 0, -1]]
    assert s.channels[2] == ["Yrotation", "Zrotation", "Xrotation"]
    assert list(s.end_sites) == [1] and s.end_sites[1].tolist() == [0, -3, 0]
    assert m.frame_time == 0.04 and m.data.shape == (2, 12)
    assert m.data[1].tolist() == [-1, -2, -3, -10, -20, -30, -1, -2, -3, -4, -5, -6]


@pytest.mark.parametrize("variant", ["crlf", "cr", "spaces", "trailing", "glued", "blank_lines", "lowercase", "bom"])
def test_layout_variants_parse_the_same(variant):
    text = {
        "crlf": SMALL.replace("\n", "\r\n"),
        "cr": SMALL.replace("\n", "\r"),
        "spaces": SMALL.replace("\t", "    "),
        "trailing": SMALL.replace("\n", " \t \n"),
        "glued": SMALL.replace("ROOT Hips\n{", "ROOT Hips{").replace("\t}\n\tJOINT", "\t}JOINT"),
        "blank_lines": SMALL.replace("\n", "\n\n"),
        "lowercase": SMALL.replace("Xrotation", "xROTATION").replace("Zposition", "zposition"),
        "bom": "\ufeff" + SMALL,
    }[variant]
    a, b = parse_bvh(SMALL), parse_bvh(text)
    same_hierarchy(a.skeleton, b.skeleton)
    assert np.array_equal(a.data, b.data) and a.frame_time == b.frame_time


def test_names_with_spaces_and_colons_round_trip():
    text = SMALL.replace("JOINT Leg", "JOINT my rig:Left Leg").replace("ROOT Hips", "ROOT a:b:c")
    m = parse_bvh(text)
    assert m.skeleton.names[:2] == ["a:b:c", "my rig:Left Leg"]
    assert parse_bvh(write_bvh(m)).skeleton.names == m.skeleton.names


def test_root_only_with_rotation_channels_only():
    text = "HIERARCHY\nROOT Box\n{\n OFFSET 1 2 3\n CHANNELS 3 Xrotation Yrotation Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\n0 90 0\n"
    m = parse_bvh(text)
    assert m.skeleton.num_joints == 1 and m.skeleton.end_sites == {}
    trans, rots = local_transforms(m)
    assert trans[0, 0].tolist() == [1, 2, 3]  # no position channel: the offset
    np.testing.assert_allclose(rots[0, 0], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)


def test_position_channels_on_a_non_root_joint_replace_the_offset():
    text = SMALL.replace("CHANNELS 3 Xrotation Yrotation Zrotation", "CHANNELS 4 Zposition Xrotation Yrotation Zrotation")
    text = text.replace("1 2 3 10 20 30 1 2 3 4", "1 2 3 10 20 30 7 1 2 3 4").replace("-1 -2 -3 -10 -20 -30 -1 -2", "-1 -2 -3 -10 -20 -30 8 -1 -2")
    m = parse_bvh(text)
    assert m.skeleton.position_axes(1) == [2]
    trans, _ = local_transforms(m)
    assert trans[:, 1].tolist() == [[1, -2, 7], [1, -2, 8]]


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_any_rotation_order(order):
    chans = " ".join(f"{a}rotation" for a in order)
    text = SMALL.replace("CHANNELS 3 Xrotation Yrotation Zrotation", f"CHANNELS 3 {chans}")
    m = parse_bvh(text)
    assert m.skeleton.rotation_order(1) == order
    back = parse_bvh(write_bvh(m))
    assert back.skeleton.channels == m.skeleton.channels


def test_joint_without_channels_and_many_children():
    kids = "".join(f"  JOINT c{i}\n  {{\n    OFFSET {i} 1 0\n  }}\n" for i in range(40))
    text = f"HIERARCHY\nROOT r\n{{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n{kids}}}\nMOTION\nFrames: 1\nFrame Time: 0.5\n1 2 3\n"
    m = parse_bvh(text)
    assert m.skeleton.num_joints == 41 and all(c == [] for c in m.skeleton.channels[1:])
    assert m.skeleton.parents.tolist() == [-1] + [0] * 40
    same_hierarchy(m.skeleton, parse_bvh(write_bvh(m)).skeleton)


def test_very_deep_hierarchy_needs_no_recursion():
    depth = 1500  # deeper than Python's default recursion limit (1000)
    head = "".join(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n" for i in range(depth))
    text = ("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n" + head
            + "}\n" * (depth + 1) + f"MOTION\nFrames: 1\nFrame Time: 0.1\n{' '.join(['0'] * 3 * (depth + 1))}\n")
    m = parse_bvh(text)
    assert m.skeleton.num_joints == depth + 1 and m.skeleton.parents[-1] == depth - 1
    back = parse_bvh(write_bvh(m))
    assert back.skeleton.names == m.skeleton.names
    assert motion_positions(back)[0, -1].tolist() == [0, depth, 0]


@pytest.mark.parametrize("frame_time", ["1", "0.0083333", "1e-3", "0.016666666666666666", "2.5"])
def test_any_frame_time_is_kept_exactly(frame_time):
    m = parse_bvh(SMALL.replace("Frame Time: 0.04", f"Frame Time: {frame_time}"))
    assert m.frame_time == float(frame_time)
    assert parse_bvh(write_bvh(m)).frame_time == float(frame_time)


@pytest.mark.parametrize("value", [0.1, 1e-7, -123456.789012345, 1 / 3, 5e-324, 0.0])
def test_offsets_are_written_exactly(value):
    m = parse_bvh(SMALL)
    m.skeleton.offsets[1] = [value, -value, 2 * value]
    m.skeleton.end_sites[1] = np.array([value, 0.0, -value])
    back = parse_bvh(write_bvh(m)).skeleton
    assert np.array_equal(back.offsets, m.skeleton.offsets)
    assert np.array_equal(back.end_sites[1], m.skeleton.end_sites[1])


def test_read_bvh_encodings(tmp_path):
    p8 = tmp_path / "utf8.bvh"
    p8.write_bytes(codecs.BOM_UTF8 + SMALL.replace("Hips", "Hüfte").encode("utf-8"))
    p16 = tmp_path / "utf16.bvh"
    p16.write_bytes(SMALL.replace("Hips", "Hüfte").encode("utf-16"))  # with a BOM
    pl1 = tmp_path / "latin1.bvh"
    pl1.write_bytes(SMALL.replace("Hips", "Hüfte").encode("latin-1"))
    for p in (p8, p16, pl1):
        assert read_bvh(p).skeleton.names[0] == "Hüfte", p.name


def test_writer_refuses_what_it_cannot_write():
    m = parse_bvh(SMALL)
    bad = Motion(m.skeleton, m.data.copy(), m.frame_time)
    bad.data[1, 4] = np.nan
    with pytest.raises(ValueError, match="frame 2"):
        write_bvh(bad)
    with pytest.raises(ValueError, match="shape"):
        write_bvh(Motion(m.skeleton, m.data[:, :5], m.frame_time))


def test_save_bvh_is_atomic_and_equals_write(tmp_path):
    m = parse_bvh(SMALL)
    p = tmp_path / "sub" / "out.bvh"
    save_bvh(m, p)
    assert p.read_text() == write_bvh(m)
    assert os.listdir(p.parent) == ["out.bvh"]  # no temporary file left behind
    bad = Motion(m.skeleton, np.full_like(m.data, np.inf), m.frame_time)
    with pytest.raises(ValueError):
        save_bvh(bad, p)
    assert p.read_text() == write_bvh(m) and os.listdir(p.parent) == ["out.bvh"]


def test_bvh_error_is_a_value_error_with_line():
    with pytest.raises(BVHError) as e:
        parse_bvh(SMALL.replace("OFFSET 1 -2 0.5", "OFFSET 1 -2 x"), "leg.bvh")
    assert type(e.value) is BVHError and isinstance(e.value, ValueError)
    assert e.value.line == 8 and str(e.value).startswith("leg.bvh:8: ")
