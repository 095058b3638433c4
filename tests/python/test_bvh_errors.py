"""Every malformed BVH gets a BVHError (exactly that type) naming the line and what was expected;
huge or garbage inputs fail with bounded memory."""
from __future__ import annotations

import os
import tracemalloc

import pytest

from trainer.motion.bvh import MAX_JOINTS, BVHError, parse_bvh, read_bvh

# Line numbers below refer to this text.
from bvh_texts import SMALL as GOOD  # noqa: E402
LINES = GOOD.split("\n")


def edit(line: int, new: str | None) -> str:
    """GOOD with 1-based `line` replaced by `new` (None deletes it)."""
    out = list(LINES)
    if new is None:
        del out[line - 1]
    else:
        out[line - 1] = new
    return "\n".join(out)


def expect_error(text: str, line: int | None, *words: str) -> BVHError:
    with pytest.raises(BVHError) as info:
        parse_bvh(text, "case.bvh")
    e = info.value
    assert type(e) is BVHError
    assert e.line == line, f"line {e.line} != {line}: {e}"
    msg = str(e)
    assert msg.startswith(f"case.bvh:{line}: ") and "\n" not in msg and len(msg) < 300, msg
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"
    return e


def test_good_text_parses():
    assert parse_bvh(GOOD).num_frames == 2


