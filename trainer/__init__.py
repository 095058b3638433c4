"""Herd's trainer: one BVH clip in, a motion diffusion model (model.onnx + manifest.json) out.

Layers, each a subpackage, in the order of the data; a layer imports only the layers before it
(tests/python/test_layers.py checks it), and every layer may import the shared utilities
trainer.errors and trainer.io_utils:

- trainer.motion: the motion format (BVH, rotations, FK, features) and measures of motion;
- trainer.learn: the diffusion model, its training, export, calibration and sampling;
- trainer.evaluation and trainer.contract, side by side: scoring trained models, and the golden
  vectors of shared/;
- trainer.cli: the command line (`python -m trainer`).
"""
