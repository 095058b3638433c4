"""Fuzzing the BVH reader with hypothesis: real files from ../shared/bvh corrupted in random ways
(lines deleted, duplicated, swapped; truncation at a random byte; tokens replaced by garbage, nan,
inf or huge numbers; braces removed; channel counts changed; random characters inserted; line ends
mixed). Only two outcomes are allowed: a BVHError naming a line of the text, or a valid Motion
that writes and reads back. Derandomized and bounded (200 examples in all) so CI is reproducible.
"""
from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import CORPUS, CORPUS_FILES, CORPUS_NAMES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trainer.motion.bvh import MAX_ABS_VALUE, BVHError, parse_bvh, read_bvh, split_lines, write_bvh
from trainer.motion.fk import motion_positions

FRAMES_KEPT = 8  # each corpus file is cut to its hierarchy and first frames (Frames: adjusted)
SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

GARBAGE = ["nan", "NaN", "inf", "-inf", "1e999", "-1e400", "1e308", "9" * 40, "1e12", "abc", "", "{", "}",
           "{}", "ROOT", "JOINT", "End", "Site", "OFFSET", "CHANNELS", "MOTION", "Frames:", "Frame Time:",
           "0x1F", "1_000", "\u0661\u0662", "\u00b3", "1.2.3", "--1", "+", ".", "e5", "\x00", "\ufeff",
           "Xrotation", "Wposition", "7", "-1", "1000000", "0.0"]


def _short(text: str) -> str:
    """The hierarchy and the first FRAMES_KEPT frames of a corpus text, keeping its line ends."""
    head, rest = re.split(r"(?m)^MOTION", text, maxsplit=1)
    eol = "\r\n" if "\r\n" in text else "\n"
    lines = [ln for ln in split_lines(rest) if ln.strip()]
    frames_line, time_line, data = lines[0], lines[1], lines[2:]
    n = min(FRAMES_KEPT, len(data))
    assert frames_line.strip().startswith("Frames:")
    return head + eol.join(["MOTION", f"Frames: {n}", time_line] + data[:n]) + eol


_TEXTS: dict[str, str] = {}


def corpus_text(name: str) -> str:
    p = CORPUS / name
    if not p.is_file():
        pytest.skip(f"BVH corpus file {p} is absent (the corpus lives in ../shared/bvh beside the repository)")
    if name not in _TEXTS:
        _TEXTS[name] = _short(p.read_bytes().decode("utf-8"))
    return _TEXTS[name]


# --- mutations: each takes the text and hypothesis' draw function ------------------------------

def _lines(text):
    return text.split("\n")


def delete_line(text, draw):
    ls = _lines(text)
    del ls[draw(st.integers(0, len(ls) - 1))]
    return "\n".join(ls)


def duplicate_line(text, draw):
    ls = _lines(text)
    i = draw(st.integers(0, len(ls) - 1))
    return "\n".join(ls[:i + 1] + ls[i:])


def swap_lines(text, draw):
    ls = _lines(text)
    i, j = draw(st.integers(0, len(ls) - 1)), draw(st.integers(0, len(ls) - 1))
    ls[i], ls[j] = ls[j], ls[i]
    return "\n".join(ls)


def truncate(text, draw):
    return text[:draw(st.integers(0, len(text)))]


def replace_token(text, draw):
    toks = list(re.finditer(r"\S+", text))
    if not toks:
        return text
    m = toks[draw(st.integers(0, len(toks) - 1))]
    new = draw(st.one_of(st.sampled_from(GARBAGE), st.text(max_size=6),
                         st.floats(allow_nan=True, allow_infinity=True).map(repr)))
    return text[:m.start()] + new + text[m.end():]


def remove_brace(text, draw):
    where = [m.start() for m in re.finditer(r"[{}]", text)]
    if not where:
        return text
    k = where[draw(st.integers(0, len(where) - 1))]
    return text[:k] + text[k + 1:]


