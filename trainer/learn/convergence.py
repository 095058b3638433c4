"""Whether a run stopped while its model was still learning: the training's last line says so.

A budget in minutes gives a clip as many steps as the machine manages, and how many a clip needs
differs (docs/quality.md, "On any clip": on this machine 10 minutes gave 2,679 steps to a
27-joint 26-s clip and 13,584 to a 1.4-s one). What the run can measure about itself is its loss
curve: the step losses of the last quarter of the run against those of the quarter before it,
as geometric means (the loss at a random noise level spans orders of magnitude, so a mean of
logs is not dominated by the few high-noise steps). The learning rate decays over the run, which
by itself lowers the loss a little; a curve that still drops by STILL_FALLING or more at the end
had not levelled off. docs/quality.md ("Is the budget long enough?") compares this signal with
what longer training gave on the evaluation's clips.
"""
from __future__ import annotations

import math

STILL_FALLING = 0.10  # the drop of the last quarter's loss against the third quarter's that counts as still learning
MIN_STEPS = 400       # fewer logged steps than this say nothing


def last_quarter_drop(losses: list[float], min_count: int = MIN_STEPS) -> float | None:
    """1 - (geometric mean of the last quarter of `losses`) / (that of the quarter before), or None
    for fewer than min_count losses or a non-positive / non-finite one. losses: one per step, in
    order (or one mean per few steps, as the evaluation's losses.json, with a smaller min_count)."""
    n = len(losses)
    if n < min_count or not all(v > 0 and math.isfinite(v) for v in losses):
        return None
    q3, q4 = losses[n // 2: 3 * n // 4], losses[3 * n // 4:]
    mean_log = lambda xs: sum(math.log(v) for v in xs) / len(xs)  # noqa: E731
    return 1.0 - math.exp(mean_log(q4) - mean_log(q3))


def describe(drop: float | None, minutes: float, max_steps: int, out: str) -> str:
    """The training's line about its budget (--minutes, or --max-steps when that bounded the run):
    still learning, with what to run next, or levelled off."""
    if drop is None:
        return "budget: too few steps to tell whether the model had finished learning"
    if drop >= STILL_FALLING:
        given, more = ((f"its {max_steps} steps", f"--max-steps {2 * max_steps}") if max_steps
                       else (f"its {minutes:g} minutes", f"--minutes {2 * minutes:g}"))
        return (f"budget: the loss still fell {drop:.0%} over the last quarter of the run: the model was still "
                f"learning when {given} ran out; {more} --resume continues this run into {out} (what that gained "
                f"on the evaluation's clips: docs/quality.md, \"Is the budget long enough?\")")
    return f"budget: the loss had levelled off (it fell {drop:.0%} over the last quarter of the run)"
