"""Lens solvers: recover the lens from the images of straight lines.

``solvers.curves.CurveSet`` is the input; ``solvers.oracle`` builds it from
the truth; ``solvers.registry.solve(name, curves=...)`` runs any registered
solver (``solvers.registry.SOLVERS``).  ``solve`` and ``SOLVERS`` are also
importable from here.
"""
from .registry import SOLVERS, SolveResult, solve, solver_names

__all__ = ["SOLVERS", "SolveResult", "solve", "solver_names"]
