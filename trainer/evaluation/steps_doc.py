"""docs/steps.md and docs/steps/<model>.png from the results of trainer.evaluation.steps_eval.

Tables: per model, coverage, global diversity and jitter ratio of each sampler at each count, a
tick where a run is within the tolerance of 50-step DDIM (trainer.learn.calibrate_steps), and the
fewest calls that pass; the plot draws the three scores against network calls, both samplers,
with the tolerance band around the reference.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..io_utils import atomic_write_text


# How the solver's timesteps and final step were chosen (issue 16), measured once on this machine on
# 2026-12-16 18:58-19:15 UTC at load average 5 to 9 with throwaway scripts; kept as text, not rerun.
CHOICE = [
    "## How the solver was chosen",
    "",
    "Measured once before this page's runs (2026-12-16, 18:58-19:15 UTC, this machine at load average 5 to 9), "
    "mean coverage of 5 samples per seed at the model's default variety:",
    "",
    "| variant (calls: 6 / 8 / 12) | normal, seeds 0-3 (DDIM 50: 0.753) | spider, seeds 0-1 (DDIM 50: 0.915) |",
    "|---|---|---|",
    "| DDIM | 0.692 / 0.706 / 0.725 | 0.875 / 0.885 / 0.905 |",
    "| 2M, t spaced as sqrt, 2nd order into the last step | 0.717 / 0.743 / 0.743 | 0.897 / 0.904 / 0.914 |",
    "| 2M, t spaced as sqrt, 1st order into the last step | 0.700 / 0.724 / 0.725 | 0.889 / 0.900 / 0.909 |",
    "| 2M, t uniform, 1st order into the last step (kept) | 0.703 / 0.721 / 0.732 | 0.872 / 0.886 / 0.897 |",
    "| 2M, t quadratic, 1st order into the last step | 0.717 / 0.722 / 0.735 | 0.853 / 0.867 / 0.885 |",
    "",
    "The first variant scored best but is not a solver of the ODE: on Gaussian data, where the ODE's end is known "
    "exactly (tests/python/test_solvers.py), its largest error grows with the calls (0.75 at 10, 0.46 at 50) "
    "because the second order's extrapolation by 1 / (2 r) blows up on the long last interval; the kept variant's "
    "falls (0.095 at 10 calls against DDIM's 0.245, 0.005 at 20 against 0.121). On these single-clip models a more "
    "accurate ODE solution buys little: the tables below show DPM-Solver++(2M) close to DDIM at every count, and "
    "the calls saved come mostly from calibrating the count per model.",
]


def machine_line() -> str:
    """This machine as measured on: cores and the load average when called."""
    load = os.getloadavg()
    return f"{os.cpu_count()} cores, no GPU, load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (1 / 5 / 15 min) at the start"


def name_of(model: str) -> str:
    """A short name for a model folder: the clip part of runs/evaluate/<clip>-<hash>/model, or the folder's name."""
    p = Path(model)
    return p.parent.name.rsplit("-", 1)[0] if p.name == "model" else p.name


def fewest_passing(runs: list[dict], sampler: str) -> int | None:
    """The fewest network calls of `sampler` within tolerance, or None."""
    ok = [r["calls"] for r in runs if r["sampler"] == sampler and r["ok"]]
    return min(ok) if ok else None


def plot(entry: dict, path: Path) -> None:
    """Three panels (coverage, global diversity, jitter ratio) against network calls, one line per
    sampler, the reference's tolerance band shaded."""
    from ..learn.calibrate_steps import TOLERANCE
    from .plots import _figure, _save

    runs = entry["runs"]
    ref = next(r for r in runs if (r["sampler"], r["steps"]) == ("ddim", 50))
    plt, (fig, axes) = _figure(1, 3, figsize=(13, 3.8))
    bands = {"coverage": TOLERANCE["coverage"], "global_diversity": TOLERANCE["global_diversity"] * ref["global_diversity"],
             "jitter_ratio": TOLERANCE["jitter_ratio"]}
    for ax, key in zip(axes, ("coverage", "global_diversity", "jitter_ratio")):
        ax.axhspan(ref[key] - bands[key], ref[key] + bands[key], color="0.88", label="50-step DDIM's tolerance")
        for sampler, style in (("ddim", "o-"), ("dpmpp2m", "s-"), ("distilled", "r*")):
            rs = sorted((r for r in runs if r["sampler"] == sampler), key=lambda r: r["calls"])
            if rs:
                ax.plot([r["calls"] for r in rs], [r[key] for r in rs], style, label=sampler,
                        ms=10 if sampler == "distilled" else 4)
        ax.set_xscale("log")
        ax.minorticks_off()
        ax.set_xticks([4, 6, 8, 10, 15, 20, 30, 50], labels=["4", "6", "8", "10", "15", "20", "30", "50"])
        ax.set_xlabel("network calls")
        ax.set_title(key.replace("_", " "))
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{name_of(entry['model'])}: variety {entry['variety']:g}, smoothing {entry['smoothing']:g}")
    _save(plt, fig, path)


