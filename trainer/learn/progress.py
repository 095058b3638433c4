"""The training progress on stderr, readable both live and in a log.

On a terminal it is tqdm's bar, redrawn in place with carriage returns. In a file or a pipe such a
bar is one endless line (a 10-minute training wrote hundreds of kilobytes without a newline), so
there it is a plain line each time another EVERY of the total is done: about 20 lines a run.
"""
from __future__ import annotations

import math
import sys
import time
from typing import TextIO

EVERY = 0.05  # a plain line per 5 % of the total


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(max(0.0, seconds))), 60)
    return f"{m // 60}:{m % 60:02d}:{s:02d}" if m >= 60 else f"{m:02d}:{s:02d}"


class Progress:
    """Progress towards `total` (steps, or seconds of a time budget: `unit`), starting at `initial`
    (a resumed run). update(n, status) reports n done so far and a status text such as the loss."""

    def __init__(self, total: int, initial: int = 0, unit: str = "step", stream: TextIO | None = None,
                 enabled: bool = True, every: float = EVERY, desc: str = "train"):
        self.stream = sys.stderr if stream is None else stream
        self.total, self.initial, self.unit, self.every, self.desc = max(1, total), initial, unit, every, desc
        self.enabled = enabled
        isatty = getattr(self.stream, "isatty", None)
        self.bar = None
        if enabled and isatty is not None and isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit=unit, dynamic_ncols=True, file=self.stream,
                            bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt}{unit} [{elapsed}<{remaining}{postfix}]")
        self.started = time.monotonic()
        self.next_mark = self._mark_after(initial)

    def _mark_after(self, n: int) -> float:
        """Where the next plain line is due: the first multiple of every * total above n, at most the
        total; past the total, never."""
        if n >= self.total:
            return math.inf
        step = self.every * self.total
        k = math.floor(n / step + 1e-9) + 1  # each k is due once: at most 1 / every lines
        return min(self.total, math.ceil(k * step - 1e-9))

    def update(self, n: int, status: str = "") -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix_str(status, refresh=False)
            self.bar.n = n
            self.bar.refresh()
            return
        if n < self.next_mark:
            return
        self.next_mark = self._mark_after(n)
        elapsed = time.monotonic() - self.started
        done = n - self.initial
        left = (self.total - n) * elapsed / done if done > 0 else 0.0
        unit = "steps" if self.unit == "step" else self.unit
        line = f"{self.desc} {100 * n / self.total:3.0f}% {n}/{self.total} {unit} [{_clock(elapsed)}<{_clock(left)}]"
        self.stream.write(line + (f" {status}" if status else "") + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
