"""Ablations: variants of a base config trained over seeds (locally or on Ray), aggregated into tables and a plot.

spec.py (the ablation file) -> sweep.py (which runs to train, on which backend: local_backend.py,
ray_backend.py) -> run.py (one run folder) -> aggregate.py + stats.py (tables, tests, figure); progress.py
prints a line per finished run.
"""
