"""The committed golden vectors in shared/vectors/ must be what the code writes now."""
import json
from pathlib import Path

import numpy as np
import pytest

from trainer.contract.vectors import VECTORS_DIR, write_all


def _same(a, b, path="") -> list[str]:
    """Differences between two parsed JSON values; floats within 1e-9 relative."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}/{k}: only in one file" for k in set(a) ^ set(b)]
        for k in set(a) & set(b):
            out += _same(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} vs {len(b)}"]
        out = []
        for i, (x, y) in enumerate(zip(a, b)):
            out += _same(x, y, f"{path}/{i}")
            if len(out) > 5:
                break
        return out
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return [] if np.isclose(a, b, rtol=1e-9, atol=1e-12) else [f"{path}: {a} vs {b}"]
    return [] if a == b else [f"{path}: {str(a)[:60]!r} vs {str(b)[:60]!r}"]


def test_committed_vectors_are_current(tmp_path: Path):
    fresh = write_all(tmp_path)
    assert fresh, "write_all wrote nothing"
    for f in fresh:
        if f.suffix != ".json":
            continue
        committed = VECTORS_DIR / f.relative_to(tmp_path)
        assert committed.is_file(), f"{committed} is missing: run `python -m trainer vectors` and commit"
        diff = _same(json.loads(committed.read_text()), json.loads(f.read_text()))
        assert not diff, f"{committed} is stale (run `python -m trainer vectors`): " + "; ".join(diff[:5])


def test_staleness_check_catches_a_change(tmp_path: Path):
    a = {"x": [1.0, 2.0], "y": "bvh"}
    assert _same(a, {"x": [1.0, 2.0], "y": "bvh"}) == []
    assert _same(a, {"x": [1.0, 2.0000001], "y": "bvh"})
    assert _same(a, {"x": [1.0], "y": "bvh"})
    assert _same(a, {"x": [1.0, 2.0], "y": "bvh2"})
