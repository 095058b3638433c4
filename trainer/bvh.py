"""BVH reading and writing for any skeleton.

parse_bvh(text, source) -> Motion is a pure function; every malformed input raises BVHError naming
the source, the line (1-based), the column or token, and what was expected. write_bvh(motion)
-> str keeps the hierarchy exactly: names, order, offsets, End Sites, channel lists in their
original order and the frame time.
"""
from __future__ import annotations

import math
import os
import re

import numpy as np

from .motion import CHANNEL_NAMES, Motion, Skeleton

_CANONICAL = {c.lower(): c for c in CHANNEL_NAMES}
MAX_CHANNELS_PER_JOINT = 6


class BVHError(ValueError):
    """A malformed BVH file. `line` is 1-based; the message names source, line and what was expected."""

    def __init__(self, source: str, line: int | None, message: str):
        self.source, self.line, self.reason = source, line, message
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {message}")


class _Tokens:
    """Whitespace tokens of the HIERARCHY part, each with its line and column (1-based)."""

    def __init__(self, lines: list[str], source: str):
        self.source = source
        self.toks: list[tuple[str, int, int]] = []
        self.lines = lines
        self.pos = 0
        self.motion_line = None  # index into lines of the MOTION keyword
        for n, line in enumerate(lines):
            for m in re.finditer(r"\S+", line):
                tok = m.group(0)
                if tok == "MOTION":
                    self.motion_line = n
                    return
                # Braces glued to names ("Hips{") are split off.
                for part in re.findall(r"[{}]|[^{}]+", tok):
                    self.toks.append((part, n + 1, m.start() + 1))

    def error(self, message: str, at: tuple[str, int, int] | None = None) -> BVHError:
        if at is None:
            at = self.toks[self.pos] if self.pos < len(self.toks) else None
        if at is None:
            line = (self.motion_line + 1) if self.motion_line is not None else len(self.lines)
            return BVHError(self.source, line, f"{message}, found the end of the hierarchy")
        return BVHError(self.source, at[1], f"column {at[2]}: {message}, found {at[0]!r}")

    def peek(self) -> tuple[str, int, int] | None:
        return self.toks[self.pos] if self.pos < len(self.toks) else None

    def next(self, expected: str) -> tuple[str, int, int]:
        t = self.peek()
        if t is None:
            raise self.error(f"expected {expected}")
        self.pos += 1
        return t

    def expect(self, word: str) -> tuple[str, int, int]:
        t = self.peek()
        if t is None or t[0] != word:
            raise self.error(f"expected {word!r}")
        self.pos += 1
        return t

    def number(self, what: str) -> float:
        t = self.next(what)
        try:
            v = float(t[0])
        except ValueError:
            raise self.error(f"expected a number for {what}", t) from None
        if not math.isfinite(v):
            raise self.error(f"expected a finite number for {what}", t)
        return v

    def rest_of_line(self, line: int) -> list[tuple[str, int, int]]:
        out = []
        while self.pos < len(self.toks) and self.toks[self.pos][1] == line and self.toks[self.pos][0] not in "{}":
            out.append(self.toks[self.pos])
            self.pos += 1
        return out


