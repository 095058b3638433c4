"""trainer/evaluation/evaluate.py and trainer/evaluation/plots.py: the evaluate command end to end on a tiny network,
its cache (a rerun retrains and rescores nothing), resuming, job locks, and the figures."""
import dataclasses
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from trainer.evaluation import cache
from trainer.evaluation import evaluate as ev
from trainer.evaluation import plots
from trainer.__main__ import main
from trainer.motion.bvh import save_bvh
from trainer.learn.config import TrainConfig
from trainer.evaluation.evaluate_doc import write_document
from trainer.contract.vectors import small_motion

TINY = {"width": 16, "depth": 2, "time_dim": 16, "batch": 8, "max_steps": 10, "warmup_steps": 5}  # kernel: auto


@pytest.fixture(scope="module")
def clip(tmp_path_factory) -> str:
    p = tmp_path_factory.mktemp("clip") / "walker.bvh"
    save_bvh(small_motion(90), p)  # 3 s at 30 fps: long enough for the metrics and 1-3 s re-cuts
    return str(p)


@pytest.fixture
def counted(monkeypatch):
    """Count the trainings the command starts (the real training still runs)."""
    calls = []
    real = ev.train_model

    def train_model(clip, cfg, folder, progress=True):
        calls.append(cfg)
        return real(clip, cfg, folder, progress)

    monkeypatch.setattr(ev, "train_model", train_model)
    monkeypatch.setattr(ev, "QUICK", TINY)
    return calls


