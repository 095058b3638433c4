"""Diffusion and training: the config, the denoiser, the noise schedule and samplers, training
on one clip, ONNX export, the manifest, the output smoothing and its calibration, and sampling
an exported model. Imports trainer.motion (and trainer.errors, trainer.io_utils), never
trainer.evaluation, trainer.contract or trainer.cli.
"""
