"""trainer/learn/calibrate_steps.py: the tolerance, the choice of the step count and the manifest fields."""
import pytest

from trainer.learn import calibrate_steps as cs

REF = {"coverage": 0.8, "global_diversity": 0.02, "jitter_ratio": 0.9, "skate_ratio": 1.0}
MANIFEST = {"diffusion": {"timesteps": 1000}, "sampling": {"variety": 0.95}, "training": {}}


def test_within_tolerance_on_each_score():
    assert cs.within_tolerance(REF, dict(REF))
    assert cs.within_tolerance(REF, {**REF, "coverage": 0.771, "global_diversity": 0.0209, "jitter_ratio": 0.81})
    assert not cs.within_tolerance(REF, {**REF, "coverage": 0.769})
    assert not cs.within_tolerance(REF, {**REF, "global_diversity": 0.0211})  # 5.5 % off
    assert not cs.within_tolerance(REF, {**REF, "jitter_ratio": 1.01})


def test_network_calls_of_a_whole_calibration():
    # from pure noise: 50 DDIM calls, then every candidate's calls, for each seed
    assert cs.network_calls(1000) == 2 * (50 + sum(cs.CANDIDATES))
    assert cs.network_calls(1000, 0.95) == 2 * (48 + sum(cs.CANDIDATES))
    assert cs.network_calls(1000, seeds=(1,)) == 50 + sum(cs.CANDIDATES)


def _fake(monkeypatch, coverage_by_steps, second_seed=None):
    """scores_of replaced: the reference scores REF, dpmpp2m at k calls REF with coverage_by_steps[k]
    (on the second seed second_seed[k] when given). Returns the counts tried on the first seed."""
    tried = []

    def scores_of(manifest, net, clip, sampler, steps, n, seed, variety, clip_z):
        assert n == cs.SAMPLES and seed in cs.SEEDS and variety == (1.0 if clip_z is None else 0.95)
        if (sampler, steps) == cs.REFERENCE:
            return dict(REF)
        if seed == cs.SEEDS[0]:
            tried.append(steps)
        cov = (second_seed or coverage_by_steps)[steps] if seed == cs.SEEDS[1] else coverage_by_steps[steps]
        return {**REF, "coverage": cov}
    monkeypatch.setattr(cs, "scores_of", scores_of)
    return tried


def test_the_first_count_that_passes_twice_in_a_row(monkeypatch):
    cov = {4: 0.7, 6: 0.79, 8: 0.70, 10: 0.79, 15: 0.8, 20: 0.8, 30: 0.8, 50: 0.8}
    tried = _fake(monkeypatch, cov)
    m = {**MANIFEST, "sampling": dict(MANIFEST["sampling"]), "training": {}}
    rec = cs.calibrate_manifest(m, None, None, clip_z=[[0.0]])
    assert (m["sampling"]["sampler"], m["sampling"]["steps"]) == ("dpmpp2m", 10)  # 6 passes alone, 8 does not
    assert tried == [4, 6, 8, 10, 15]  # stops once 15 confirms 10
    assert [row[3] for row in rec["steps_calls_scores_ok"]] == [False, True, False, True, True]
    assert cs.is_current(m) and "10 network calls" in cs.describe(rec, "dpmpp2m", 10)
    assert "seeds 101 and 102" in cs.describe(rec, "dpmpp2m", 10)


def test_a_count_must_pass_on_every_seed(monkeypatch):
    first = {4: 0.7, 6: 0.8, 8: 0.8, 10: 0.8, 15: 0.8, 20: 0.8, 30: 0.8, 50: 0.8}
    second = {**first, 6: 0.76, 8: 0.8}  # 6 calls miss on the second seed only
    _fake(monkeypatch, first, second)
    m = {**MANIFEST, "sampling": dict(MANIFEST["sampling"]), "training": {}}
    rec = cs.calibrate_manifest(m, None, None, clip_z=[[0.0]])
    assert m["sampling"]["steps"] == 8  # 6 passes on 101 alone
    rows = rec["steps_calls_scores_ok"]
    assert [r[3] for r in rows] == [False, False, True, True] and [len(r[2]) for r in rows] == [1, 2, 2, 2]
    assert len(rec["reference_scores"]) == 2 and rec["seeds"] == [101, 102]


def test_none_passing_keeps_the_reference(monkeypatch):
    _fake(monkeypatch, {k: 0.5 for k in cs.CANDIDATES})
    m = {**MANIFEST, "sampling": {}, "training": {}}
    rec = cs.calibrate_manifest(m, None, None)
    assert (m["sampling"]["sampler"], m["sampling"]["steps"]) == cs.REFERENCE
    assert "stays the default (50-step ddim)" in cs.describe(rec, *cs.REFERENCE)
    m["training"]["steps_calibration"]["seeds"] = [101]
    assert not cs.is_current(m)


@pytest.mark.parametrize("last_ok", [True, False])
def test_only_the_last_candidate_passing(monkeypatch, last_ok):
    cov = {k: 0.5 for k in cs.CANDIDATES}
    cov[50] = 0.8 if last_ok else 0.5
    _fake(monkeypatch, cov)
    m = {**MANIFEST, "sampling": {}, "training": {}}
    cs.calibrate_manifest(m, None, None)
    assert (m["sampling"]["sampler"], m["sampling"]["steps"]) == (("dpmpp2m", 50) if last_ok else cs.REFERENCE)
