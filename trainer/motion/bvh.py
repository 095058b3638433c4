"""BVH reading and writing for any skeleton.

parse_bvh(text, source) -> Motion is a pure function; every malformed input raises BVHError naming
the source, the line (1-based), the column or token, and what was expected. It never raises
anything else, never recurses (nesting depth is unlimited up to MAX_JOINTS joints), and its memory
stays proportional to the text, whatever `Frames:` claims.

Accepted: one ROOT with any number of JOINTs (or none), End Sites, leaf JOINTs without an End Site,
0 to 6 channels per joint (position channels on any joint, 0 or 3 rotation channels, any order),
CRLF / LF / CR line ends, tabs or spaces, braces glued to names ("Hips{"), names with spaces or
colons, channel names in any letter case, any positive Frame Time. Numbers are plain decimals
("-1.5", "2e-3"); nan, inf, "1_000" and |values| above MAX_ABS_VALUE are refused.

write_bvh(motion) -> str keeps the hierarchy exactly: names, order, offsets (written with the
shortest digits that read back to the same float), End Sites, channel lists in their original
order, and the frame time (exact too). Channel values are written with 6 decimals.
"""
from __future__ import annotations

import codecs
import math
import os
import re

import numpy as np

from .motion import CHANNEL_NAMES, Motion, Skeleton

_CANONICAL = {c.lower(): c for c in CHANNEL_NAMES}
MAX_CHANNELS_PER_JOINT = 6
MAX_JOINTS = 10_000
MAX_ABS_VALUE = 1e9       # no offset or channel value of real motion comes near this
MAX_FILE_BYTES = 1 << 30  # read_bvh refuses files above 1 GiB

_TOKEN = re.compile(r"[{}]|[^\s{}]+")
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")  # linear time: no nested repeats
_DATA_CHARS = re.compile(r"[0-9eE+\-.\s]*")  # a data line made of these needs no per-token check


class BVHError(ValueError):
    """A malformed BVH file. `line` is 1-based; the message names source, line and what was expected."""

    def __init__(self, source: str, line: int | None, message: str):
        self.source, self.line, self.reason = source, line, message
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {message}")


def _show(tok: str) -> str:
    """A token for an error message, cut to 40 characters."""
    return repr(tok[:40] + ("..." if len(tok) > 40 else ""))


def split_lines(text: str) -> list[str]:
    """Lines of a text whose line ends are CRLF, LF or CR (nothing else counts as a line end)."""
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text.split("\n")


def _last_line(lines: list[str]) -> int:
    """1-based number of the last line that has anything on it (1 for an empty text)."""
    n = len(lines)
    while n > 1 and not lines[n - 1].strip():
        n -= 1
    return n


def _number(tok: str) -> float | None:
    """The value of a plain decimal token within +-MAX_ABS_VALUE, else None."""
    if not _NUMBER.fullmatch(tok):
        return None
    v = float(tok)
    return v if abs(v) <= MAX_ABS_VALUE else None


def _number_problem(tok: str) -> str:
    """Why `tok` is not an acceptable number, for an error message."""
    if _NUMBER.fullmatch(tok):
        return f"expected a number within +-{MAX_ABS_VALUE:g}, found {_show(tok)}"
    try:
        if not math.isfinite(float(tok)):
            return f"expected a finite number, found {_show(tok)}"
    except ValueError:
        pass
    return f"expected a number, found {_show(tok)}"


class _Tokens:
    """Whitespace- and brace-separated tokens of the HIERARCHY part, read lazily (so garbage fails
    at its first token), each as (text, line, column), both 1-based. Stops at the MOTION keyword."""

    def __init__(self, lines: list[str], source: str):
        self.lines, self.source = lines, source
        self.motion: tuple[int, int] | None = None  # (line index, column after MOTION)
        self._scan = self._tokens()
        self._ahead: tuple[str, int, int] | None = None
        self._done = False

    def _tokens(self):
        for n, line in enumerate(self.lines):
            for m in _TOKEN.finditer(line):
                if m.group(0) == "MOTION":
                    self.motion = (n, m.end())
                    return
                yield m.group(0), n + 1, m.start() + 1

    def peek(self) -> tuple[str, int, int] | None:
        if self._ahead is None and not self._done:
            self._ahead = next(self._scan, None)
            self._done = self._ahead is None
        return self._ahead

    def take(self) -> tuple[str, int, int] | None:
        t = self.peek()
        self._ahead = None
        return t

    def error(self, message: str, at: tuple[str, int, int] | None = None) -> BVHError:
        """BVHError at token `at` (default: the next one), or at the end of the hierarchy."""
        at = at or self.peek()
        if at is None:
            if self.motion is not None:
                return BVHError(self.source, self.motion[0] + 1, f"{message}, found MOTION")
            return BVHError(self.source, _last_line(self.lines), f"{message}, found the end of the file")
        return BVHError(self.source, at[1], f"column {at[2]}: {message}, found {_show(at[0])}")

    def expect(self, word: str, context: str = "") -> tuple[str, int, int]:
        t = self.peek()
        if t is None or t[0] != word:
            raise self.error(f"expected {word!r}{context}")
        return self.take()

    def numbers(self, count: int, what: str, keyword: tuple[str, int, int]) -> list[float]:
        """`count` numbers after `keyword`; a short list names the keyword's line."""
        out = []
        for _ in range(count):
            t = self.peek()
            if t is None or (t[1] != keyword[1] and _number(t[0]) is None):
                raise BVHError(self.source, keyword[1],
                               f"{what} has {len(out)} numbers, expected {count}")
            v = _number(t[0])
            if v is None:
                raise BVHError(self.source, t[1], f"column {t[2]}: {what}: {_number_problem(t[0])}")
            out.append(v)
            self.take()
        t = self.peek()
        if t is not None and t[1] == keyword[1] and _NUMBER.fullmatch(t[0]):
            raise self.error(f"{what} has more than {count} numbers", t)
        return out


