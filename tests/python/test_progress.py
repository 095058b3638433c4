"""trainer/learn/progress.py: plain newline-terminated lines in a file or a pipe, tqdm's bar on a terminal."""
from __future__ import annotations

import io

from trainer.learn.progress import Progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def run(stream, total: int, initial: int = 0, **kw) -> str:
    p = Progress(total, initial=initial, stream=stream, **kw)
    for n in range(initial + 1, total + 1):
        p.update(n, f"loss {1 / n:.4f}")
    p.update(total, "again at the end")
    p.close()
    return stream.getvalue()


def test_in_a_file_a_plain_line_every_five_percent():
    text = run(io.StringIO(), 1000)
    assert "\r" not in text and text.endswith("\n")
    lines = text.splitlines()
    assert len(lines) == 20  # 5 %, 10 %, ... 100 %, each once
    assert lines[0].startswith("train   5% 50/1000 steps") and "loss 0.0200" in lines[0]
    assert lines[-1].startswith("train 100% 1000/1000 steps")


def test_lines_stay_few_for_any_total_and_after_a_resume():
    for total in (1, 7, 33, 600, 100_000):
        lines = run(io.StringIO(), total, unit="s").splitlines()
        assert 1 <= len(lines) <= 21 and lines[-1].startswith(f"train 100% {total}/{total} s"), (total, lines)
    lines = run(io.StringIO(), 1000, initial=500).splitlines()
    assert len(lines) == 10 and lines[0].startswith("train  55% 550/1000")


def test_quiet_writes_nothing():
    assert run(io.StringIO(), 100, enabled=False) == ""


def test_on_a_terminal_the_bar_is_redrawn_in_place():
    text = run(Terminal(), 50)
    assert "\r" in text and "50/50" in text