def table(entry: dict) -> list[str]:
    """The markdown table of one model: a row per count, both samplers side by side."""
    rows = ["| steps | DDIM calls | DDIM cov | DDIM gdiv | DDIM jitter | ok | DPM++ calls | DPM++ cov | DPM++ gdiv | DPM++ jitter | ok |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    by = {(r["sampler"], r["steps"]): r for r in entry["runs"]}
    for k in sorted({r["steps"] for r in entry["runs"]}):
        cells = [str(k)]
        for sampler in ("ddim", "dpmpp2m"):
            r = by.get((sampler, k))
            cells += ["-"] * 5 if r is None else [str(r["calls"]), f"{r['coverage']:.3f}", f"{r['global_diversity']:.4f}",
                                                  f"{r['jitter_ratio']:.3f}", "yes" if r["ok"] else "no"]
        rows.append("| " + " | ".join(cells) + " |")
    for r in entry["runs"]:
        if r["sampler"] == "distilled":
            rows += ["", f"The distilled student (trainer.learn.distill, its folder's {r['steps']}-step network): "
                     f"{r['calls']} calls, coverage {r['coverage']:.3f}, global diversity {r['global_diversity']:.4f}, "
                     f"jitter ratio {r['jitter_ratio']:.3f}: {'within' if r['ok'] else 'outside'} the tolerance of 50-step DDIM."]
    return rows


def write(results: dict, out: Path) -> Path:
    """Write out.md (beside the folder `out`) and out/<model>.png; returns the markdown's path."""
    out = Path(out)
    md = out.parent / f"{out.name}.md"
    lines = ["# Quality against network calls", "",
             "Written by `python -m trainer steps-eval` (trainer/evaluation/steps_eval.py); do not edit by hand.", "",
             f"{results['n']} motions per run at the clip's length, seed {results['seed']}, each model's default variety "
             "and smoothing, scored against its clip with `trainer.motion.metrics.score`. A run is **ok** when it is within "
             "the tolerance of 50-step DDIM (coverage within 0.03, global diversity within 5 %, jitter ratio within 0.1). "
             "DDIM's calls are fewer than its steps from an SDEdit start (it visits only the respaced steps below t0); "
             "DPM-Solver++(2M) makes exactly its steps' calls (shared/DIFFUSION.md).", "",
             "Measured on this machine (each model's section gives the load when its runs started), sampling with "
             "onnxruntime on one thread.", "",
             "The calibrated count is what `trainer.learn.calibrate_steps` chooses (its own seeds 101 and 102, 8 samples each, a count passing on both; "
             "read from the manifest where it is calibrated, else computed without writing it); \"ok at seed 0\" says "
             "whether this page's 5 seed-0 samples at that count are within the tolerance, \"ok on 24 samples\" "
             "the same on 24 samples of seed 1 against their own 50-step DDIM (trainer.evaluation.steps_eval.check: "
             "with 5 samples of a short clip, one sample showing another part of the clip moves the mean coverage "
             "by more than the tolerance, so that verdict can flip with the number of samples).", "",
             "A model with a distilled student (`python -m trainer distill`, trainer/learn/distill.py) has a \"student\" "
             "run too: DDIM over the steps its student network was trained for; it becomes the calibrated default when it "
             "passed the same tolerance on the distillation's seeds 101, 102 and 103 (8 samples each) with fewer calls "
             "than the solver's count, which the next column gives.", "",
             "| model | variety | DDIM: fewest ok calls | DPM++(2M): fewest ok calls | solver's calibrated count | student (calls) | calibrated default | ok at seed 0 | ok on 24 samples (coverage, calibrated / DDIM 50) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for e in results["models"]:
        cal = e.get("calibration") or {}
        at = next((r for r in e["runs"] if (r["sampler"], r["steps"]) == (cal.get("sampler"), cal.get("steps"))), None)
        student = next((r for r in e["runs"] if r["sampler"] == "distilled"), None)
        solver = cal.get("solver") or ([cal.get("sampler", "-"), cal.get("steps", "")] if cal.get("sampler") != "distilled" else ["?", ""])
        lines.append(f"| {name_of(e['model'])} | {e['variety']:g} | {fewest_passing(e['runs'], 'ddim') or 'none'} | "
                     f"{fewest_passing(e['runs'], 'dpmpp2m') or 'none'} | {solver[0]} {solver[1]} | "
                     f"{'-' if student is None else str(student['steps']) + ' (' + str(student['calls']) + ')'} | "
                     f"{cal.get('sampler', '-')} {cal.get('steps', '')} | "
                     f"{'-' if at is None else 'yes' if at['ok'] else 'no'} | {check_cell(e.get('check'))} |")
    lines += ["", *CHOICE]
    for e in results["models"]:
        name = name_of(e["model"])
        plot(e, out / f"{name}.png")
        lines += ["", f"## {name}", "", f"`{e['model']}`, {e['clip_frames']} frames, variety {e['variety']:g}, "
                  f"smoothing {e['smoothing']:g}; measured with {e.get('machine', '?')}.", "", *table(e), "",
                  f"![{name}](steps/{name}.png)"]
    atomic_write_text(md, "\n".join(lines) + "\n")
    return md


def check_cell(c: dict | None) -> str:
    """"yes (0.861 / 0.870)" for a steps_eval.check record; "-" without one."""
    if not c:
        return "-"
    return f"{'yes' if c['ok'] else 'no'} ({c['calibrated']['coverage']:.3f} / {c['reference']['coverage']:.3f})"

