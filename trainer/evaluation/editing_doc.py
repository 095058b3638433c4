"""docs/editing.md and docs/editing/*.png from the numbers trainer/evaluation/editing_eval.py measured."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import _figure, _save, filmstrip

GOAL_FIDELITY, GOAL_JITTER, GOAL_PATH = 1e-3, 1.2, 0.05


def _f(v, fmt=".3g") -> str:
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)


LIMITS = [
    "## What limits the joins", "",
    "Before the join blend (measured once by hand, a one-off script, not kept; 2026-12-16, same machine, seed 0, 50 "
    "DDIM steps at variety 0.95 unless said, on the kick's in-between, 3 samples, frame-to-frame change at the first "
    "join against the clip's 95th percentile of 0.029): the network's own output already steps at the join (0.144, "
    "0.003 and 0.020 before smoothing), so the seam is not made by the output smoothing or by putting the fixed values "
    "back after it (0.135 / 0.006 / 0.031 at sigma 1.5, 0.096 / 0.015 / 0.059 at sigma 5). It is not the sampler's "
    "step count (DDIM with 200 steps: 0.146 / 0.003 / 0.021), nor the SDEdit start (the \"variety 1\" rows join "
    "about as often), nor the choice not to re-noise the fixed part of x_t (RePaint's known update: 0.148 / 0.003 / "
    "0.019). Full ancestral sampling (1000 calls) joined better on one sample in three (0.031 / 0.146 / 0.064). "
    "RePaint's resampling costs network calls the issue does not allow an edit, so the seam is removed after "
    "sampling instead, by the join blend (inertialization, shared/DIFFUSION.md \"Joins\").", "",
    "What the blend does not reach: (1) the joins still above the 95th percentile are all at keyframes: the step out "
    "of a one-frame run is its generated neighbours' central step, and next to a pinned pose the network's own "
    "frames move fast (it rushes toward the pose), so that step is large. (2) Jitter: the blend lands the join's first "
    "generated frame on the kept run's continuation (position), but the generated frames after it keep their own "
    "velocity, so where the network's seam spans two frames the step after the join stays as large as it was (the "
    "\"next step\" column of the table above hardly moves with w), and on the walk (08_01_trimmed) the generated "
    "frames change velocity sharply over the first 4 frames after the join (accelerations of about 6, 3, 2.6 and "
    "1.7 x the clip's mean on the in-between, by a one-off profile of the same samples). A blend that also matches the velocity (Bollo's quintic with the offset's initial velocity) was tried "
    "by the same one-off script: it lowers the walk's in-between ratio to 1.58 at w = 13 and 1.29 at w = 26, but the "
    "velocity term overshoots over long widths (crab, w = 85: extension 1.48 and keyframes 2.04 against 0.99 and 1.19 "
    "with the position blend); a velocity term that fades over only a few frames instead (the offset plus "
    "v0 (j - 1) ease((j - 1) / 4), same script, same samples) brings the next step within p95 more often (walk "
    "in-between 6 -> 10 of 10, chicken extension 6 -> 10 of 10) but raises the jitter (walk in-between 1.70 -> 1.85, "
    "chicken in-between 1.19 -> 1.25), so the position blend is the rule. Since then the blend also runs inside the sampler (\"The blend inside the sampler\" above), which is what brings the next step within p95. (3) Body parts and paths fix channels on every "
    "frame: they have no join in time and the blend does not change them (for body parts see \"Body parts start from "
    "their source\"). (4) The chicken's keyframes, the one edit that missed at seed 0 while the start's context reached only W frames from each piece (\"Kept pieces start from their context\" below has what fixed it): where its accelerations were "
    "is measured by a one-off script (2026-12-21, this machine, the same request, model and samples as this page, "
    "seeds 0 / 1; mean joint acceleration per frame over the clip's mean, by distance to the nearest keyframe; the "
    "keyframes are at output 50, 100, 150, W = 12): 1-3 frames away 1.38 / 1.34 against 0.93 / 0.85 for the "
    "unconditioned samples, 4-12 frames 1.26 / 1.18 against 0.88 / 1.21, 13-25 frames (halfway between two "
    "keyframes, beyond the blend) 1.38 / 1.70 against 1.02 / 1.05, and before the first and after the last "
    "keyframe 1.02 / 1.42 against 1.02 / 1.41. The extra motion is between the pinned poses, not at the joins: the "
    "three poses come from 3/4, 1/4 and 1/2 of the clip and 50 frames apart, and the network moves faster than the "
    "clip to go from one to the next; a blend at the joins cannot remove that. What those frames started from was "
    "the clip window at the sample's own offset, between two guided stretches of W frames: the start went from the "
    "first pose's continuation to another moment of the clip and on to the second pose's lead-in, two steps in 26 "
    "frames, and the network, with a receptive field of 13 frames, hurried through both.", ""]

LOOP_SEEDS = [
    "The same with this page's command at `--seed 1` and `--seed 2` (2026-12-21, this machine, the five models with "
    "joins; the in-betweens, extensions and keyframes), after sampling only / also inside: seed 1: 15 / 18 of 20 "
    "edits within the jitter goal, 288 / 295 of 300 joins and 273 / 293 of 300 next steps within p95 (worst jitter "
    "ratio 1.34 / 1.26); seed 2: 16 / 20 of 20, 288 / 294 of 300, 277 / 295 of 300 (worst 1.23 / 1.19). Before the "
    "starts had their context (\"Kept pieces start from their context\" below; 2026-12-20): seed 1: 14 / 17 of 20, "
    "283 / 290 of 300, 228 / 287 of 300 (worst 1.47 / 1.27); seed 2: 16 / 18 of 20, 289 / 295 of 300, 232 / 287 of "
    "300 (worst 1.40 / 1.23); over those three seeds the blend inside turned six misses into passes and one pass into a miss: the chicken's keyframes at "
    "seed 0 (1.14 -> 1.28; at seeds 1 and 2 1.20 -> 1.27 and 1.11 -> 1.18): next to a pinned single pose the blend "
    "takes the pose's velocity from its generated neighbours, which are still noisy while the sampler is far from "
    "its end. The next step after a join, which the blend after sampling could not reach (\"What limits the joins\" "
    "(2)), is within p95 on 287-290 of 300 instead of 228-232.", "",
    "Tried for that miss (2026-12-21, this machine, this page's command on the five models with joins, one-off "
    "changes of trainer/learn/inpaint_joins.py, not kept; numbers with the blend inside, against the rule's at the "
    "same seed, both before the starts had their context): (a) one-frame runs not blended inside the sampler (only after it): at seeds 0 / 1 19 / 16 of 20 "
    "edits within the jitter goal (the rule: 18 / 17), the chicken's keyframes 1.14 / 1.20 (1.28 / 1.27) but "
    "08_01_trimmed's 1.20 / 1.25 (1.10 / 1.09) and the crab's 1.18 / 1.16 (1.12 / 1.04), next steps within p95 "
    "265 / 260 of 300 (290 / 287): the miss moves to another clip and the keyframes' next steps are lost. (b) the "
    "step through a keyframe taken from its source (the source's central step at the pinned frame) instead of its "
    "generated neighbours, inside and after: at seeds 0 / 1 / 2 18 / 17 / 17 of 20 (18 / 17 / 18), the chicken's "
    "keyframes 1.32 / 1.32 / 1.20 (1.28 / 1.27 / 1.18), joins within p95 290 / 290 / 290 of 300 (295 / 290 / 295): "
    "the pose's own velocity is not what the network's frames around it move with, so the offsets grow. Neither is "
    "the rule.", ""]

CONTEXT = [
    "## Kept pieces start from their context", "",
    "An SDEdit start used to put each kept piece into the clip window at the sample's own random offset: around "
    "every in-between piece and keyframe the start stepped from the window to the piece (blended on the window's "
    "side only over the piece's own joins). Now every kept piece guides the start with the source frames its own "
    "timing puts around it (shared/DIFFUSION.md \"Start\", `context_guide`): every output frame no piece maps "
    "takes the nearest piece's continuation, as far as the source has frames, so between two pieces the start goes "
    "from the first one's continuation to the second one's lead-in halfway, and only frames beyond the source's "
    "ends (an extension's) start from the clip window, blended where they meet the guided stretch (`start_mask`). "
    "Sampling is unchanged (no extra network call).", "",
    "It came in two steps, each measured with this page's command on the five models with joins (this machine, "
    "seeds 0 / 1 / 2, 5 samples, the blend inside the sampler; the rows' commits are main's before and after each "
    "step; the 2 W row is a one-off run of the same command with the width doubled, not kept). Edits: the 20 "
    "in-betweens, extensions and keyframes (with the in-between from pure noise) within the jitter goal; joins and "
    "next steps within the clip's p95, of 300; worst: the largest jitter ratio over those edits.", "",
    "| the start's context | edits within the goal | joins within p95 | next steps within p95 | worst jitter ratio | the chicken's keyframes |",
    "|---|---|---|---|---|---|",
    "| none (commit 6035178, 2026-12-21) | 18 / 17 / 18 | 295 / 290 / 295 | 290 / 287 / 287 | 1.28 / 1.27 / 1.23 | 1.28 / 1.27 / 1.18 |",
    "| W = join_width frames from each piece (commit df0154d) | 19 / 18 / 20 | 294 / 295 / 294 | 294 / 293 / 295 | 1.29 / 1.26 / 1.19 | 1.29 / 1.26 / 1.14 |",
    "| 2 W frames (one-off) | 19 / 19 / 19 | 294 / 295 / 294 | 294 / 294 / 295 | 1.22 / 1.20 / 1.26 | 1.11 / 1.09 / 0.96 |",
    "| every frame the source has (the rule) | **20 / 19 / 20** | 294 / 295 / 294 | 294 / 294 / 295 | 1.15 / 1.20 / 1.19 | 1.00 / 0.91 / 0.93 |",
    "",
    "At W the chicken's keyframes missed at seeds 0 and 1 (\"What limits the joins\" (4)); at 2 W the guided "
    "stretches of its keyframes meet (its gaps are 49 frames) but its first and last 25 frames still start from "
    "the window, and the misses move to the kick's keyframes (1.22, seed 0) and the chicken's in-between (1.26, "
    "seed 2). With the whole gap guided no edit from an SDEdit start misses at any of the three seeds; the one miss "
    "left is the kick's in-between from pure noise at seed 1 (1.2003: no start to guide). The same keyframes at "
    "other varieties (a one-off script, the same request and model, seeds 0 / 1 / 2, generated frames' jitter over "
    "unconditioned samples' at the same variety): at variety 0.5 1.39 / 1.46 / 1.28 at W against 1.01 / 1.00 / 0.98 "
    "with the whole gap, at 0.8 1.39 / 1.44 / 1.26 against 0.97 / 0.97 / 0.95; at the model's 0.95 more steps did "
    "not help at W (DDIM 50 steps 1.25 / 1.21 / 1.16, DPM-Solver++ 30 steps 1.26 / 1.22 / 1.15, against 15 steps' "
    "1.29 / 1.26 / 1.14).", "",
    "The price is in the in-betweens: their two pieces keep the clip's own timing (the first and last second at "
    "their own times), so the whole gap now starts from the clip's own middle, and at the default variety the "
    "generated middle stays nearer it. In-between coverage / global diversity at seed 0, W -> the rule "
    "(unconditioned samples of the same length in brackets): Crab-dance-long 0.53 / 0.0163 -> 0.82 / 0.0112 (0.88 / "
    "0.0125), Chicken_IdlePecking 0.64 / 0.0139 -> 0.99 / 0.0075 (0.87 / 0.0152), 08_01_trimmed 0.69 / 0.0136 -> "
    "0.94 / 0.0083 (0.64 / 0.0462), dataset-1_kick_normal_001 0.97 / 0.0203 -> 0.98 / 0.0174 (0.98 / 0.0220), "
    "spider 0.86 / 0.0113 -> 0.93 / 0.0100 (0.91 / 0.0131); at seeds 1 and 2 the global diversity is lower on 9 of the 10 in-betweens too (the spider's at seed 2 is 0.0102 -> 0.0103). A user who wants a middle "
    "further from the source raises the variety (at 1 the start is pure noise: the \"variety 1\" rows). Body parts "
    "are unchanged (a piece of the whole clip has no source frames around it), and so are paths and extensions "
    "(the source has no frames before or after itself).", ""]

BODY_PARTS = [
    "## Body parts start from their source", "",
    "An SDEdit start (variety below 1) used to begin every generated value from the clip at the sample's own random "
    "offset, so a body part kept from the source on every frame sat beside a body started from another moment of the "
    "clip: the network, seeing a limb and a body out of step, made the rest move more than an unconditioned sample "
    "does, and the kept limb, carried by that body, swung with it. Now every kept piece also guides the start on all "
    "channels of the frames it maps (shared/DIFFUSION.md \"Start\", `keep_guide`; a combination of two motions' parts "
    "starts its meeting joints from the values it holds there, `own_guide`), so the rest starts in step with the part. "
    "Measured with this page's command on the same models, seed 0, 5 samples (2026-12-20, this machine; before: the "
    "same command at commit ea86dd1), body part edits, coverage / global diversity / jitter ratio before -> after: "
    "the kick (Shoulder_L) 0.45 / 0.053 / 1.26 -> 1.00 / 0.013 / 0.86, the chicken (Bip01_R_Thigh) 0.40 / 0.044 / 1.50 "
    "-> 0.98 / 0.010 / 1.15, the crab 0.26 / 0.051 / 1.16 -> 0.91 / 0.011 / 1.06, 08_01_trimmed (rCollar) 0.18 / 0.067 "
    "/ 0.86 -> 1.00 / 0.008 / 0.74, the spider 0.82 / 0.020 / 1.02 -> 0.95 / 0.009 / 0.93; the other edits are "
    "unchanged (their kept frames fix every channel, so the guide adds nothing there). The price: at the model's default variety the regenerated rest now stays near the source (global "
    "diversity below the unconditioned samples', which start from other moments of the clip); a user who wants a "
    "more different body raises the variety. That is where the harmonization itself still falls short: at variety "
    "1 (pure noise, no start to guide) the same body parts' jitter ratios are 1.79 (kick), 1.56 (chicken), 1.27 (crab), "
    "0.98 (08_01_trimmed) and 0.92 (spider), and at variety 0.99 2.02, 1.43, 1.11, 0.86 and 0.91 (a one-off run of this "
    "page's body part edits at those varieties, same models and seed, not kept): a limb held to the clip's timing "
    "beside a body generated from noise moves the body more than unconditioned samples do.", ""]

TURNING = [
    "## Turning", "",
    "A path is a polyline: the half circle above is 64 of the circle's 128 chords, and a path clicked on the ground has "
    "corners. The root's heading used to be each chord's direction, so it stood still along a chord and jumped by "
    "2 pi / 128 at its end (every 1.4 frames on normal.bvh, 3 on the chicken, 12 on the zombie): a body whose heading "
    "turns in one frame swings every joint at once, and the jitter ratio of the half circles was 1.22 (walk-cycle), "
    "1.24 (zombie), 1.30 (normal) and 2.27 (chicken) against 0.96-1.03 for the same clips' straight lines. Now the "
    "heading is the chords' direction smoothed over a Gaussian of TURN_SECONDS (shared/DIFFUSION.md \"Path\"); the "
    "root's positions stay on the polyline, only the direction the body faces turns through the corner. Measured "
    "with this page's command on the four models with a path edit (2026-12-20, this machine, seed 0, 5 samples; a "
    "one-off run with the sigma as a parameter, not kept), half-circle jitter ratio at TURN_SECONDS = 0 (the old rule) / "
    "0.15 (the default) / 0.3: walk-cycle 1.22 / 1.15 / 1.14, zombie 1.24 / 0.975 / 0.974, normal 1.30 / 1.19 / 1.18, "
    "Chicken_IdlePecking 2.27 / 1.00 / 1.00; the straight lines the same at all three (no corner to turn); skate after "
    "locking on the half circles 2.03 / 1.99 / 1.97 (walk-cycle), 1.81 / 1.81 / 1.81 (zombie), 1.98 / 1.97 / 1.93 "
    "(normal), 4.56 / 4.47 / 4.45 (chicken). Any sigma that spans more than a chord removes the spikes; 0.15 s is the "
    "smaller of the two measured (a drawn corner is turned over about 0.3 s either side), so a path's sharp turns stay "
    "sharp.", ""]


def _unblended(e: dict) -> dict:
    """The widths row of w = 0: the same samples without the join blend."""
    return next(w for w in e["widths"] if w["width"] == 0)


def _measured(m: dict, plain_jitter: float, p95: float) -> tuple[float, int, int, int, int]:
    """One measurement of an edit with joins (its joins, next steps and generated jitter, as sampled or
    re-blended): (jitter ratio over the unconditioned samples', joins within p95, joins, next steps
    within p95, next steps)."""
    j, x = np.array(m["joins"]), np.array(m["next_steps"])
    return m["jitter_generated"] / plain_jitter, int((j <= p95).sum()), len(j), int((x <= p95).sum()), len(x)


def width_table(results: list[dict]) -> list[str]:
    """Joins within p95 and jitter ratios of the edits with joins, the same samples blended at each width."""
    L = ["## Join blend width", "",
         "The same samples (the rows above) with the joins blended at other widths w, from the network's receptive "
         "field rf (manifest model.receptive_field; 0: not blended after sampling; the blend inside the sampler "
         "is at the rule's width in every row). The rule is "
         "w = rf - 1 (shared/DIFFUSION.md \"Joins\"). Joins: within the clip's 95th percentile, over the "
         "in-betweens, extension and keyframes; jitter: generated frames' jitter over the unconditioned samples' "
         f"(goal at most {GOAL_JITTER:g}), per edit.", "",
         "Next step: the step right after each join on its generated side (frames k + 1 to k + 2 after a kept run "
         "ends at k), within the same percentile.", "",
         "| clip | rf | w | w (frames) | joins within p95 | median join / p95 | next step within p95 | in-between | in-between, variety 1 | extension | keyframes |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        eds = [e for e in r["edits"] if e.get("widths")]
        if not eds:
            continue
        for i, w in enumerate(eds[0]["widths"]):
            joins = np.concatenate([np.array(e["widths"][i]["joins"]) for e in eds])
            nxt = np.concatenate([np.array(e["widths"][i]["next_steps"]) for e in eds])
            jit = {e["name"]: e["widths"][i]["jitter_generated"] / e["plain_jitter"] for e in eds}
            cells = [_f(jit.get(k)) if jit.get(k) is None or jit[k] <= GOAL_JITTER else f"**{jit[k]:.3g}**"
                     for k in ("in-between", "in-between, variety 1", "extension", "keyframes")]
            L.append(f"| {r['clip']} | {r['receptive_field']} | {w['rule']} | {w['width']} | "
                     f"{int((joins <= r['p95_change']).sum())} of {len(joins)} | {np.median(joins) / r['p95_change']:.2f} | "
                     f"{int((nxt <= r['p95_change']).sum())} of {len(nxt)} | "
                     + " | ".join(cells) + " |")
    totals = []
    for i in range(len(next(e for r in results for e in r["edits"] if e.get("widths"))["widths"])):
        ok = n = met = cnt = nok = nn = 0
        for r in results:
            for e in r["edits"]:
                if e.get("widths"):
                    jit, j_ok, j_n, x_ok, x_n = _measured(e["widths"][i], e["plain_jitter"], r["p95_change"])
                    ok, n, nok, nn = ok + j_ok, n + j_n, nok + x_ok, nn + x_n
                    met, cnt = met + (jit <= GOAL_JITTER), cnt + 1
                    rule = e["widths"][i]["rule"]
        totals.append(f"{rule}: {ok} of {n} joins and {nok} of {nn} next steps within p95, {met} of {cnt} edits "
                      "within the jitter goal")
    return L + ["", "In all: " + "; ".join(totals) + ".", ""]


def loop_table(results: list[dict]) -> list[str]:
    """The edits with joins sampled with and without the blend inside the sampler."""
    L = ["## The blend inside the sampler", "",
         "Every x0 the sampler steps with has its joins blended (shared/DIFFUSION.md \"The rule\"), so the next "
         "network call sees a motion that continues the kept runs; before, the joins were blended only after "
         "sampling, and the network refined a motion with a seam in it. The same requests, seeds and models, sampled "
         "both ways (both blended after sampling, at the rule's width); jitter: generated frames over the "
         f"unconditioned samples' (goal at most {GOAL_JITTER:g}); joins and next steps: within the clip's 95th "
         "percentile, as above.", "",
         "| clip | edit | jitter, after sampling only | jitter, also inside | joins, after only | joins, also inside | next steps, after only | next steps, also inside |",
         "|---|---|---|---|---|---|---|---|"]
    tot = np.zeros(6, dtype=int)
    n = joins = nexts = 0
    for r in results:
        p = r["p95_change"]
        for e in r["edits"]:
            off = e.get("no_loop_blend")
            if not off:
                continue
            a, ja_ok, ja_n, na_ok, na_n = _measured(off, e["plain_jitter"], p)
            b, jb_ok, jb_n, nb_ok, nb_n = _measured(e, e["plain_jitter"], p)
            tot += np.array([a <= GOAL_JITTER, b <= GOAL_JITTER, ja_ok, jb_ok, na_ok, nb_ok], dtype=int)
            n += 1
            joins, nexts = joins + jb_n, nexts + nb_n
            cell = lambda x: f"{x:.3g}" if x <= GOAL_JITTER else f"**{x:.3g}**"  # noqa: E731
            L.append(f"| {r['clip']} | {e['name']} | {cell(a)} | {cell(b)} | {ja_ok} of {ja_n} | {jb_ok} of {jb_n} | "
                     f"{na_ok} of {na_n} | {nb_ok} of {nb_n} |")
    L += ["", f"In all, after sampling only / also inside: {tot[0]} / {tot[1]} of {n} edits within the jitter goal, "
          f"{tot[2]} / {tot[3]} of {joins} joins and {tot[4]} / {tot[5]} of {nexts} next steps within p95.", "",
          *LOOP_SEEDS]
    return L


def _travel_share(r: dict) -> float:
    covered = r["speed"] * (r["frames"] - 1) / r["fps"]
    return r["net_travel"] / covered if covered > 0 else 0.0


def summary(results: list[dict]) -> list[str]:
    """The goals of issue 18, counted over every edit and model."""
    rows = [(r, e) for r in results for e in r["edits"]]
    fid = [max(e["pose_error"], e.get("path_error", 0.0)) for _, e in rows if "pose_error" in e]
    joins = [(np.array(e["joins"]) <= r["p95_change"], np.array(e["naive_joins"]) <= r["p95_change"])
             for r, e in rows if e.get("joins")]
    j_ok, n_ok = sum(int(a.sum()) for a, _ in joins), sum(int(b.sum()) for _, b in joins)
    b_ok = sum(int((np.array(_unblended(e)["joins"]) <= r["p95_change"]).sum()) for r, e in rows if e.get("joins"))
    nb_ok = sum(int((np.array(e["naive_blend_joins"]) <= r["p95_change"]).sum()) for r, e in rows if e.get("joins"))
    j_all = sum(len(a) for a, _ in joins)
    kinds: dict[str, list[int]] = {}
    for r, e in rows:
        if e.get("joins"):
            k = kinds.setdefault(e["name"].split(",")[0], [0, 0])
            k[0], k[1] = k[0] + int((np.array(e["joins"]) <= r["p95_change"]).sum()), k[1] + len(e["joins"])
    per_kind = "; ".join(f"{k}: {a} of {b}" for k, (a, b) in kinds.items())
    jit = [e["jitter_generated"] / e["plain_jitter"] for _, e in rows if e.get("jitter_generated") is not None]
    misses = [f"{r['clip']} {e['name']}" for r, e in rows if e.get("jitter_generated") is not None
              and e["jitter_generated"] / e["plain_jitter"] > GOAL_JITTER]
    before = [_unblended(e)["jitter_generated"] / e["plain_jitter"] for _, e in rows if e.get("widths")]
    after = [e["jitter_generated"] / e["plain_jitter"] for _, e in rows if e.get("widths")]
    paths = [e["path_distance"] for _, e in rows if "path_distance" in e]
    calls = all(e["calls"] == e["plain_calls"] for _, e in rows)
    walkers = [f"{r['clip']} {e['name'].replace('path ', '')} {e['skate_locked']:.2f} (unconditioned "
               f"{e['plain_skate_locked']:.2f})" for r, e in rows if "skate_locked" in e and _travel_share(r) > 0.5]
    stayers = [f"{r['clip']} {e['name'].replace('path ', '')} {e['skate_locked']:.2f} (unconditioned "
               f"{e['plain_skate_locked']:.2f})" for r, e in rows if "skate_locked" in e and _travel_share(r) <= 0.5]
    return ["## Summary", "",
            f"- **Fidelity**: {sum(f <= GOAL_FIDELITY for f in fid)} of {len(fid)} edits keep every kept frame or joint "
            f"within {GOAL_FIDELITY:g} rest sizes (largest error {max(fid):.1e}: the kept values come back exactly, the "
            "rest is float64 rounding of FK).",
            f"- **Joins**: {j_ok} of {j_all} joins ({j_ok / max(j_all, 1):.0%}) are within the clip's own 95th percentile of "
            f"frame-to-frame change; naive cut-and-paste: {n_ok} of {j_all} ({n_ok / max(j_all, 1):.0%}). By edit: "
            f"{per_kind}. Without the blend after sampling (the same samples, w = 0): {b_ok} of {j_all} ({b_ok / max(j_all, 1):.0%}); "
            f"naive cut-and-paste with the same blend: {nb_ok} of {j_all}. The blend lands each join's first generated "
            "frame on the kept run's own continuation (\"Join blend width\", below).",
            f"- **The generated part**: {sum(j <= GOAL_JITTER for j in jit)} of {len(jit)} edits keep the jitter of their "
            f"generated frames within {GOAL_JITTER:g} x that of unconditioned samples (worst {max(jit):.2f}); misses: "
            f"{', '.join(misses) or 'none'}. On the edits with joins (in-between, extension, keyframes): "
            f"{sum(j <= GOAL_JITTER for j in after)} of {len(after)} with the blend, {sum(j <= GOAL_JITTER for j in before)} "
            "without the blend after sampling (\"The blend inside the sampler\" below: without the blend inside, "
            f"{sum(e['no_loop_blend']['jitter_generated'] / e['plain_jitter'] <= GOAL_JITTER for _, e in rows if e.get('no_loop_blend'))}); "
            "body parts and paths have no join in time, the blend leaves them as they were.",
            f"- **Path following**: the root is on the asked path by construction (largest mean distance "
            f"{max(paths):.1e} of the path's length); whether the body walks it is the skate ratio. After foot "
            f"locking, on the clips that walk one way (travel share above 0.5): {'; '.join(walkers)}. On clips "
            f"that do not travel one way, a path makes them walk where the clip does not: {'; '.join(stayers)}; "
            "where the clip's root does not walk at all (the chicken: its walk share, the same measure in the body's own "
            "frame, is 0.002; the zombie, which turns as it walks, has 0.86), the command line and the page's Edit info "
            "say that its body is carried along the path and its feet slide (shared/DIFFUSION.md \"Path\", `path_note`).",
            f"- **Network calls**: {'every edit costs exactly' if calls else 'NOT every edit costs'} the calls of an "
            "unconditioned variation of its length.", ""]


def render(setup: dict, results: list[dict]) -> str:
    given = f" --models {' '.join(setup['models'])}" if setup.get("models") else ""
    L = ["# Directed generation: what inpainting keeps, how it joins, how natural the rest is",
         "",
         f"Written by `nice -n 10 python -m trainer.evaluation.editing_eval{given}` (trainer/evaluation/editing_eval.py; "
         "the rule is shared/DIFFUSION.md \"Conditioning by inpainting\"). "
         f"Measured on {setup['machine']}, onnxruntime CPU with {setup['threads']} thread(s), load about "
         f"{setup['load']:.1f} at the end, {setup['n']} samples per edit, seed {setup['seed']}, "
         f"{setup['seconds']} s in all. Each model samples as `trainer sample` does (its calibrated sampler, "
         "steps, variety and smoothing; foot locking with the fixed values restored after it), and each edit "
         "is built by the command's own code (trainer/learn/edit_request.py). Positions are FK positions of "
         "joints and End Sites in rest sizes.",
         "",
         "Edits: **in-between** (the clip's first and last second kept where they are, the middle generated), "
         "**extension** (the whole clip kept, up to 3 s generated before and after), **keyframes** (three "
         "single source frames, 3/4, 1/4 and 1/2 of the clip, pinned at 1/4, 1/2 and 3/4 of the output), "
         "**body part** (one limb's subtree kept from the clip on every frame, the rest generated), **path** "
         "(the root on a straight line and on a half circle at the clip's own speed).",
         "",
         *summary(results),
         "## Models",
         "",
         "Travel share: the root's net travel over the clip against the ground it covers (mean speed x "
         "duration); about 1 for a clip that walks one way, near 0 for one that stays or comes back.", "",
         "| clip | frames | fps | sampler | steps | variety | smoothing | root speed (units/s) | net travel (units) | travel share |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        L.append(f"| {r['clip']} | {r['frames']} | {r['fps']:g} | {r['sampler']} | {r['steps']} | {r['variety']:g} | "
                 f"{r['smoothing']:g} | {_f(r['speed'])} | {_f(r['net_travel'])} | "
                 f"{_f(_travel_share(r) if r['speed'] > 0 else None, '.2f')} |")
    L += ["", "## Fidelity", "",
          f"Largest error over every sample and every kept frame (goal: at most {GOAL_FIDELITY:g} rest sizes). "
          "Pose: joints about the root with the heading removed; root path: the piece's root positions from its "
          "first frame after aligning that frame's ground position and heading with the source's (the documented "
          "realignment). Body part: the subtree's points about its top joint in its parent's frame. Measured on "
          "the motions as written (after foot locking and the restore).", "",
          "| clip | edit | pose error | root path error | meets |", "|---|---|---|---|---|"]
    met = total = 0
    for r in results:
        for e in r["edits"]:
            if "pose_error" not in e:
                continue
            errs = [e["pose_error"], e.get("path_error", 0.0)]
            ok = max(errs) <= GOAL_FIDELITY
            met, total = met + ok, total + 1
            L.append(f"| {r['clip']} | {e['name']} | {_f(e['pose_error'], '.2e')} | {_f(e.get('path_error'), '.2e')} | "
                     f"{'yes' if ok else '**no**'} |")
    L += ["", f"{met} of {total} edits meet the fidelity goal.", "", "## Joins", "",
          "Frame-to-frame change of joint positions (mean over points of |p(t+1) - p(t)|, rest sizes) at each "
          "step between a kept and a generated frame, against the clip's own 95th percentile of that change; "
          "naive cut-and-paste: the same pieces pasted into the unconditioned samples of the same seed. As "
          "generated (before foot locking), with the joins blended (shared/DIFFUSION.md \"Joins\"); not blended: the "
          "same samples without the blend after sampling (the blend inside the sampler stays); naive + blend: the pasted motion with the same blend.", "",
          "| clip | edit | clip p95 | joins within p95 | median join | not blended within p95 | not blended median | naive within p95 | naive median | naive + blend within p95 |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    jm = jt = nm = 0
    for r in results:
        for e in r["edits"]:
            if "joins" not in e or not e["joins"]:
                continue
            j, nv, p = np.array(e["joins"]), np.array(e["naive_joins"]), r["p95_change"]
            jm, jt, nm = jm + int((j <= p).sum()), jt + len(j), nm + int((nv <= p).sum())
            u, nb = np.array(_unblended(e)["joins"]), np.array(e["naive_blend_joins"])
            L.append(f"| {r['clip']} | {e['name']} | {p:.3g} | {(j <= p).sum()} of {len(j)} | {np.median(j):.3g} | "
                     f"{(u <= p).sum()} of {len(u)} | {np.median(u):.3g} | "
                     f"{(nv <= p).sum()} of {len(nv)} | {np.median(nv):.3g} | {(nb <= p).sum()} of {len(nb)} |")
    L += ["", f"In all, {jm} of {jt} joins are within the clip's 95th percentile; naive cut-and-paste: {nm} of {jt}.",
          "", "![joins](editing/joins.png)", "", "![in-between filmstrip](editing/inbetween.png)", "",
          *width_table(results), *loop_table(results),
          "## The generated part", "",
          "Coverage and global diversity (trainer/motion/metrics.py `score`, whole outputs against the clip) "
          "beside unconditioned samples of the same length and seed; jitter ratio of the generated frames "
          "(accelerations centred on frames with nothing fixed; body part and path: every frame) against the "
          f"clip's, beside the unconditioned samples' (goal: the edit's at most {GOAL_JITTER:g} x the "
          "unconditioned one's).", "",
          "| clip | edit | coverage | plain coverage | global div. | plain global div. | jitter (gen.) | plain jitter | ratio | meets |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    gm = gt = 0
    for r in results:
        for e in r["edits"]:
            jg = e.get("jitter_generated")
            ratio = jg / e["plain_jitter"] if jg is not None and e["plain_jitter"] > 0 else None
            ok = ratio is not None and ratio <= GOAL_JITTER
            gm, gt = gm + ok, gt + (ratio is not None)
            L.append(f"| {r['clip']} | {e['name']} | {e['coverage']:.2f} | {e['plain_coverage']:.2f} | "
                     f"{e['global_diversity']:.3f} | {e['plain_global_diversity']:.3f} | {_f(jg)} | "
                     f"{_f(e['plain_jitter'])} | {_f(ratio)} | {'yes' if ok else '**no**'} |")
    L += ["", f"{gm} of {gt} edits meet the jitter goal.", "", "## Path following", "",
          "Mean distance of the root (ground plane) from the asked path over the path's length (goal: at most "
          f"{GOAL_PATH:.0%}), and the skate ratio (trainer/motion/metrics.py: planted points' sliding against "
          "the clip's; 1 = as planted as the clip) as generated and after foot locking, beside the unconditioned "
          "samples'. The root's channels are fixed on every frame, so the root is on the path by construction "
          "(up to the chords of the circle's polyline; the body faces along the path smoothed, \"Turning\" below); what the table tests is whether the body's feet follow "
          "it without sliding.", "",
          "| clip | path | length (units) | mean distance / length | skate | skate locked | plain skate | plain locked | meets |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        for e in r["edits"]:
            if "path_distance" not in e:
                continue
            ok = e["path_distance"] <= GOAL_PATH
            L.append(f"| {r['clip']} | {e['name']} | {e['path_length']:.3g} | {e['path_distance']:.2e} | "
                     f"{_f(e['skate'])} | {_f(e['skate_locked'])} | {_f(e['plain_skate'])} | "
                     f"{_f(e['plain_skate_locked'])} | {'yes' if ok else '**no**'} |")
    L += ["", "![paths](editing/paths.png)", "", *TURNING, *CONTEXT, *BODY_PARTS, *LIMITS, "## Network calls", "",
          "| clip | edit | calls | unconditioned calls |", "|---|---|---|---|"]
    same = True
    for r in results:
        for e in r["edits"]:
            same &= e["calls"] == e["plain_calls"]
            L.append(f"| {r['clip']} | {e['name']} | {e['calls']} | {e['plain_calls']} |")
    L += ["", "Every edit made exactly the network calls of the unconditioned variation of its length." if same else
          "**Some edits made more network calls than the unconditioned variation.**", "",
          "Browser times are not measured here (the web side is another piece of issue 18)."]
    return "\n".join(L) + "\n"


def write_plots(plots: dict, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    if "joins_data" in plots:
        name, edit, naive, p95, fixed, unblended = plots["joins_data"]
        plt, (fig, ax) = _figure(figsize=(8, 3))
        t = np.arange(len(edit)) + 0.5
        ax.plot(t, naive, color="tab:red", linewidth=1, label="naive cut-and-paste")
        ax.plot(t, unblended, color="tab:orange", linewidth=1, label="inpainted, joins not blended")
        ax.plot(t, edit, color="tab:blue", linewidth=1.2, label="inpainted, joins blended")
        ax.axhline(p95, color="0.4", linestyle="--", linewidth=0.8, label="clip's 95th percentile")
        for f in np.flatnonzero(fixed):
            ax.axvspan(f - 0.5, f + 0.5, color="0.9", linewidth=0)
        ax.set_xlabel("frame")
        ax.set_ylabel("joint position change per frame (rest sizes)")
        ax.set_title(f"{name}: in-between, sample 0 (grey: kept frames)", fontsize=9)
        ax.legend(fontsize=7)
        _save(plt, fig, folder / "joins.png")
    if "strip" in plots:
        name, src, edit, naive = plots["strip"]
        filmstrip([("clip", src), ("inpainted", edit), ("naive", naive)], folder / "inbetween.png", frames=8,
                  title=f"{name}: in-between (first and last second kept)")
    if plots.get("paths_data"):
        rows = plots["paths_data"]
        plt, (fig, axes) = _figure(1, len(rows), figsize=(3 * len(rows), 3.2), squeeze=False)
        for ax, (name, edit, poly, grounds) in zip(axes[0], rows):
            ax.plot(poly[:, 0], poly[:, 1], color="0.8", linewidth=4, label="asked path")
            for g in grounds:
                ax.plot(g[:, 0], g[:, 1], linewidth=0.8)
            ax.plot(grounds[0][0, 0], grounds[0][0, 1], "ko", markersize=3)
            pts = np.concatenate([poly, *grounds])
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            half = max(0.55 * (hi - lo).max(), 1e-9)
            mid = 0.5 * (lo + hi)
            ax.set_xlim(mid[0] - half, mid[0] + half)
            ax.set_ylim(mid[1] - half, mid[1] + half)
            ax.set_aspect("equal")
            ax.set_title(f"{name}: {edit}", fontsize=8)
            ax.set_xlabel("side")
            ax.set_ylabel("forward")
        _save(plt, fig, folder / "paths.png")