CASES = {
    # --- the MOTION block ---
    "truncated data": (edit(25, None), 24, "ends after 1", "expected 2 frames"),
    "data cut mid-line": (GOOD[:GOOD.rindex("-4")], 25, "frame 2 has 9 values, expected 12"),
    "too few values": (edit(24, "1 2 3 10 20 30 1 2 3 4 5"), 24, "frame 1 has 11 values, expected 12"),
    "too many values": (edit(25, LINES[24] + " 7"), 25, "frame 2 has 13 values"),
    "Frames too high": (edit(22, "Frames: 3"), 25, "expected 3 frames", "ends after 2"),
    "Frames too low": (edit(22, "Frames: 1"), 25, "expected 1 frames", "more data lines"),
    "zero frames": (edit(22, "Frames: 0"), 22, "zero frames"),
    "negative frames": (edit(22, "Frames: -2"), 22, "whole number of frames", "'-2'"),
    "fractional frames": (edit(22, "Frames: 2.5"), 22, "whole number of frames"),
    "absurd frames": (edit(22, "Frames: 99999999999999999999999"), 22, "below 10^15"),
    "missing Frames": (edit(22, None), 22, "expected 'Frames:'", "Frame Time"),
    "missing Frame Time": (edit(23, None), 23, "expected 'Frame Time:'"),
    "zero frame time": (edit(23, "Frame Time: 0"), 23, "positive number of seconds"),
    "negative frame time": (edit(23, "Frame Time: -0.1"), 23, "positive number of seconds"),
    "nan frame time": (edit(23, "Frame Time: nan"), 23, "positive number of seconds"),
    "word in data": (edit(25, LINES[24].replace("-10", "abc")), 25, "frame 2, value 4", "expected a number", "'abc'"),
    "nan in data": (edit(24, LINES[23].replace(" 20 ", " nan ")), 24, "value 5", "finite number"),
    "inf in data": (edit(24, LINES[23].replace(" 20 ", " -inf ")), 24, "finite number"),
    "overflow in data": (edit(24, LINES[23].replace(" 20 ", " 1e999 ")), 24, "value 5", "within"),
    "huge in data": (edit(24, LINES[23].replace(" 20 ", " 1e12 ")), 24, "within", "'1e12'"),
    "underscore number": (edit(24, LINES[23].replace(" 20 ", " 2_0 ")), 24, "expected a number", "'2_0'"),
    "two dots": (edit(24, LINES[23].replace(" 20 ", " 2.0.1 ")), 24, "expected a number"),
    "unicode digits": (edit(24, LINES[23].replace(" 20 ", " \u0662\u0660 ")), 24, "expected a number"),
    "text after MOTION": (edit(21, "MOTION now"), 21, "nothing after MOTION"),
    "missing MOTION": (edit(21, None), 21, "expected MOTION", "'Frames:'"),
    "no MOTION at all": ("\n".join(LINES[:20]) + "\n", 20, "expected MOTION", "end of the file"),
    "empty data": ("\n".join(LINES[:23]) + "\n", 23, "ends after 0"),
    # --- the HIERARCHY block ---
    "empty file": ("", 1, "expected 'HIERARCHY'"),
    "no HIERARCHY": (edit(1, "HEIRARCHY"), 1, "expected 'HIERARCHY'", "'HEIRARCHY'"),
    "no ROOT": (edit(2, "JOINT Hips"), 2, "expected ROOT", "'JOINT'"),
    "no root name": (edit(2, "ROOT"), 3, "joint name after ROOT"),
    "no joint name": (edit(6, "\tJOINT"), 7, "joint name after JOINT on line 6"),
    "missing open brace": (edit(7, None), 7, "expected '{' after JOINT 'Leg'", "'OFFSET'"),
    "missing close brace": (edit(14, None), 20, "expected '}' closing joint 'Hips'", "found MOTION"),
    "extra close brace": (edit(19, "\t}}"), 20, "expected MOTION after the ROOT joint's closing '}'", "'}'"),
    "hierarchy cut short": ("\n".join(LINES[:9]), 9, "expected '}' closing joint 'Leg'", "end of the file"),
    "OFFSET with two numbers": (edit(8, "\t\tOFFSET 1 -2"), 8, "OFFSET of joint 'Leg' has 2 numbers, expected 3"),
    "OFFSET with four numbers": (edit(8, "\t\tOFFSET 1 -2 0.5 7"), 8, "column 19", "has more than 3 numbers", "'7'"),
    "OFFSET with a word": (edit(8, "\t\tOFFSET 1 x 0.5"), 8, "column 12", "OFFSET of joint 'Leg'", "'x'"),
    "OFFSET with nan": (edit(8, "\t\tOFFSET 1 nan 0.5"), 8, "finite number"),
    "OFFSET overflow": (edit(8, "\t\tOFFSET 1 1e400 0.5"), 8, "within"),
    "second OFFSET": (edit(9, "\t\tOFFSET 1 2 3"), 9, "one OFFSET in joint 'Leg'"),
    "no OFFSET before child": (edit(4, None), 5, "expected OFFSET in joint 'Hips' before its child joints"),
    "joint without OFFSET": (edit(17, None), 18, "joint 'Tail' closes without an OFFSET"),
    "unknown channel": (edit(9, "\t\tCHANNELS 3 Xrotation Wrotation Zrotation"), 9, "unknown channel name", "'Wrotation'"),
    "count above names": (edit(9, "\t\tCHANNELS 4 Xrotation Yrotation Zrotation"), 9, "names 3 channels, its count says 4"),
    "names above count": (edit(9, "\t\tCHANNELS 2 Xrotation Yrotation Zrotation"), 9, "more channels than its count 2"),
    "count too large": (edit(9, "\t\tCHANNELS 7 Xrotation Yrotation Zrotation"), 9, "channel count from 0 to 6", "'7'"),
    "count not a number": (edit(9, "\t\tCHANNELS three Xrotation Yrotation Zrotation"), 9, "channel count", "'three'"),
    "count superscript": (edit(9, "\t\tCHANNELS \u00b3 Xrotation Yrotation Zrotation"), 9, "channel count"),
    "two rotation channels": (edit(9, "\t\tCHANNELS 2 Xrotation Yrotation"), 9, "2 rotation channels; expected 0 or 3"),
    "repeated channel": (edit(9, "\t\tCHANNELS 3 Xrotation Xrotation Zrotation"), 9, "repeated"),
    "second CHANNELS": (edit(8, "\t\tCHANNELS 3 Xrotation Yrotation Zrotation"), 9, "a second CHANNELS"),
    "CHANNELS after a child": (edit(5, None).replace("\t}\n\tJOINT Tail", "\t}\n\tCHANNELS 3 Xposition Yposition Zposition\n\tJOINT Tail"),
                               14, "CHANNELS after its child joints"),
    "End Site without OFFSET": (edit(12, None), 12, "expected 'OFFSET' inside End Site", "'}'"),
    "End without Site": (edit(10, "\t\tEnd"), 11, "expected 'Site' after 'End'"),
    "End Site with more": (edit(13, "\t\t\tCHANNELS 1 Xposition"), 13, "expected '}' closing the End Site", "'CHANNELS'"),
    # A lost '}' shifts every later brace: the error shows where the imbalance surfaces.
    "End Site unclosed": (edit(13, None), 20, "expected '}' closing joint 'Hips'", "found MOTION"),
    "second End Site": (edit(14, "\t\tEnd Site { OFFSET 0 0 0 } }"), 14, "one End Site in joint 'Leg'"),
    "stray word": (edit(17, "\t\tOFSET 0 0 -1"), 17, "expected OFFSET, CHANNELS, JOINT, End Site or '}'", "'OFSET'"),
    "ROOT inside a joint": (edit(15, "\tROOT Tail"), 15, "only one ROOT per file"),
    "second ROOT": (GOOD.replace("MOTION", "ROOT B\n{\nOFFSET 0 0 0\n}\nMOTION"), 21, "only one ROOT per file is supported"),
    "no channels at all": ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n}\nMOTION\nFrames: 1\nFrame Time: 1\n\n", 6, "no CHANNELS"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_text_names_line_and_expectation(case):
    text, line, *words = CASES[case]
    expect_error(text, line, *words)


