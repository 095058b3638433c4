"""The golden vectors of shared/vectors/ that pytest and vitest both check: rotations, FK,
features, smoothing, and the sampler with a tiny exported network. Imports trainer.learn and
trainer.motion (and trainer.errors, trainer.io_utils), never trainer.evaluation or trainer.cli.
"""
