"""Optimisation: specs (what and how), the objective registry, the pymoo problem, the
algorithms, parallel evaluation (loky / Dask) and the resumable runner.

Follows pymoo's split: a problem knows *what* is evaluated (``evaluation``), an algorithm *how*
it searches (``algorithms``), the run spec's termination *when* to stop (``runner``).
"""