def test_crlf_keeps_line_numbers():
    text = edit(25, LINES[24].replace("-10", "abc")).replace("\n", "\r\n")
    expect_error(text, 25, "'abc'")


def test_long_garbage_token_is_cut_in_the_message():
    e = expect_error(edit(1, "x" * 100000), 1, "expected 'HIERARCHY'")
    assert "x" * 41 not in str(e)


def test_too_many_joints():
    kids = "JOINT j\n{\nOFFSET 0 0 0\n}\n" * (MAX_JOINTS + 5)
    text = f"HIERARCHY\nROOT r\n{{\nOFFSET 0 0 0\nCHANNELS 1 Xposition\n{kids}}}\nMOTION\nFrames: 1\nFrame Time: 1\n0\n"
    expect_error(text, 6 + 4 * (MAX_JOINTS - 1), f"more than {MAX_JOINTS} joints")


def test_read_bvh_missing_file_and_folder(tmp_path):
    for p in (tmp_path / "nope.bvh", tmp_path):
        with pytest.raises(BVHError) as e:
            read_bvh(p)
        assert type(e.value) is BVHError and e.value.line is None
        assert str(e.value).startswith(str(p)) and "cannot read the file" in str(e.value)


def _peak_bytes(fn) -> int:
    tracemalloc.start()
    try:
        fn()
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    return peak


def test_huge_frame_count_allocates_nothing_huge():
    text = edit(22, "Frames: 999999999999")

    def run():
        expect_error(text, 25, "expected 999999999999 frames", "ends after 2")

    assert _peak_bytes(run) < 1_000_000


def test_many_lines_under_a_wide_header_stay_bounded():
    """6000 channels declared, a million one-character lines: the data array must not be sized
    by the line count (that would be 48 GB)."""
    chans = "".join("JOINT j\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation\n}\n"
                    for _ in range(1000))
    text = f"HIERARCHY\nROOT r\n{{\nOFFSET 0 0 0\n{chans}}}\nMOTION\nFrames: 999999999\nFrame Time: 1\n" + "0\n" * 1_000_000
    line = text[:text.index("Frame Time")].count("\n") + 2

    def run():
        expect_error(text, line, "frame 1 has 1 values, expected 6000")

    assert _peak_bytes(run) < 6 * len(text) + 50_000_000


def test_50_mb_of_garbage_fails_fast_with_bounded_memory(tmp_path):
    p = tmp_path / "garbage.bvh"
    rng_bytes = os.urandom(1 << 20) * 50  # 50 MiB
    p.write_bytes(rng_bytes)
    peak = _peak_bytes(lambda: pytest.raises(BVHError, read_bvh, p))
    assert peak < 6 * len(rng_bytes)  # measured: 3.6x (the bytes, the text, its lines)
    with pytest.raises(BVHError) as e:
        read_bvh(p)
    assert type(e.value) is BVHError and "expected 'HIERARCHY'" in str(e.value)


def test_50_mb_of_garbage_after_a_good_header_fails_at_its_first_line():
    junk = ("0 " * 11 + "zz\n") * (50_000_000 // 26)
    text = GOOD[:GOOD.index("1 2 3 10")].replace("Frames: 2", "Frames: 5000000") + junk
    expect_error(text, 24, "frame 1, value 12", "'zz'")