def change_channel_count(text, draw):
    where = list(re.finditer(r"CHANNELS\s+(\d+)", text))
    if not where:
        return text
    m = where[draw(st.integers(0, len(where) - 1))]
    new = draw(st.one_of(st.integers(0, 9).map(str), st.sampled_from(["-3", "x", "3.0", "", "66"])))
    return text[:m.start(1)] + new + text[m.end(1):]


def change_frames(text, draw):
    new = draw(st.one_of(st.integers(0, 10 ** 13).map(str), st.sampled_from(["-1", "2.0", "", "ten", "9" * 30])))
    return re.sub(r"Frames:[ \t]*\d+", "Frames: " + new, text, count=1)


def insert_chars(text, draw):
    k = draw(st.integers(0, len(text)))
    junk = draw(st.one_of(st.text(min_size=1, max_size=8),
                          st.binary(min_size=1, max_size=8).map(lambda b: b.decode("latin-1"))))
    return text[:k] + junk + text[k:]


def mix_line_ends(text, draw):
    ls = _lines(text)
    ends = draw(st.lists(st.sampled_from(["\n", "\r\n", "\r", "\n\n", "\r\r\n"]), min_size=len(ls), max_size=len(ls)))
    return "".join(l + e for l, e in zip(ls, ends))


MUTATIONS = [delete_line, duplicate_line, swap_lines, truncate, replace_token, remove_brace,
             change_channel_count, change_frames, insert_chars, mix_line_ends]


@st.composite
def corrupted(draw):
    name = draw(st.sampled_from(CORPUS_NAMES))
    text = corpus_text(name)
    ops = draw(st.lists(st.sampled_from(MUTATIONS), min_size=1, max_size=3))
    for op in ops:
        text = op(text, draw)
    return name, [op.__name__ for op in ops], text


def check_outcome(text: str, source: str = "fuzz.bvh") -> None:
    """A BVHError naming a line of the text, or a valid motion that writes and reads back."""
    try:
        m = parse_bvh(text, source)
    except BVHError as e:
        assert type(e) is BVHError
        assert e.line is not None and 1 <= e.line <= len(split_lines(text)), (e.line, str(e))
        msg = str(e)
        assert msg.startswith(f"{source}:{e.line}: ") and "\n" not in msg and "\r" not in msg
        return
    s = m.skeleton
    assert m.data.shape == (m.num_frames, s.num_channels) and m.num_frames >= 1
    assert np.all(np.abs(m.data) <= MAX_ABS_VALUE) and np.all(np.abs(s.offsets) <= MAX_ABS_VALUE)
    assert m.frame_time > 0 and np.isfinite(m.frame_time)
    assert all(0 <= p < j for j, p in enumerate(s.parents) if j > 0)
    assert np.all(np.isfinite(motion_positions(m)))
    back = parse_bvh(write_bvh(m), "rewritten")
    assert back.skeleton.names == s.names and back.skeleton.channels == s.channels
    assert np.array_equal(back.skeleton.offsets, s.offsets)


@settings(max_examples=170, **SETTINGS)
@given(corrupted())
def test_corrupted_corpus_files_give_bvh_error_or_a_valid_motion(case):
    name, ops, text = case
    check_outcome(text)


@settings(max_examples=30, **SETTINGS)
@given(st.binary(max_size=400), st.sampled_from(["", "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 "]))
def test_random_bytes_through_read_bvh(tmp_path_factory, data, prefix):
    p = tmp_path_factory.getbasetemp() / "fuzz_bytes.bvh"
    p.write_bytes(prefix.encode() + data)
    try:
        read_bvh(p)
    except BVHError as e:
        assert type(e) is BVHError and e.line is not None and str(e).startswith(str(p))


def test_unmutated_short_texts_parse():
    """The fuzz starts from valid texts (else it would test nothing but the first error)."""
    for name in CORPUS_NAMES:
        m = parse_bvh(corpus_text(name))
        assert m.num_frames == min(FRAMES_KEPT, CORPUS_FILES[name][2])
