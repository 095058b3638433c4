"""trainer/evaluation/steps_doc.py: docs/steps.md's tables and plots from steps-eval results."""
from pathlib import Path

from trainer.evaluation import steps_doc


def _run(sampler, steps, calls, cov, ok):
    return {"sampler": sampler, "steps": steps, "calls": calls, "seconds": 0.1, "coverage": cov,
            "global_diversity": 0.02, "jitter_ratio": 0.9, "skate_ratio": 1.0, "ok": ok}


ENTRY = {"model": "runs/evaluate/Crab-dance-long-47e84a0fd2b198e5/model", "variety": 0.97, "smoothing": 1.0, "clip_frames": 384,
         "runs": [_run("ddim", 8, 8, 0.7, False), _run("ddim", 50, 49, 0.8, True),
                  _run("dpmpp2m", 8, 8, 0.79, True), _run("dpmpp2m", 50, 50, 0.8, True)],
         "calibration": {"sampler": "dpmpp2m", "steps": 8, "source": "manifest"}}


def test_names_and_fewest_passing_calls():
    assert steps_doc.name_of(ENTRY["model"]) == "Crab-dance-long"
    assert steps_doc.name_of("web/public/models/spider") == "spider"
    assert steps_doc.fewest_passing(ENTRY["runs"], "ddim") == 49
    assert steps_doc.fewest_passing(ENTRY["runs"], "dpmpp2m") == 8
    assert steps_doc.fewest_passing([_run("ddim", 8, 8, 0.7, False)], "ddim") is None


def test_write_makes_the_tables_and_one_plot_per_model(tmp_path: Path):
    md = steps_doc.write({"n": 5, "seed": 0, "models": [ENTRY]}, tmp_path / "steps")
    text = md.read_text()
    assert "| Crab-dance-long | 0.97 | 49 | 8 | dpmpp2m 8 | - | dpmpp2m 8 | yes | - |" in text
    checked = {**ENTRY, "check": {"n": 24, "seed": 1, "reference": {"coverage": 0.8704}, "calibrated": {"coverage": 0.8612}, "ok": True}}
    again = steps_doc.write({"n": 5, "seed": 0, "models": [checked]}, tmp_path / "again").read_text()
    assert "| Crab-dance-long | 0.97 | 49 | 8 | dpmpp2m 8 | - | dpmpp2m 8 | yes | yes (0.861 / 0.870) |" in again
    assert "| 8 | 8 | 0.700 | 0.0200 | 0.900 | no | 8 | 0.790 | 0.0200 | 0.900 | yes |" in text
    assert (tmp_path / "steps" / "Crab-dance-long.png").stat().st_size > 1000


def test_a_student_gets_its_own_column_row_and_point(tmp_path: Path):
    """The distilled student: its steps and calls in the summary, the calibrated default it became
    beside the solver's count, and a line under the model's table."""
    entry = {**ENTRY, "runs": ENTRY["runs"] + [_run("distilled", 4, 4, 0.795, True)],
             "calibration": {"sampler": "distilled", "steps": 4, "source": "manifest", "solver": ["dpmpp2m", 8]}}
    text = steps_doc.write({"n": 5, "seed": 0, "models": [entry]}, tmp_path / "steps").read_text()
    assert "| Crab-dance-long | 0.97 | 49 | 8 | dpmpp2m 8 | 4 (4) | distilled 4 | yes | - |" in text
    assert "The distilled student (trainer.learn.distill, its folder's 4-step network): 4 calls, coverage 0.795" in text
    assert "within the tolerance of 50-step DDIM." in text
