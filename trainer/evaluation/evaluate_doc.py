"""docs/evaluation.md from the evaluate command's results (trainer/evaluation/evaluate.py runs the jobs).

write_document(report, out, s) writes out/evaluation.md, out/evaluation/results.json and the
figures (trainer/evaluation/plots.py); every number in the document comes from the report.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..learn.config import TrainConfig
from .cache import RUN_FIELDS, Settings
from .evaluate import ABLATION, input_motion, sampler
from ..io_utils import atomic_write_json

METRICS_TEXT = """\
All metrics come from `trainer/motion/metrics.py` (`score(input, samples)`). Every motion is resampled to
30 fps, turned into FK joint and End Site positions and divided by the skeleton's rest size (the
diagonal of the rest pose's bounding box), so no number depends on the file's units or frame
rate. A *window* is a run of w frames moved on the ground so that its first frame's root is at
the origin facing forward; the distance of two windows (or poses) is the RMS joint distance in
rest sizes.

- **coverage** (cov, higher = more of the input reproduced; GANimator's `evaluate.py`): for each
  sample, the share of the input's 30-frame windows whose nearest 30-frame window in that sample
  is closer than 0.05 rest sizes; the mean over the samples. 1 means every sample shows every
  part of the input. **cov∪** is the same share with the nearest window taken over all samples
  together (a window counts when any sample reproduces it), the coverage of earlier tables.
- **global diversity** (gdiv, higher = less copying of long pieces): GANimator's patched nearest
  neighbour: the cheapest cut of each sample into segments of at least 30 frames, each matched
  to a contiguous piece of the input, as cost (pose distance) per frame; mean over samples.
  0 = the sample is the input re-cut into pieces of 1 s or longer.
- **local diversity** (ldiv): the mean, over every generated 15-frame window, of the distance to
  its nearest input 15-frame window. 0 = every half second is copied from the input.
- **jitter ratio** (jitter, 1 = as smooth as the input): mean norm of the second difference of
  the joint positions of the samples over that of the input.
- **skate ratio** (skate, 1 = feet as planted as the input's): foot sliding, the mean horizontal
  speed of the points that stand on the ground while they do, in the samples over the input.
  The points are those whose lowest height in the input comes within 0.08 rest sizes of the
  lowest point of all (as for the trainer's contact channels), and each counts as standing
  within 0.02 rest sizes of its own lowest height in the input.
- **reproduction score** (repro, SinMDM, higher = closer statistics): 1 - SiFID / SiFID_ref,
  clipped to [0, 1], where SiFID is the Fréchet distance between Gaussians fitted to the input's
  and a sample's 24-frame windows (the raw windows: there is no learned motion embedding for an
  arbitrary skeleton) and SiFID_ref = tr(covariance of the input's windows), the distance of a
  generator frozen at the input's mean window.
- **diversity score** (div, SinMDM): the harmonic mean of inter diversity (distance between
  different samples at the same times, over the input's own window-to-window distance) and
  1 - |intra diversity of a sample - intra diversity of the input| / that of the input, each
  clipped to [0, 1].
- **harmonic mean** (HM, SinMDM): 3 / (1 / repro + 2 / div), the thesis' single number for the
  reproduction / diversity trade-off.
"""

THESIS = {"reproduction_score": 89.3, "diversity_score": 1.07, "harmonic_mean": 2.11}


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"] + \
        ["| " + " | ".join(r) + " |" for r in body]


def _cells(row: dict) -> list[str]:
    from .scoring import COLUMNS, cell

    return [cell(row[k], fmt) for k, _, fmt in COLUMNS]


def _mean(rows: list[dict]) -> dict:
    from .scoring import COLUMNS

    return {k: float(np.mean([r[k] for r in rows if r[k] is not None and r[k] == r[k]] or [np.nan])) for k, _, _ in COLUMNS}


def _head() -> list[str]:
    from .scoring import COLUMNS

    return [title for _, title, _ in COLUMNS]


def _rows(results: list[dict], group: str, config: str | None = None, steps: int | None = None) -> list[tuple[dict, dict]]:
    """(result, score row) pairs of a group, optionally one config / step count."""
    out = []
    for r in results:
        j = r["job"]
        if j["group"] == group and (config is None or j["config"] == config) and (steps is None or j["steps"] == steps):
            out += [(r, row) for row in r["rows"]]
    return out


def _clip(r: dict) -> str:
    return Path(r["job"]["clip"]).stem


def _per_length_means(pairs: list[tuple[dict, dict]], name: str | None = None) -> dict[str, dict]:
    lengths: dict[str, list[dict]] = {}
    for _, row in pairs:
        if name is None or row["name"] == name:
            lengths.setdefault(row["length"], []).append(row)
    return {k: _mean(v) for k, v in lengths.items()}


def write_document(report: dict, out: Path, s: Settings) -> None:
    """out/evaluation.md, out/evaluation/results.json and out/evaluation/*.png from the results."""
    figs = out / "evaluation"
    figs.mkdir(parents=True, exist_ok=True)
    from .scoring import finite

    atomic_write_json(figs / "results.json", finite(report))
    res, st = report["results"], report["settings"]
    m = report["machine"]
    L = ["# Evaluation", "",
         f"Written by `{report['command']}` (started {report['started']}, {report['wall_minutes']} minutes "
         "wall time; results cached by an earlier run of the same settings are reused); every number below comes "
         "from it, and `evaluation/results.json` holds them all. "
         f"Each model is trained on one clip with {_config_words(st)} ({st['minutes']:g} minutes of training per "
         f"main model" + (f", {st['ablation_minutes']:g} minutes per ablation model" if st["ablation_minutes"] else "")
         + f"), then {st['n']} samples at {' and '.join(f'{f}x' for f in st['factors'])} the clip's length are "
         f"generated with {st['steps']} DDIM steps (seed {st['seed']}) and scored against the clip at the training "
         "frame rate (30 fps; faster clips are resampled down to it, as the trainer does).", "",
         "## Machine", "",
         f"{m['cores']} CPU cores ({m['cpu']}), " + (f"GPU {m['gpu']}" if m["gpu"] else "no GPU") +
         f"; Python {m['python']}, torch {m['torch']}, onnxruntime {m['onnxruntime']}; {m['platform']}. "
         f"{st['workers']} worker process(es) with {st['threads']} torch thread(s) each. Load average (1, 5, 15 min) at the start "
         f"{', '.join(str(x) for x in m['load_average'])}, at the end {', '.join(str(x) for x in m['load_average_end'])}. Training budgets are wall-clock, so on a "
         "shared or slower machine a model gets fewer steps in the same minutes: the step counts are in the tables.",
         "", "## Clips", "", _clips_text(st), "", "## Metrics", "", METRICS_TEXT]

    L += _peer_section(res, st, figs)
    from .variety_doc import variety_section

    L += variety_section(res, st)

    # main table
    main = _rows(res, "main")
    L += [f"## Default config, {st['minutes']:g} minutes per clip", ""]
    L += ["RF: the receptive field in frames (chosen from the clip's repetition, trainer/motion/repetition.py); "
          "drop: the drop path it trained with (automatic, from the clip's length in receptive fields, "
          "trainer/learn/model.py drop_path_for); "
          "sigma: the output smoothing in frames that sampling applied, calibrated by trainer/learn/calibrate.py after "
          "training (and again here for a cached model whose calibration had other settings); "
          "variety: the default variety sampling used, calibrated after the smoothing by "
          "trainer/learn/calibrate_variety.py (1 = from pure noise); loss drop: how much the training loss fell over "
          "the last quarter of the run (trainer/learn/convergence.py; 10 % or more and the training says the clip "
          "needed more steps).", ""]
    body = []
    for r, row in main:
        t = r["train"]
        drop = t.get("loss_drop")
        body.append([_clip(r), row["length"], str(row["frames"]), f"{t['steps']}", f"{t['final_loss']:.4f}",
                     "-" if drop is None else f"{drop:.0%}",
                     str(t.get("receptive_field", "")), f"{t.get('config', {}).get('drop_path', 0.0):g}", _smoothing(r),
                     _variety(row)] + _cells(row))
    for length, mean in _per_length_means(main).items():
        body.append(["**average**", length, "", "", "", "", "", "", "", ""] + _cells(mean))
    L += _table(["clip", "len", "frames", "train steps", "final loss", "loss drop", "RF", "drop", "sigma", "variety"] + _head(),
                body) + [""]

    # baselines
    base = _rows(res, "baselines")
    L += ["## Baselines", "",
          f"`copy`: the input itself, {st['n']} times (coverage 1, no diversity: the upper bound of reproduction). "
          "`recut`: the input cut into random 1-3 second segments pasted end to end with the root trajectory "
          "continued across each cut (a motion graph without blending). Scored exactly like the model.", ""]
    body = [[_clip(r), row["name"], row["length"], str(row["frames"])] + _cells(row) for r, row in base]
    for name in ("copy", "recut"):
        for length, mean in _per_length_means(base, name).items():
            body.append(["**average**", name, length, ""] + _cells(mean))
    L += _table(["clip", "what", "len", "frames"] + _head(), body) + [""]
    L += _verdict(main, base)

    # the thesis' numbers
    L += ["## Against the thesis' numbers", ""]
    one = _per_length_means(main).get("1x")
    if one:
        ours = ", ".join(f"{k.replace('_', ' ')} {one[k]:.3f}" for k in THESIS)
        L += [f"The thesis reports reproduction 89.3, diversity 1.07 and harmonic mean 2.11. Our averages at 1x are "
              f"{ours}. They disagree, and are not comparable number for number: ours are each normalised to "
              "[0, 1] by references taken from the input clip itself (rest-size units, raw joint-position windows), "
              "while the thesis' come from a learned HumanML3D motion embedding and fixed norms of its own, which "
              f"depend on its skeleton and units. Our formula, HM = 3 / (1 / repro + 2 / div), would turn 89.3 and "
              f"1.07 into {3 / (1 / THESIS['reproduction_score'] + 2 / THESIS['diversity_score']):.2f}, not 2.11, so the "
              "thesis' three numbers are on other scales or combined otherwise. Compare our rows with each other and "
              "with the baselines, not with the thesis.", ""]

    if st["ablation_minutes"]:
        L += _ablation_section(res, st)
    L += _figures(res, st, figs, s)
    if report["failures"]:
        L += ["## Not run or failed", ""] + [
            f"- {f['job']['group']} / {Path(f['job']['clip']).name} / {f['job']['config']}: {f['error']}"
            for f in report["failures"]] + [""]
    L += ["## Reproduce", "", "```", report["command"], "```", "",
          "Results are cached under the cache folder (`runs/evaluate/` by default) per clip and config; running "
          "the same command again rescores nothing and retrains nothing that is there, and resumes an "
          "interrupted training from its checkpoint. Changing `trainer/motion/metrics.py`, `trainer/evaluation/baselines.py` or "
          "`trainer/learn/smoothing.py` rescores (cheap), changing `trainer/learn/calibrate.py` recalibrates the models' "
          "smoothing and rescores them (cheap too); changing the clip, the config or the budget retrains that model.", ""]
    from ..io_utils import atomic_write_text

    atomic_write_text(out / "evaluation.md", "\n".join(L))


def _clips_text(st: dict) -> str:
    """Which clips were scored, and those of the corpus left out with the reason."""
    from .corpus import MIN_SECONDS

    text = f"{len(st['clips'])} clips: " + ", ".join(f"`{Path(c).name}`" for c in st["clips"]) + "."
    if st.get("left_out"):
        text += (f" Every clip of `../shared/bvh` that a user could train on (the trainer loads it, two joints or more, at "
                 f"least {MIN_SECONDS:g} s, a real frame rate, and it moves: `trainer/evaluation/corpus.py`); left out: " +
                 "; ".join(f"`{Path(p).name}` ({why})" for p, why in st["left_out"]) + ".")
    return text


def _takes_phrase(res: list[dict]) -> str:
    """", each sample the kept one of its 3 takes (...)" from the main models' calibration records; "" for one take."""
    records = [r.get("variety_calibration") or {} for r in res if r["job"]["group"] == "main"]
    takes = sorted({rec.get("takes", 1) for rec in records})
    if takes in ([], [1]):
        return ""
    novel = {rec.get("take_choice", "coverage") for rec in records} != {"coverage"}
    from ..learn.takes import NEAR

    how = (f"of the takes whose coverage of the clip is at least {NEAR:g} times the best take's, the one with the highest "
           "global diversity" if novel else "the take whose coverage of the clip is highest")
    return (f", each sample the kept one of {' or '.join(map(str, takes))} takes (manifest sampling.takes: {how}, "
            f"trainer/learn/takes.py; the variety was calibrated on the kept takes)")


def _peer_rows(res: list[dict]) -> dict[tuple[str, str], dict]:
    """{(clip, length): the peer's score row}."""
    return {(_clip(r), row["length"]): row for r, row in _rows(res, "peer")}


def _peer_section(res: list[dict], st: dict, figs: Path) -> list[str]:
    """Herd's main models against GenMM's outputs, clip by clip, with the goal and a figure per length."""
    from . import plots
    from .scoring import COVERAGE_CAP, MAX_JITTER, cell, goal_misses

    peer = _peer_rows(res)
    if not peer:
        return []
    L = ["## Herd against GenMM", "",
         f"GenMM (the peer, `../shared/peers/`: its default config, 5 seeds at 1x and 2x the clip's length) is scored "
         f"exactly like Herd's samples. The goal on each clip and length: coverage >= min({COVERAGE_CAP:g}, GenMM's), "
         f"global diversity >= GenMM's, jitter ratio <= {MAX_JITTER:g}. Herd: {st['minutes']:g} minutes of training with "
         f"the defaults, {st['n']} samples, {st['steps']} DDIM steps, at the variety the trainer calibrated for the "
         f"model (trainer/learn/calibrate_variety.py, from the model and its clip only){_takes_phrase(res)}.", ""]
    summary, body = [], []
    for length in [f"{f}x" for f in st["factors"]]:
        met, missed, pairs = [], [], []
        for r, row in _rows(res, "main"):
            g = peer.get((_clip(r), row["length"]))
            if row["length"] != length or g is None:
                continue
            misses = goal_misses(row, g)
            (missed if misses else met).append((_clip(r), misses))
            pairs.append((_clip(r), (row["global_diversity"], row["coverage"]), (g["global_diversity"], g["coverage"])))
            body.append([_clip(r), length, str(r["train"]["steps"]), _variety(row), f"{row['coverage']:.3f}", f"{g['coverage']:.3f}",
                         f"{row['global_diversity']:.4f}", f"{g['global_diversity']:.4f}", f"{row['jitter_ratio']:.2f}",
                         f"{g['jitter_ratio']:.2f}", cell(row['skate_ratio'], "{:.2f}"), cell(g['skate_ratio'], "{:.2f}"),
                         "met" if not misses else "; ".join(misses)])
        if not pairs:
            continue
        n = len(met) + len(missed)
        summary.append(f"- **{length}: {len(met)} of {n} clips meet the goal**" +
                       (f" ({', '.join(c for c, _ in met)})" if met else "") +
                       (f"; {len(missed)} miss it: " + "; ".join(f"{c} ({', '.join(m)})" for c, m in missed) if missed else "") + ".")
        name = f"against_genmm_{length}.png"
        plots.against_peer(pairs, figs / name, f"{length} the clip's length: Herd (dot) and GenMM (cross) per clip")
        summary.append(f"  ![Herd against GenMM at {length}](evaluation/{name})")
    L += summary + [""]
    L += _table(["clip", "len", "train steps", "variety", "cov", "GenMM cov", "gdiv", "GenMM gdiv", "jitter", "GenMM jitter",
                 "skate", "GenMM skate", "goal"], body) + [""]
    rows = [(r, row) for r, row in _rows(res, "peer")]
    L += ["GenMM's samples on every metric:", ""]
    body = [[_clip(r), row["length"], str(row["frames"])] + _cells(row) for r, row in rows]
    for length, mean in _per_length_means(rows).items():
        body.append(["**average**", length, ""] + _cells(mean))
    L += _table(["clip", "len", "frames"] + _head(), body) + [""]
    return L


def _variety(row: dict) -> str:
    """The variety a score row was sampled at ("1" for rows from before there was one)."""
    return f"{float(row.get('variety', 1.0)):g}"


def _smoothing(r: dict) -> str:
    """The sampling smoothing sigma of the result's model folder ("" when it is gone)."""
    import json

    p = Path(r.get("folder", "")) / "model" / "manifest.json"
    if not p.is_file():
        return ""
    return f"{json.loads(p.read_text()).get('sampling', {}).get('smoothing', 0):g}"


def _config_words(st: dict) -> str:
    """ "TrainConfig()" or the fields where the run's base config differs from it."""
    diff = {k: v for k, v in st["base_config"].items() if TrainConfig().to_json().get(k) != v and k not in RUN_FIELDS + ("minutes",)}
    return "`TrainConfig()` (the defaults)" if not diff else \
        "TrainConfig with " + ", ".join(f"`{k}={v}`" for k, v in diff.items())


def _verdict(main: list, base: list) -> list[str]:
    """Sentences comparing the model with the re-cut baseline, from the averages."""
    mm, rb = _per_length_means(main), _per_length_means(base, "recut")
    out = []
    for length in mm:
        if length in rb:
            a, b = mm[length], rb[length]
            out.append(f"At {length}, the model averages coverage {a['coverage']:.3f} and global diversity "
                       f"{a['global_diversity']:.4f} against the re-cut's {b['coverage']:.3f} and "
                       f"{b['global_diversity']:.4f}; harmonic mean {a['harmonic_mean']:.3f} against "
                       f"{b['harmonic_mean']:.3f}; jitter ratio {a['jitter_ratio']:.2f} against {b['jitter_ratio']:.2f}.")
    return (out + [""]) if out else []


def _ablation_section(res: list[dict], st: dict) -> list[str]:
    L = [f"## Ablation, {st['ablation_minutes']:g} minutes per model", "",
         "Every row changes one TrainConfig field of the default (the overrides column) and is trained for the "
         "same wall-clock budget on every clip, so a bigger network also gets fewer steps. Scores at 1x, averaged "
         "over the clips, then per clip.", ""]
    main_steps = [r["train"]["steps"] for r in res if r["job"]["group"] == "main"]
    abl_steps = [r["train"]["steps"] for r in res if r["job"]["group"] == "ablation" and r["job"]["config"] == "default"]
    if main_steps and abl_steps and st["ablation_minutes"] < st["minutes"]:
        L += [f"At {st['ablation_minutes']:g} minutes the default config made {np.mean(abl_steps):.0f} steps on average, "
              f"against {np.mean(main_steps):.0f} for the {st['minutes']:g}-minute main models: these models are far less "
              "trained than the main ones, so the ablation says which variant learns fastest in a short budget, not "
              "which is best once trained.", ""]
    body = []
    for name, what, over in st["ablation"]:
        pairs = [(r, row) for r, row in _rows(res, "ablation", name) if row["length"] == "1x"]
        if not pairs:
            continue
        steps = np.mean([r["train"]["steps"] for r, _ in pairs])
        rf = sorted({r["train"]["receptive_field"] for r, _ in pairs})
        params = sorted({r["train"]["parameters"] for r, _ in pairs})
        o = ", ".join(f"{k}={v}" for k, v in over.items()) or "-"
        body.append([name, o, "/".join(map(str, rf)), "/".join(f"{p:,}" for p in params), f"{steps:.0f}",
                     str(len(pairs))] + _cells(_mean([row for _, row in pairs])))
    L += _table(["config", "overrides", "RF", "params", "mean steps", "clips"] + _head(), body) + [""]
    clips = list(dict.fromkeys(_clip(r) for r, _ in _rows(res, "ablation")))
    body = []
    for name, _, _ in st["ablation"]:
        cells = {_clip(r): f"{row['coverage']:.3f} / {row['global_diversity']:.4f} / {row['harmonic_mean']:.3f}"
                 for r, row in _rows(res, "ablation", name) if row["length"] == "1x"}
        if cells:
            body.append([name] + [cells.get(c, "not run") for c in clips])
    L += ["Per clip, cov / gdiv / HM at 1x:", ""] + _table(["config"] + clips, body) + [""]

    L += ["### Sampling steps", "",
          f"The main models ({st['minutes']:g} minutes) sampled with DDIM over 50, then "
          f"{' and '.join(map(str, st['ablation_steps']))} steps (1000 = every step of the chain, eta 0), "
          "scored at 1x only (1000 steps are 20 times the network evaluations of 50); averages over the clips.", ""]
    body = []
    for k in [st["steps"]] + st["ablation_steps"]:
        pairs = [(r, row) for r, row in _rows(res, "main" if k == st["steps"] else "steps", steps=k) if row["length"] == "1x"]
        for length, mean in _per_length_means(pairs).items():
            body.append([str(k), length, str(len({_clip(r) for r, _ in pairs}))] + _cells(mean))
    L += _table(["steps", "len", "clips"] + _head(), body) + [""]

    L += ["### Receptive field against diversity", "",
          "The default and half / double receptive field rows of the ablation, per clip, at 1x (receptive field "
          "= depth x (kernel - 1) + 1 frames at 30 fps; the kernel is chosen per clip so that it comes nearest "
          "rf_scale x rf_fraction x the clip's length, rf_fraction from the clip's repetition, trainer/motion/repetition.py; 13 frames, kernel 3, is the shortest a "
          "depth-6 network has, so on a clip already at 13 the half row trains the default network again); figure "
          "`receptive_field.png`.", ""]
    body = []
    for r, row in sorted(_rf_pairs(res), key=lambda p: (_clip(p[0]), p[0]["train"]["receptive_field"])):
        body.append([_clip(r), r["job"]["config"], str(r["train"]["receptive_field"]),
                     f"{row['global_diversity']:.4f}", f"{row['local_diversity']:.4f}", f"{row['coverage']:.3f}"])
    L += _table(["clip", "config", "RF", "gdiv", "ldiv", "cov"], body) + [""]
    return L


def _rf_pairs(res: list[dict]) -> list[tuple[dict, dict]]:
    names = [n for n, what, _ in ABLATION if n == "default" or "receptive" in what]
    return [(r, row) for r, row in _rows(res, "ablation") if r["job"]["config"] in names and row["length"] == "1x"]


def _figures(res: list[dict], st: dict, figs: Path, s: Settings) -> list[str]:
    """Draw the PNGs; returns the document's figure section."""
    from . import plots

    L = ["## Figures", ""]
    pts = [("main " + r["job"]["config"], _clip(r), row["global_diversity"], row["coverage"])
           for r, row in _rows(res, "main") if row["length"] == "1x"]
    pts += [(row["name"], _clip(r), row["global_diversity"], row["coverage"])
            for r, row in _rows(res, "baselines") if row["length"] == "1x"]
    pts += [("ablation " + r["job"]["config"], _clip(r), row["global_diversity"], row["coverage"])
            for r, row in _rows(res, "ablation") if row["length"] == "1x"]
    if pts:
        plots.coverage_vs_diversity(pts, figs / "coverage_vs_diversity.png", "1x length; one colour per config, one marker per clip")
        L += ["Coverage against global diversity, per config and clip (1x):", "",
              "![coverage against global diversity](evaluation/coverage_vs_diversity.png)", ""]
    curves: dict[str, dict[str, list]] = {}
    for r in res:
        j = r["job"]
        if j["group"] in ("main", "ablation") and r.get("losses"):
            label = f"{j['group']} {j['config']} ({j['minutes']:g} min)"
            curves.setdefault(_clip(r), {})[label] = r["losses"]
    if curves:
        plots.loss_curves(curves, figs / "losses.png")
        L += ["Training loss (mean x0 MSE of every 10 steps, as logged by `evaluate` around `Trainer.step`) "
              "against step, both axes logarithmic; the losses of other feature representations are over other "
              "channels, so only the shapes compare across them:", "", "![loss curves](evaluation/losses.png)", ""]
    rf = _rf_pairs(res)
    if rf:
        series: dict[str, list] = {}
        for r, row in rf:
            series.setdefault(_clip(r), []).append((r["train"]["receptive_field"], row["global_diversity"], row["coverage"]))
        plots.receptive_field(series, figs / "receptive_field.png")
        L += ["Receptive field against global diversity and coverage (ablation budget, 1x):", "",
              "![receptive field against diversity](evaluation/receptive_field.png)", ""]
    main = [r for r in res if r["job"]["group"] == "main"]
    if main:
        r = main[-1]
        motion = input_motion(r["job"]["clip"], TrainConfig.from_json(r["job"]["base"]).fps)
        gen = sampler(Path(r["folder"]) / "model", st["steps"], st["seed"], s.threads, False)
        samples = gen(2, motion.num_frames)
        plots.filmstrip([("input", motion)] + [(f"sample {b}", m) for b, m in enumerate(samples)],
                        figs / "filmstrip.png", title=f"{Path(r['job']['clip']).name}: root-centred, heading removed")
        L += [f"Poses of the input `{Path(r['job']['clip']).name}` and of samples 0 and 1 of its main model "
              f"({st['steps']} steps, seed {st['seed']}), 8 evenly spaced frames each, drawn from FK positions "
              "with the root moved to the origin and turned to face forward, seen across the horizontal axis along "
              "which the input's poses spread most:", "",
              "![filmstrip](evaluation/filmstrip.png)", ""]
    return L