def _parse_hierarchy(tk: _Tokens) -> Skeleton:
    """HIERARCHY ... up to MOTION -> Skeleton, with an explicit stack instead of recursion."""
    tk.expect("HIERARCHY", " at the start of the file")
    if tk.peek() is None or tk.peek()[0] != "ROOT":
        raise tk.error("expected ROOT")
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float] | None] = []
    channels: list[list[str]] = []
    end_sites: dict[int, np.ndarray] = {}
    has_child: list[bool] = []
    stack: list[int] = []

    def open_joint(parent: int) -> None:
        kw = tk.take()
        name_toks = []
        while tk.peek() is not None and tk.peek()[1] == kw[1] and tk.peek()[0] not in "{}":
            name_toks.append(tk.take()[0])
        if not name_toks:
            raise tk.error(f"expected a joint name after {kw[0]} on line {kw[1]}")
        if len(names) >= MAX_JOINTS:
            raise BVHError(tk.source, kw[1], f"more than {MAX_JOINTS} joints")
        names.append(" ".join(name_toks))
        parents.append(parent)
        offsets.append(None)
        channels.append([])
        has_child.append(False)
        stack.append(len(names) - 1)
        tk.expect("{", f" after {kw[0]} {names[-1]!r}")

    open_joint(-1)
    while stack:
        j = stack[-1]
        name = names[j]
        t = tk.peek()
        if t is None:
            raise tk.error(f"expected '}}' closing joint {name!r}")
        word = t[0]
        if word == "}":
            tk.take()
            if offsets[j] is None:
                raise BVHError(tk.source, t[1], f"joint {name!r} closes without an OFFSET")
            stack.pop()
        elif word == "OFFSET":
            tk.take()
            if offsets[j] is not None:
                raise tk.error(f"expected one OFFSET in joint {name!r}, this is a second", t)
            offsets[j] = tk.numbers(3, f"OFFSET of joint {name!r}", t)
        elif word == "CHANNELS":
            tk.take()
            if channels[j] or has_child[j]:
                what = "a second CHANNELS" if channels[j] else "CHANNELS after its child joints"
                raise tk.error(f"joint {name!r} has {what} (expected them once, before any child)", t)
            channels[j] = _parse_channels(tk, t, name)
        elif word == "JOINT":
            if offsets[j] is None:
                raise tk.error(f"expected OFFSET in joint {name!r} before its child joints", t)
            has_child[j] = True
            open_joint(j)
        elif word == "End":
            tk.take()
            tk.expect("Site", " after 'End'")
            tk.expect("{", " after 'End Site'")
            kw = tk.expect("OFFSET", " inside End Site")
            if j in end_sites:
                raise tk.error(f"expected one End Site in joint {name!r}, this is a second", t)
            end_sites[j] = np.array(tk.numbers(3, f"End Site OFFSET of joint {name!r}", kw))
            tk.expect("}", " closing the End Site")
        elif word == "ROOT":
            raise tk.error(f"expected JOINT, End Site or '}}' in joint {name!r} (only one ROOT per file)", t)
        else:
            raise tk.error(f"expected OFFSET, CHANNELS, JOINT, End Site or '}}' in joint {name!r}", t)
    t = tk.peek()
    if t is not None:
        extra = " (only one ROOT per file is supported)" if t[0] == "ROOT" else ""
        raise tk.error(f"expected MOTION after the ROOT joint's closing '}}'{extra}")
    if tk.motion is None:
        raise BVHError(tk.source, _last_line(tk.lines), "expected MOTION after the hierarchy, found the end of the file")
    return Skeleton(
        names=names,
        parents=np.array(parents, dtype=np.int64),
        offsets=np.array(offsets, dtype=np.float64).reshape(-1, 3),
        channels=channels,
        end_sites=end_sites,
    )


