"""Lens solvers: recover the lens from the images of straight lines.

``solvers.curves.CurveSet`` is the input; ``solvers.oracle`` builds it from
the truth; ``solvers.registry.solve(name, curves=...)`` runs any registered
solver (``solvers.registry.SOLVERS``).  ``solve`` and ``SOLVERS`` are also
importable from here (loaded on first use).
"""


def __getattr__(name):
    if name in ("solve", "SOLVERS", "SolveResult", "solver_names"):
        from . import registry

        return getattr(registry, name)
    raise AttributeError(f"module 'solvers' has no attribute {name!r}")
