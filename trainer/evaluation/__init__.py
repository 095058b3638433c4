"""Evaluation: scoring a model's samples and the baselines against the clip, the evaluate run over
several clips with its document and plots, and the speed benchmark. Imports trainer.learn and
trainer.motion (and trainer.errors, trainer.io_utils), never trainer.contract or trainer.cli.
"""
