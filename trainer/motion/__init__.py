"""The motion format: BVH reading and writing, skeletons and channel values, rotations, forward
kinematics, the model's feature encoding, resampling, the procedural demo clip, and the
measures of motion against a clip (metrics, repetition) that training and evaluation share.
The lowest layer: it imports nothing of the trainer but trainer.errors and trainer.io_utils.
"""