def _parse_joint(tk: _Tokens, parent: int, names, parents, offsets, channels, end_sites, depth: int) -> None:
    kw = tk.next("ROOT or JOINT")
    if depth > 1000:
        raise tk.error("hierarchy nested deeper than 1000 joints", kw)
    name_toks = tk.rest_of_line(kw[1])
    if not name_toks:
        raise tk.error(f"expected a joint name after {kw[0]}")
    name = " ".join(t[0] for t in name_toks)
    j = len(names)
    names.append(name)
    parents.append(parent)
    offsets.append(None)
    channels.append([])
    tk.expect("{")
    seen_offset = seen_channels = False
    while True:
        t = tk.peek()
        if t is None:
            raise tk.error(f"expected '}}' closing joint {name!r}")
        word = t[0]
        if word == "}":
            tk.pos += 1
            break
        if word == "OFFSET":
            tk.pos += 1
            if seen_offset:
                raise tk.error(f"second OFFSET in joint {name!r}", t)
            offsets[j] = [tk.number(f"OFFSET of {name!r}") for _ in range(3)]
            seen_offset = True
        elif word == "CHANNELS":
            tk.pos += 1
            if seen_channels:
                raise tk.error(f"second CHANNELS in joint {name!r}", t)
            ct = tk.next("a channel count")
            if not ct[0].isdigit() or int(ct[0]) > MAX_CHANNELS_PER_JOINT:
                raise tk.error(f"expected a channel count from 0 to {MAX_CHANNELS_PER_JOINT}", ct)
            chans = []
            for _ in range(int(ct[0])):
                c = tk.next(f"{ct[0]} channel names")
                canon = _CANONICAL.get(c[0].lower())
                if canon is None:
                    raise tk.error(f"unknown channel name (expected one of {', '.join(CHANNEL_NAMES)})", c)
                if canon in chans:
                    raise tk.error(f"channel repeated in joint {name!r}", c)
                chans.append(canon)
            nrot = sum(c.endswith("rotation") for c in chans)
            if nrot not in (0, 3):
                raise tk.error(f"joint {name!r} has {nrot} rotation channels; 0 or 3 are supported", ct)
            channels[j] = chans
            seen_channels = True
        elif word in ("JOINT", "ROOT"):
            if word == "ROOT":
                raise tk.error("expected JOINT, End Site or '}' (a second ROOT inside a joint)", t)
            if not seen_offset:
                raise tk.error(f"expected OFFSET in joint {name!r} before its children", t)
            _parse_joint(tk, j, names, parents, offsets, channels, end_sites, depth + 1)
        elif word == "End":
            tk.pos += 1
            tk.expect("Site")
            tk.expect("{")
            tk.expect("OFFSET")
            if j in end_sites:
                raise tk.error(f"second End Site in joint {name!r}", t)
            end_sites[j] = np.array([tk.number("End Site OFFSET") for _ in range(3)])
            tk.expect("}")
        else:
            raise tk.error(f"expected OFFSET, CHANNELS, JOINT, End Site or '}}' in joint {name!r}", t)
    if not seen_offset:
        raise BVHError(tk.source, t[1], f"joint {name!r} has no OFFSET")


def parse_bvh(text: str, source: str = "<bvh>") -> Motion:
    """Parse BVH text. Raises BVHError for every malformed input."""
    lines = text.splitlines()
    tk = _Tokens(lines, source)
    t = tk.peek()
    if t is None or t[0] != "HIERARCHY":
        raise tk.error("expected HIERARCHY at the start of the file")
    tk.pos += 1
    t = tk.peek()
    if t is None or t[0] != "ROOT":
        raise tk.error("expected ROOT")
    names, parents, offsets, channels, end_sites = [], [], [], [], {}
    _parse_joint(tk, -1, names, parents, offsets, channels, end_sites, 0)
    if tk.peek() is not None:
        raise tk.error("expected MOTION after the ROOT joint's closing '}'")
    if tk.motion_line is None:
        raise BVHError(source, len(lines), "expected MOTION after the hierarchy, found the end of the file")
    skel = Skeleton(
        names=names,
        parents=np.array(parents, dtype=np.int64),
        offsets=np.array(offsets, dtype=np.float64).reshape(-1, 3),
        channels=channels,
        end_sites=end_sites,
    )
    data, frame_time = _parse_motion(lines, tk.motion_line, skel.num_channels, source)
    return Motion(skeleton=skel, data=data, frame_time=frame_time)


def _header_value(lines: list[str], n: int, key: str, source: str) -> tuple[str, int]:
    while n < len(lines) and not lines[n].strip():
        n += 1
    if n >= len(lines):
        raise BVHError(source, len(lines), f"expected '{key}', found the end of the file")
    s = lines[n].strip()
    if not s.lower().startswith(key.lower()):
        raise BVHError(source, n + 1, f"expected '{key}', found {s[:40]!r}")
    return s[len(key):].strip(), n + 1


