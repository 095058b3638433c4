"""The command line: the parser of `python -m trainer` (main), which wires up the commands that
live with their layer (train, sample, evaluate, ...), and the commands of its own (convert,
eval). The top layer: it may import every other.
"""