def test_evaluate_runs_end_to_end_and_a_rerun_reuses_the_cache(clip, tmp_path, counted):
    argv = ["evaluate", "--clips", clip, "--quick", "--ablation", "--minutes", "1", "--ablation-minutes", "0.5",
            "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out"), "--threads", "1"]
    assert main(argv) == 0
    assert len(counted) == 1 + len(ev.ABLATION)  # the main model, then one per ablation config
    assert [c.minutes for c in counted] == [1.0] + [0.5] * len(ev.ABLATION)
    assert {c.schedule for c in counted} == {"cosine", "linear"}
    assert {c.representation for c in counted} == {"6d", "quaternion", "euler"}
    assert sorted({c.depth for c in counted}) == [1, 2, 4]
    assert sorted({c.rf_scale for c in counted}) == [0.5, 1, 2]

    doc = (tmp_path / "out" / "evaluation.md").read_text()
    report = json.loads((tmp_path / "out" / "evaluation" / "results.json").read_text())
    assert report["failures"] == []
    groups = [r["job"]["group"] for r in report["results"]]
    assert groups[:2] == ["baselines", "main"]
    assert groups.count("main") == 1 and groups.count("baselines") == 1
    assert groups.count("steps") == 2 and groups.count("ablation") == len(ev.ABLATION)
    main_rows = next(r for r in report["results"] if r["job"]["group"] == "main")["rows"]
    assert [(r["length"], r["frames"], r["steps"]) for r in main_rows] == [("1x", 90, 50), ("2x", 180, 50)]
    steps_rows = [r["rows"] for r in report["results"] if r["job"]["group"] == "steps"]
    assert [[(x["length"], x["steps"]) for x in rows] for rows in steps_rows] == [[("1x", 100)], [("1x", 1000)]]
    rf = {r["job"]["config"]: r["train"]["receptive_field"] for r in report["results"] if r["job"]["group"] == "ablation"}
    assert rf["half receptive field"] < rf["default"] < rf["double receptive field"]
    ablation_rows = [r["rows"] for r in report["results"] if r["job"]["group"] == "ablation"]
    assert all([x["length"] for x in rows] == ["1x"] for rows in ablation_rows)
    # the document quotes the numbers of results.json and the command that made them
    assert report["command"] in doc and "--ablation-minutes 0.5" in report["command"]
    assert f"{main_rows[0]['coverage']:.3f} | {main_rows[0]['global_diversity']:.4f}" in doc
    for name, _, _ in ev.ABLATION:
        assert f"| {name} |" in doc
    assert "89.3" in doc and f"{os.cpu_count()} CPU cores" in doc  # the thesis' numbers and the machine
    for png in ("coverage_vs_diversity", "losses", "receptive_field", "filmstrip"):
        data = (tmp_path / "out" / "evaluation" / f"{png}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and f"evaluation/{png}.png" in doc
    losses = next(r for r in report["results"] if r["job"]["group"] == "main")["losses"]
    assert [row[0] for row in losses] == [10] and all(np.isfinite(row[2]) for row in losses)

    onnx = sorted((tmp_path / "cache").glob("*/model/model.onnx"))
    assert len(onnx) == 1 + len(ev.ABLATION)
    stamps = [p.stat().st_mtime_ns for p in onnx]
    counted.clear()
    assert main(argv) == 0
    assert counted == []  # nothing retrained
    assert [p.stat().st_mtime_ns for p in onnx] == stamps
    again = json.loads((tmp_path / "out" / "evaluation" / "results.json").read_text())
    assert again["results"] == report["results"]  # nothing rescored differently


def test_cache_key_follows_clip_bytes_config_and_budget_but_not_threads(clip, tmp_path):
    cfg = TrainConfig(**TINY)
    key = cache.model_key(clip, cfg)
    assert cache.model_key(clip, dataclasses.replace(cfg, threads=1, device="cpu")) == key
    assert cache.model_key(clip, dataclasses.replace(cfg, minutes=3.0)) != key
    assert cache.model_key(clip, dataclasses.replace(cfg, schedule="linear")) != key
    other = tmp_path / "walker.bvh"
    shutil.copy(clip, other)
    moved = cache.model_key(str(other), cfg)
    assert moved != key  # another path
    other.write_text(other.read_text() + "\n")
    assert cache.model_key(str(other), cfg) != moved  # the same path, other bytes
    s = cache.Settings(cache=tmp_path)
    assert cache.score_key(s, 50, (1, 2)) != cache.score_key(s, 100, (1, 2)) != cache.score_key(s, 100, (1,))


@pytest.fixture
def one_thread():
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny networks: a second thread only adds waiting on a shared machine
    yield
    torch.set_num_threads(n)


def test_an_interrupted_training_resumes_from_its_checkpoint(clip, tmp_path, one_thread):
    folder = tmp_path / "job"
    first = ev.train_model(clip, TrainConfig(**dict(TINY, max_steps=20)), folder, progress=False)
    assert first["steps"] == 20
    # as if the process had died after its last checkpoint: no train.json, no exported model
    (folder / "train.json").unlink()
    (folder / "model" / "manifest.json").unlink()
    info = ev.train_model(clip, TrainConfig(**dict(TINY, max_steps=40)), folder, progress=False)
    assert info["steps"] == 40  # 20 from the checkpoint + 20 more, not 40 from scratch
    log = json.loads((folder / "losses.json").read_text())
    assert [r[0] for r in log] == [10, 20, 30, 40]
    assert (folder / "model" / "manifest.json").is_file()


def _jobs(clip):
    base = TrainConfig(**TINY).to_json()
    return [cache.Job("main", clip, minutes=1, base=base), cache.Job("baselines", clip, config="copy / re-cut", base=base)]


def test_jobs_another_process_holds_wait_until_it_lets_go(clip, tmp_path, monkeypatch):
    s = cache.Settings(cache=tmp_path, progress=False)
    jobs = _jobs(clip)
    held = cache.Lock(cache.job_dir(s, jobs[0]) / "job-50.lock")
    assert held.__enter__()
    assert not cache.Lock(cache.job_dir(s, jobs[0]) / "job-50.lock").__enter__()  # flock excludes a second holder
    order = []

    def run_job(s, job):
        order.append(job.group)
        if job.group == "baselines":
            held.__exit__(None, None, None)  # the other process finishes
        return {"job": job.group}

    monkeypatch.setattr(ev, "run_job", run_job)
    results, failures = ev.run_jobs(s, jobs, poll=0.01)
    assert order == ["baselines", "main"] and failures == []
    assert [r["job"] for r in results] == ["main", "baselines"]  # results in plan order


def test_a_failing_job_is_reported_and_the_others_still_run(clip, tmp_path):
    s = cache.Settings(cache=tmp_path, progress=False, n=2, deadline=0.0)  # past --time-limit: no training
    results, failures = ev.run_jobs(s, _jobs(clip))
    assert len(failures) == 1 and "time-limit" in failures[0]["error"] and failures[0]["job"]["group"] == "main"
    assert [r["job"]["group"] for r in results] == ["baselines"]
    names = [(row["name"], row["length"]) for row in results[0]["rows"]]
    assert names == [("copy", "1x"), ("recut", "1x"), ("recut", "2x")]
    copy = results[0]["rows"][0]
    assert copy["coverage"] == 1.0 and copy["global_diversity"] == pytest.approx(0.0, abs=1e-9)
    # the document still gets written, with the baselines and what was not run
    settings = {"clips": [clip], "minutes": 1, "ablation_minutes": None, "n": 2, "factors": [1, 2], "seed": 0,
                "steps": 50, "workers": 1, "threads": 1, "base_config": TrainConfig(**TINY).to_json(),
                "ablation": [], "ablation_steps": []}
    machine = dict(ev.machine(), load_average_end=[0.0, 0.0, 0.0])
    report = {"command": "python -m trainer evaluate ...", "machine": machine, "started": "now", "wall_minutes": 0.1,
              "settings": settings, "results": results, "failures": failures}
    write_document(report, tmp_path / "doc", s)
    doc = (tmp_path / "doc" / "evaluation.md").read_text()
    assert "## Not run or failed" in doc and "main / walker.bvh / default: TimeoutError: --time-limit" in doc
    assert "| walker | recut | 2x | 180 |" in doc


def test_thin_keeps_the_ends_and_at_most_n_rows():
    rows = [[i, i * 0.1, 1.0 / (i + 1)] for i in range(1000)]
    t = ev.thin(rows, 50)
    assert len(t) <= 50 and t[0] == rows[0] and t[-1] == rows[-1]
    assert ev.thin(rows[:10], 50) == rows[:10]


def test_filmstrip_poses_are_root_centred_in_the_heading_frame(tmp_path):
    m = small_motion(60)
    from trainer.motion.features import detect_up_axis
    from trainer.motion.metrics import root_heading_axis

    up = detect_up_axis(m)
    p = plots.heading_frame_positions(m, up, root_heading_axis(m, up))
    assert p.shape == (60, m.skeleton.num_joints + len(m.skeleton.end_sites), 3)
    horizontal = [a for a in range(3) if a != up]
    np.testing.assert_allclose(p[:, 0, horizontal], 0.0, atol=1e-9)  # the root on the up axis
    np.testing.assert_allclose(p[:, 0, up], m.data[:, 1] / m.skeleton.rest_size(), rtol=1e-9)  # height kept
    # turning the whole motion about the up axis changes nothing in the heading frame
    from trainer.evaluation.baselines import move_on_ground
    from trainer.motion.motion import from_local_transforms, local_transforms
    trans, rots = local_transforms(m)
    t2, r2 = move_on_ground(trans, rots, up, 1.1, np.zeros(3), np.array([30.0, 0.0, -7.0]))
    p2 = plots.heading_frame_positions(from_local_transforms(m.skeleton, t2, r2, m.frame_time), up,
                                       root_heading_axis(m, up))
    np.testing.assert_allclose(p2, p, atol=1e-6)
    stretched = p.copy()
    stretched[..., 0] *= 10.0
    assert plots.view_axis(stretched, 1)[0] == 1.0 and plots.view_axis(p * [0, 1, 10], 1)[2] == 1.0
    out = tmp_path / "strip.png"
    plots.filmstrip([("input", m), ("copy", m)], out, frames=4)
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_a_field_at_its_neutral_value_leaves_the_cache_key_alone(clip):
    cfg = TrainConfig()
    legacy = {k: v for k, v in cfg.to_json().items() if k not in cache.RUN_FIELDS and k not in cache.NEUTRAL_FIELDS}
    want = cache._hash({"clip": os.path.normpath(clip), "sha256": cache.file_sha256(clip), "config": legacy})
    assert cache.model_key(clip, cfg) == want  # what a cache made before the field existed holds
    assert cache.model_key(clip, dataclasses.replace(cfg, temporal_blocks=2)) != want


def test_an_automatic_drop_path_is_keyed_as_the_value_it_resolves_to(clip):
    cfg = TrainConfig(depth=1, kernel=3)  # receptive field 3: the 90-frame clip is 30 of them long
    assert cfg.drop_path == -1
    assert cache.model_key(clip, cfg) == cache.model_key(clip, dataclasses.replace(cfg, drop_path=0.69))
    assert cache.model_key(clip, cfg) != cache.model_key(clip, dataclasses.replace(cfg, drop_path=0.0))
    assert cache.model_key(clip, TrainConfig()) == cache.model_key(clip, TrainConfig(drop_path=0.0))  # 90 / 13 < 7


def test_the_peer_is_scored_like_herd_and_the_goal_is_judged_per_clip(clip, tmp_path, counted, monkeypatch):
    """GenMM's outputs (here: copies of the clip itself, 1x and 2x) get score rows of their own,
    the document puts them beside Herd's row with the goal's verdict, and a figure per length."""
    from trainer.evaluation import corpus
    from trainer.motion.bvh import read_bvh

    peers = tmp_path / "peers"
    m = read_bvh(clip)
    for folder, motion in (("genmm", m), ("genmm-2x", m.__class__(m.skeleton, np.concatenate([m.data, m.data]), m.frame_time))):
        (peers / folder / "walker").mkdir(parents=True)
        for k in range(2):
            save_bvh(motion, peers / folder / "walker" / f"seed{k}.bvh")
    monkeypatch.setattr(corpus, "PEERS", peers)
    argv = ["evaluate", "--clips", clip, "--quick", "--minutes", "1", "--cache", str(tmp_path / "cache"),
            "--out", str(tmp_path / "out"), "--threads", "1"]
    assert main(argv) == 0
    report = json.loads((tmp_path / "out" / "evaluation" / "results.json").read_text())
    peer = next(r for r in report["results"] if r["job"]["group"] == "peer")
    assert [(row["name"], row["length"], row["frames"]) for row in peer["rows"]] == [("GenMM", "1x", 90), ("GenMM", "2x", 180)]
    assert peer["rows"][0]["coverage"] == 1.0 and peer["rows"][0]["global_diversity"] < 1e-6  # a copy
    doc = (tmp_path / "out" / "evaluation.md").read_text()
    assert "## Herd against GenMM" in doc and "clips meet the goal" in doc
    ours = next(r for r in report["results"] if r["job"]["group"] == "main")["rows"][0]
    verdict = "met" if ours["coverage"] >= 0.95 and ours["jitter_ratio"] <= 1.2 else "coverage"
    assert f"| walker | 1x | {next(r for r in report['results'] if r['job']['group'] == 'main')['train']['steps']} | " \
           f"{ours['variety']:g} | {ours['coverage']:.3f} | 1.000 |" in doc and verdict in doc
    for length in ("1x", "2x"):
        assert (tmp_path / "out" / "evaluation" / f"against_genmm_{length}.png").read_bytes()[:4] == b"\x89PNG"
    # new peer files rescore the peer; the model is not retrained
    counted.clear()
    save_bvh(m, peers / "genmm" / "walker" / "seed2.bvh")
    assert main(argv) == 0 and counted == []
    again = json.loads((tmp_path / "out" / "evaluation" / "results.json").read_text())
    assert next(r for r in again["results"] if r["job"]["group"] == "peer")["folder"] == peer["folder"]


def test_goal_misses_names_each_part_with_both_numbers():
    from trainer.evaluation.scoring import goal_misses

    peer = {"coverage": 0.6, "global_diversity": 0.04, "jitter_ratio": 0.9}
    assert goal_misses({"coverage": 0.6, "global_diversity": 0.04, "jitter_ratio": 1.2}, peer) == []
    assert goal_misses({"coverage": 0.5, "global_diversity": 0.03, "jitter_ratio": 1.3}, peer) == [
        "coverage 0.500 < 0.600", "gdiv 0.0300 < 0.0400", "jitter 1.30 > 1.2"]
    # coverage asks for at most 0.95, however much the peer covers
    assert goal_misses({"coverage": 0.95, "global_diversity": 0.1, "jitter_ratio": 1.0}, dict(peer, coverage=1.0)) == []


def test_the_broad_set_is_every_trainable_clip_and_says_why_the_others_are_left_out(tmp_path):
    from trainer.evaluation.corpus import survey

    walk = small_motion(90)
    save_bvh(walk, tmp_path / "walk.bvh")
    save_bvh(walk.__class__(walk.skeleton, walk.data[:20], walk.frame_time), tmp_path / "short.bvh")
    still = walk.data.copy()
    still[:] = still[0]
    still[:, 4] += 0.001 * np.sin(np.arange(90))  # a thousandth of a degree: the trainer takes it, it does not move
    save_bvh(walk.__class__(walk.skeleton, still, walk.frame_time), tmp_path / "still.bvh")
    save_bvh(walk.__class__(walk.skeleton, walk.data, 1.0), tmp_path / "one_fps.bvh")
    checks = {Path(c.path).name: c for c in survey(tmp_path)}
    assert checks["walk.bvh"].trainable and "3.00 s at 30 fps" in checks["walk.bvh"].why
    assert not checks["short.bvh"].trainable and "shorter than" in checks["short.bvh"].why
    assert not checks["still.bvh"].trainable and "does not move" in checks["still.bvh"].why
    assert not checks["one_fps.bvh"].trainable and "not a real animation rate" in checks["one_fps.bvh"].why


def test_a_variety_sweep_scores_the_main_model_from_the_noised_clip_without_retraining(clip, tmp_path, counted):
    argv = ["evaluate", "--clips", clip, "--quick", "--minutes", "1", "--cache", str(tmp_path / "cache"),
            "--out", str(tmp_path / "out"), "--threads", "1", "--variety-sweep"]
    assert main(argv) == 0
    assert len(counted) == 1  # one model, sampled at every variety
    report = json.loads((tmp_path / "out" / "evaluation" / "results.json").read_text())
    sweep = [r for r in report["results"] if r["job"]["group"] == "variety"]
    assert [r["job"]["variety"] for r in sweep] == list(ev.VARIETIES)
    assert all([row["length"] for row in r["rows"]] == ["1x", "2x"] and r["rows"][0]["variety"] == r["job"]["variety"]
               for r in sweep)
    main_row = next(r for r in report["results"] if r["job"]["group"] == "main")["rows"][0]
    assert len({r["rows"][0]["coverage"] for r in sweep} | {main_row["coverage"]}) > 1 or \
        len({r["rows"][0]["global_diversity"] for r in sweep}) > 1  # the start changes the samples
    doc = (tmp_path / "out" / "evaluation.md").read_text()
    assert "## Variety at sampling time" in doc and "variety 0.5" in doc and "At 2x the clip's length:" in doc


def test_the_sampling_seed_is_an_option_and_changes_the_samples_not_the_model(clip, tmp_path, counted):
    base = ["evaluate", "--clips", clip, "--quick", "--minutes", "1", "--cache", str(tmp_path / "cache"), "--threads", "1"]
    assert main(base + ["--out", str(tmp_path / "a")]) == 0
    assert main(base + ["--out", str(tmp_path / "b"), "--seed", "3"]) == 0
    assert len(counted) == 1  # one model, scored with two seeds
    a, b = (json.loads((tmp_path / d / "evaluation" / "results.json").read_text()) for d in "ab")
    assert (a["settings"]["seed"], b["settings"]["seed"]) == (0, 3) and "--seed 3" in b["command"]
    row = lambda rep: next(r for r in rep["results"] if r["job"]["group"] == "main")["rows"][0]  # noqa: E731
    assert row(a)["global_diversity"] != row(b)["global_diversity"]
    assert "(seed 3)" in (tmp_path / "b" / "evaluation.md").read_text()


def test_an_undefined_score_is_a_dash_in_tables_and_null_in_results_json():
    from trainer.evaluation.scoring import cell, finite

    assert cell(float("nan"), "{:.2f}") == "-" and cell(None, "{:.2f}") == "-" and cell(1.234, "{:.2f}") == "1.23"
    report = finite({"rows": [{"skate_ratio": float("nan"), "coverage": 0.5, "x": [float("inf"), 1.0]}]})
    text = json.dumps(report, allow_nan=False)  # strict JSON: would raise on nan
    assert json.loads(text) == {"rows": [{"skate_ratio": None, "coverage": 0.5, "x": [None, 1.0]}]}


def test_the_training_seed_is_an_option_and_trains_other_models(clip, tmp_path, counted):
    base = ["evaluate", "--clips", clip, "--quick", "--minutes", "1", "--cache", str(tmp_path / "cache"), "--threads", "1",
            "--out", str(tmp_path / "out")]
    assert main(base) == 0 and main(base + ["--train-seed", "2"]) == 0
    assert [c.seed for c in counted] == [0, 2]
    assert "--train-seed 2" in json.loads((tmp_path / "out" / "evaluation" / "results.json").read_text())["command"]