def _parse_motion(lines: list[str], motion_line: int, nchan: int, source: str) -> tuple[np.ndarray, float]:
    after = lines[motion_line].split("MOTION", 1)[1].strip()
    if after:
        raise BVHError(source, motion_line + 1, f"expected nothing after MOTION, found {after[:40]!r}")
    val, n = _header_value(lines, motion_line + 1, "Frames:", source)
    if not re.fullmatch(r"\d+", val):
        raise BVHError(source, n, f"expected a whole number of frames after 'Frames:', found {val!r}")
    nframes = int(val)
    if nframes == 0:
        raise BVHError(source, n, "the file has zero frames")
    val, n = _header_value(lines, n, "Frame Time:", source)
    try:
        frame_time = float(val)
    except ValueError:
        raise BVHError(source, n, f"expected a number after 'Frame Time:', found {val!r}") from None
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise BVHError(source, n, f"expected a positive frame time, found {val!r}")
    # Never allocate more rows than there are lines left, whatever Frames: claims.
    data = np.empty((min(nframes, len(lines) - n), nchan))
    f = 0
    for i in range(n, len(lines)):
        s = lines[i].strip()
        if not s:
            continue
        if f >= nframes:
            raise BVHError(source, i + 1, f"'Frames: {nframes}' but there are more data lines (this is line {f + 1} of the data)")
        parts = s.split()
        if len(parts) != nchan:
            raise BVHError(source, i + 1, f"frame {f + 1} has {len(parts)} values, expected {nchan} (one per channel)")
        try:
            row = [float(p) for p in parts]
        except ValueError:
            bad = next(k for k, p in enumerate(parts) if not _is_float(p))
            raise BVHError(source, i + 1, f"frame {f + 1}, value {bad + 1}: expected a number, found {parts[bad][:40]!r}") from None
        if not all(map(math.isfinite, row)):
            bad = next(k for k, v in enumerate(row) if not math.isfinite(v))
            raise BVHError(source, i + 1, f"frame {f + 1}, value {bad + 1}: expected a finite number, found {parts[bad]!r}")
        data[f] = row
        f += 1
    if f < nframes:
        raise BVHError(source, len(lines), f"'Frames: {nframes}' but the data ends after {f} frames (truncated file?)")
    return data, frame_time


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def read_bvh(path: str | os.PathLike) -> Motion:
    """Read a BVH file; undecodable bytes and I/O problems also become BVHError."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as e:
        raise BVHError(path, None, f"cannot read the file ({e.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return parse_bvh(text, source=path)


def _fmt(v: float) -> str:
    s = f"{v:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def write_bvh(motion: Motion) -> str:
    """BVH text for a motion (LF line endings, tabs for indentation)."""
    skel = motion.skeleton
    children: list[list[int]] = [[] for _ in range(skel.num_joints)]
    for j, p in enumerate(skel.parents):
        if p >= 0:
            children[p].append(j)
    out = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        ind = "\t" * depth
        out.append(f"{ind}{'ROOT' if depth == 0 else 'JOINT'} {skel.names[j]}")
        out.append(f"{ind}{{")
        out.append(f"{ind}\tOFFSET {' '.join(_fmt(v) for v in skel.offsets[j])}")
        if skel.channels[j] or depth == 0:
            out.append(f"{ind}\tCHANNELS {len(skel.channels[j])}" + "".join(" " + c for c in skel.channels[j]))
        for c in children[j]:
            emit(c, depth + 1)
        if j in skel.end_sites:
            out.append(f"{ind}\tEnd Site")
            out.append(f"{ind}\t{{")
            out.append(f"{ind}\t\tOFFSET {' '.join(_fmt(v) for v in skel.end_sites[j])}")
            out.append(f"{ind}\t}}")
        out.append(f"{ind}}}")

    emit(0, 0)
    out.append("MOTION")
    out.append(f"Frames: {motion.num_frames}")
    out.append(f"Frame Time: {motion.frame_time:.8g}")
    for row in motion.data:
        out.append(" ".join(_fmt(v) for v in row))
    return "\n".join(out) + "\n"


def save_bvh(motion: Motion, path: str | os.PathLike) -> None:
    """Write atomically: a reader never sees half a file."""
    from .io_utils import atomic_write_text

    atomic_write_text(path, write_bvh(motion))