def _parse_channels(tk: _Tokens, kw: tuple[str, int, int], name: str) -> list[str]:
    """CHANNELS n name1 .. name_n (the keyword already taken) -> canonical channel names."""
    ct = tk.peek()
    if ct is None or not re.fullmatch(r"[0-9]{1,2}", ct[0]) or int(ct[0]) > MAX_CHANNELS_PER_JOINT:
        raise tk.error(f"expected a channel count from 0 to {MAX_CHANNELS_PER_JOINT} after CHANNELS")
    tk.take()
    count = int(ct[0])
    chans: list[str] = []
    for _ in range(count):
        c = tk.peek()
        if c is None or c[0].lower() not in _CANONICAL:
            if c is None or c[1] != kw[1]:
                raise BVHError(tk.source, kw[1], f"CHANNELS of joint {name!r} names {len(chans)} channels, "
                                                 f"its count says {count}")
            raise tk.error(f"unknown channel name (expected one of {', '.join(CHANNEL_NAMES)})", c)
        canon = _CANONICAL[c[0].lower()]
        if canon in chans:
            raise tk.error(f"expected each channel once in joint {name!r}, this one is repeated", c)
        chans.append(canon)
        tk.take()
    c = tk.peek()
    if c is not None and c[1] == kw[1] and c[0].lower() in _CANONICAL:
        raise tk.error(f"CHANNELS of joint {name!r} names more channels than its count {count}", c)
    nrot = sum(c.endswith("rotation") for c in chans)
    if nrot not in (0, 3):
        raise tk.error(f"joint {name!r} has {nrot} rotation channels; expected 0 or 3", ct)
    return chans


def _header_value(lines: list[str], n: int, key: str, source: str) -> tuple[str, int]:
    """Skip blank lines from index n; the rest of the line after `key` and its 1-based number."""
    while n < len(lines) and not lines[n].strip():
        n += 1
    if n >= len(lines):
        raise BVHError(source, _last_line(lines), f"expected '{key}', found the end of the file")
    s = lines[n].strip()
    if not s.lower().startswith(key.lower()):
        raise BVHError(source, n + 1, f"expected '{key}', found {_show(s)}")
    return s[len(key):].strip(), n + 1


