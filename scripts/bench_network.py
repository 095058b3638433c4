"""Network variants in the browser's WASM runtime against native onnxruntime, per net call.

    .venv/bin/python scripts/bench_network.py [--calls 40] [--out docs/benchmarks.md]

Why the network is built the way it is (issue 4): the default denoiser for the spider (238
channels, width 96, depth 6, 300 frames, batch 1) is exported with random weights (speed does not
depend on them) in four variants: the activation (TrainConfig.activation: silu, the default, or
the exact erf GELU) times the pointwise layers (MatMul, the default, or the 1x1 Conv they are
stored as). Each file is timed in onnxruntime CPU (Python, 1 thread) and in onnxruntime-web's WASM
backend under Node (scripts/bench-network-web.mjs, 1 thread: the code the app's worker runs).
Writes the "## Network variants (WASM against native)" section of docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from trainer.learn import model as M  # noqa: E402
from trainer.evaluation.bench import _machine, _ort_version, write_section  # noqa: E402
from trainer.learn.config import TrainConfig  # noqa: E402
from trainer.learn.export import export_onnx  # noqa: E402

SECTION = "## Network variants (WASM against native)"
C, FRAMES = 238, 300


class ConvBlock(M.Block):
    """The pre-MatMul block: the pointwise layers applied as 1x1 Conv nodes."""

    def forward(self, h, emb):
        y = F.pad(h, (self.pad, self.pad), mode="replicate") if self.pad else h
        y = self.dwconv(y) + self.temb(emb)[:, :, None]
        return h + self.gamma * self.pw2(self.act(self.pw1(self.norm(y))))


def variant(activation: str, pointwise: str, kernel: int) -> bytes:
    cfg = TrainConfig(activation=activation, kernel=kernel)
    torch.manual_seed(0)
    net = M.Denoiser(C, cfg).eval()
    if pointwise == "conv":
        for i, b in enumerate(net.blocks):
            cb = ConvBlock(cfg.width, kernel, cfg.expansion, 4 * cfg.time_dim, activation)
            cb.load_state_dict(b.state_dict())
            net.blocks[i] = cb
    return export_onnx(net, C, cfg)[0]


def native_ms(data: bytes, calls: int) -> float:
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    s = ort.InferenceSession(data, opts, providers=["CPUExecutionProvider"])
    feed = {"x": np.sin(np.arange(C * FRAMES, dtype=np.float32)).reshape(1, C, FRAMES), "t": np.array([500], np.float32)}
    for _ in range(5):
        s.run(None, feed)
    ms = []
    for _ in range(calls):
        t0 = time.perf_counter()
        s.run(None, feed)
        ms.append(1000 * (time.perf_counter() - t0))
    return float(np.median(ms))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--calls", type=int, default=40, help="timed calls per model and runtime (median)")
    p.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    a = p.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        files = {}
        for kernel in (3, 19):
            for act in ("gelu", "silu"):
                for pw in ("conv", "matmul"):
                    f = Path(tmp) / f"{act}-{pw}-k{kernel}.onnx"
                    f.write_bytes(variant(act, pw, kernel))
                    files[(kernel, act, pw)] = f
        web = json.loads(subprocess.run(["node", str(ROOT / "scripts" / "bench-network-web.mjs"), str(a.calls),
                                         *map(str, files.values())], check=True, capture_output=True, text=True,
                                        cwd=ROOT).stdout)
        for (kernel, act, pw), f in files.items():
            nat = native_ms(f.read_bytes(), a.calls)
            rows.append((kernel, act, pw, web[str(f)], nat))
    node = subprocess.run(["node", "--version"], capture_output=True, text=True).stdout.strip()
    ortweb = json.loads((ROOT / "node_modules" / "onnxruntime-web" / "package.json").read_text())["version"]
    lines = [f"Measured by `.venv/bin/python scripts/bench_network.py` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: "
             f"{_machine()}. The default network for the spider's "
             f"{C} channels (width 96, depth 6), random weights, one call on x of ({1}, {C}, {FRAMES}); milliseconds per call, "
             f"median of {a.calls}. WASM: onnxruntime-web {ortweb} under Node {node}, 1 thread (the app's worker runs the same "
             f"WASM in the browser); native: onnxruntime {_ort_version()} CPU, 1 thread.", "",
             "| kernel | activation | pointwise layers | WASM ms | native ms | WASM / native |", "|---|---|---|---|---|---|"]
    for kernel, act, pw, w, n in rows:
        default = " (default)" if (act, pw) == ("silu", "matmul") else ""
        lines.append(f"| {kernel} | {act} | {pw}{default} | {w:.2f} | {n:.2f} | {w / n:.2f}x |")
    write_section(Path(a.out), "\n".join(lines), SECTION)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
