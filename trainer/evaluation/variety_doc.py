"""evaluation.md's "Variety at sampling time" section: the main models sampled at every variety
(--variety-sweep), at each length, the variety each model's calibration chose
(trainer/learn/calibrate_variety.py, at 1x), and how many clips would meet the goal against
GenMM had the calibration kept another share of the best coverage (its KEEP), so the choice of
KEEP is shown, not asserted."""
from __future__ import annotations

from .evaluate_doc import _clip, _peer_rows, _rows, _table

KEEPS = (0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0)  # the calibration's KEEP, as it could have been
FEETS = (1.0, 1.1, 1.2, 1.3, 1.5, None)  # the calibration's FEET, as it could have been (None: feet not looked at)


def variety_section(res: list[dict], st: dict) -> list[str]:
    """The section's lines ([] without a sweep)."""
    from ..learn.calibrate_variety import FEET, KEEP, choose
    from .scoring import goal_misses

    if not st.get("varieties"):
        return []
    peer = _peer_rows(res)
    sweep: dict[tuple[str, str], dict[float, dict]] = {}  # (clip, length) -> {variety: row}
    for r, row in _rows(res, "variety"):
        sweep.setdefault((_clip(r), row["length"]), {})[float(row["variety"])] = row
    tables = {_clip(r): r.get("variety_calibration") for r in res if r["job"]["group"] == "main"}
    chosen = {_clip(r): float(row.get("variety", 1.0)) for r, row in _rows(res, "main") if row["length"] == "1x"}
    clips = list(dict.fromkeys(c for c, _ in sweep))
    lengths = [x for x in (f"{f}x" for f in st["factors"]) if any(k[1] == x for k in sweep)]

    def met(clip: str, length: str, v: float) -> bool:
        row, g = sweep.get((clip, length), {}).get(v), peer.get((clip, length))
        return row is not None and g is not None and not goal_misses(row, g)

    levels = sorted(st["varieties"], reverse=True)
    L = ["## Variety at sampling time", "",
         "The same main models, sampled from the training clip noised to the variety's step (SDEdit, "
         f"`trainer/learn/sdedit.py`; variety 1 is the start from pure noise), seed {st['seed']}. Each cell is "
         "cov / gdiv / jitter, bold where the goal against GenMM is met. *calibrated*: the variety the trainer chose "
         "for the model after training (`trainer/learn/calibrate_variety.py`: 8 samples of its own seed at the clip's "
         f"length at each of these varieties, the highest whose coverage is at least {KEEP:g} x the best one's and "
         f"whose samples' feet, locked, slide at most {FEET:g} x the clip's, where one of those does; it "
         "never sees GenMM), which the main tables use at every length. *best*: the highest variety that meets the "
         "goal.", ""]
    for length in lengths:
        body = []
        for clip in clips:
            rows = sweep.get((clip, length), {})
            cells = []
            for v in levels:
                row = rows.get(v)
                text = "" if row is None else f"{row['coverage']:.3f} / {row['global_diversity']:.4f} / {row['jitter_ratio']:.2f}"
                cells.append(f"**{text}**" if text and met(clip, length, v) else text)
            best = next((v for v in levels if met(clip, length, v)), None)
            c = chosen.get(clip)
            body.append([clip] + cells + ["" if c is None else f"{c:g}" + (" (met)" if met(clip, length, c) else ""),
                                          "none" if best is None else f"{best:g}"])
        L += [f"At {length} the clip's length:", ""]
        L += _table(["clip"] + [f"variety {v:g}" for v in levels] + ["calibrated", "best"], body) + [""]
        n_cal = sum(met(c, length, chosen[c]) for c in clips if c in chosen)
        n_best = sum(any(met(c, length, v) for v in levels) for c in clips)
        L += [f"At {length} the calibrated variety meets the goal on {n_cal} of {len(clips)} clips; the best "
              f"variety per clip, picked with GenMM's numbers in hand, would on {n_best}.", ""]

    cal = {c: t["variety_coverage"] for c, t in tables.items() if t and c in clips}
    skates = {c: dict(tables[c].get("variety_skate") or []) for c in cal}  # variety -> locked skate ratio
    with_feet = any(skates.values())
    if cal:
        L += ["What the calibration would choose with another KEEP (from each model's calibration table, which used "
              "its own samples, not these), and on how many clips that variety meets the goal in the sweep above:", ""]
        body = []
        for k in KEEPS:
            picks = {c: choose(t, k, skates[c]) for c, t in cal.items()}
            body.append([f"{k:g}" + (" (used)" if k == KEEP else "")]
                        + [str(sum(met(c, x, v) for c, v in picks.items())) for x in lengths]
                        + [f"{picks[c]:g}" for c in cal])
        L += _table(["KEEP"] + [f"clips meeting the goal at {x} (of {len(cal)})" for x in lengths] + list(cal),
                    body) + [""]
        if with_feet:
            L += [f"And with another FEET (the highest locked skate ratio the default may have, KEEP {KEEP:g}; "
                  "none: the coverage rule alone):", ""]
            body = []
            for f in FEETS:
                picks = {c: choose(t, KEEP, skates[c] if f is not None else None, f or 0.0) for c, t in cal.items()}
                body.append([("none" if f is None else f"{f:g}") + (" (used)" if f == FEET else "")]
                            + [str(sum(met(c, x, v) for c, v in picks.items())) for x in lengths]
                            + [f"{picks[c]:g}" for c in cal])
            L += _table(["FEET"] + [f"clips meeting the goal at {x} (of {len(cal)})" for x in lengths] + list(cal),
                        body) + [""]
        per_variety = all(len(row) > 2 for t in cal.values() for row in t)  # a sigma per variety (calibrate_variety)
        L += ["Each model's calibration table (coverage of its 8 calibration samples at each variety"
              + (", and the smoothing sigma in frames those samples got" if per_variety else "")
              + (", and their skate ratio with the feet locked, - where the lock finds no feet" if with_feet else "") + "):", ""]

        def cell(c: str, row: list) -> str:
            text = f"{row[1]:.3f} / {row[2]:g}" if per_variety else f"{row[1]:.3f}"
            if with_feet:
                skate = skates[c].get(row[0])
                text += " / -" if skate is None else f" / {skate:.2f}"
            return text
        L += _table(["clip"] + [f"{row[0]:g}" for row in next(iter(cal.values()))],
                    [[c] + [cell(c, row) for row in t] for c, t in cal.items()]) + [""]
    return L