def _parse_motion(lines: list[str], motion: tuple[int, int], nchan: int, source: str) -> tuple[np.ndarray, float]:
    n, col = motion
    after = lines[n][col:].strip()
    if after:
        raise BVHError(source, n + 1, f"expected nothing after MOTION, found {_show(after)}")
    if nchan == 0:
        raise BVHError(source, n + 1, "the hierarchy declares no CHANNELS, so there is no motion to read")
    val, n = _header_value(lines, n + 1, "Frames:", source)
    if not re.fullmatch(r"[0-9]+", val):
        raise BVHError(source, n, f"expected a whole number of frames after 'Frames:', found {_show(val)}")
    if len(val) > 15:
        raise BVHError(source, n, f"expected a frame count below 10^15 after 'Frames:', found {_show(val)}")
    nframes = int(val)
    if nframes == 0:
        raise BVHError(source, n, "the file has zero frames (expected 'Frames:' of at least 1)")
    val, n = _header_value(lines, n, "Frame Time:", source)
    frame_time = _number(val)
    if frame_time is None or frame_time <= 0:
        raise BVHError(source, n, f"expected a positive number of seconds after 'Frame Time:', found {_show(val)}")
    # Never allocate more rows than the text could hold: a row of nchan numbers is at least
    # 2 * nchan - 1 characters long, on a line of its own.
    rest = lines[n:]
    chars = sum(len(s) for s in rest)
    data = np.empty((min(nframes, len(rest), chars // (2 * nchan - 1) + 1), nchan))
    f = 0
    for i, s in enumerate(rest, start=n + 1):
        parts = s.split()
        if not parts:
            continue
        if f >= nframes:
            raise BVHError(source, i, f"expected {nframes} frames as 'Frames:' says, found more data lines")
        if len(parts) != nchan:
            raise BVHError(source, i, f"frame {f + 1} has {len(parts)} values, expected {nchan} (one per channel)")
        row = None
        if _DATA_CHARS.fullmatch(s):
            try:
                row = [float(p) for p in parts]
            except ValueError:
                row = None
        if row is None or max(map(abs, row)) > MAX_ABS_VALUE:
            k = next(k for k, p in enumerate(parts) if _number(p) is None)
            raise BVHError(source, i, f"frame {f + 1}, value {k + 1}: {_number_problem(parts[k])}")
        data[f] = row
        f += 1
    if f < nframes:
        raise BVHError(source, _last_line(lines),
                       f"expected {nframes} frames as 'Frames:' says, the data ends after {f} (truncated file?)")
    return data, frame_time


def parse_bvh(text: str, source: str = "<bvh>") -> Motion:
    """Parse BVH text. Raises BVHError (and nothing else) for every malformed input."""
    if text.startswith("\ufeff"):
        text = text[1:]
    lines = split_lines(text)
    tk = _Tokens(lines, source)
    skel = _parse_hierarchy(tk)
    data, frame_time = _parse_motion(lines, tk.motion, skel.num_channels, source)
    return Motion(skeleton=skel, data=data, frame_time=frame_time)


def read_bvh(path: str | os.PathLike) -> Motion:
    """Read a BVH file (UTF-8, UTF-16 with a BOM, or else Latin-1); I/O problems also become BVHError."""
    path = os.fspath(path)
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise BVHError(path, None, f"the file is {size} bytes; expected at most {MAX_FILE_BYTES} for a BVH file")
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as e:
        raise BVHError(path, None, f"cannot read the file ({e.strerror or e})") from None
    if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        text = raw.decode("utf-16", errors="replace")
    else:
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            text = raw.decode("latin-1")
    del raw  # the text alone from here on (memory)
    return parse_bvh(text, source=path)


def _fmt(v: float) -> str:
    """A channel value: 6 decimals, trailing zeros dropped."""
    s = f"{v:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _exact(v: float) -> str:
    """The shortest plain decimal that reads back as exactly this float."""
    s = np.format_float_positional(float(v), unique=True, trim="-")
    return "0" if s == "-0" else s


def _check_writable(motion: Motion) -> None:
    skel = motion.skeleton
    if motion.data.ndim != 2 or motion.data.shape[1] != skel.num_channels:
        raise ValueError(f"motion data has shape {motion.data.shape}, expected (frames, {skel.num_channels})")
    if not np.all(np.isfinite(motion.data)):
        f = int(np.argwhere(~np.isfinite(motion.data))[0, 0])
        raise ValueError(f"motion data has a non-finite value in frame {f + 1}")
    if not (math.isfinite(motion.frame_time) and motion.frame_time > 0):
        raise ValueError(f"frame_time must be a positive number of seconds, got {motion.frame_time}")
    for name in skel.names:
        if not name.strip() or any(c in name for c in "{}\r\n"):
            raise ValueError(f"joint name {name!r} cannot be written to BVH (empty, braces or line breaks)")


def write_bvh(motion: Motion) -> str:
    """BVH text for a motion (LF line endings, tabs for indentation). ValueError when the motion
    cannot be written as a valid file (non-finite values, data not matching the channels)."""
    _check_writable(motion)
    skel = motion.skeleton
    children: list[list[int]] = [[] for _ in range(skel.num_joints)]
    for j, p in enumerate(skel.parents):
        if p >= 0:
            children[p].append(j)
    out = ["HIERARCHY"]
    # Explicit stack (no recursion): ("open", j, depth) writes a joint's head, ("close", ...) its tail.
    todo: list[tuple[str, int, int]] = [("open", 0, 0)]
    while todo:
        what, j, depth = todo.pop()
        ind = "\t" * depth
        if what == "open":
            out.append(f"{ind}{'ROOT' if depth == 0 else 'JOINT'} {skel.names[j]}")
            out.append(f"{ind}{{")
            out.append(f"{ind}\tOFFSET {' '.join(_exact(v) for v in skel.offsets[j])}")
            if skel.channels[j] or depth == 0:
                out.append(f"{ind}\tCHANNELS {len(skel.channels[j])}" + "".join(" " + c for c in skel.channels[j]))
            todo.append(("close", j, depth))
            todo.extend(("open", c, depth + 1) for c in reversed(children[j]))
        else:
            if j in skel.end_sites:
                out.append(f"{ind}\tEnd Site")
                out.append(f"{ind}\t{{")
                out.append(f"{ind}\t\tOFFSET {' '.join(_exact(v) for v in skel.end_sites[j])}")
                out.append(f"{ind}\t}}")
            out.append(f"{ind}}}")
    out.append("MOTION")
    out.append(f"Frames: {motion.num_frames}")
    out.append(f"Frame Time: {_exact(motion.frame_time)}")
    for row in motion.data:
        out.append(" ".join(_fmt(v) for v in row))
    return "\n".join(out) + "\n"


def save_bvh(motion: Motion, path: str | os.PathLike) -> None:
    """Write atomically: a reader never sees half a file."""
    from ..io_utils import atomic_write_text

    atomic_write_text(path, write_bvh(motion))
