"""The Dr.Jit array namespace for :meth:`LensModel._unproject_xp`.

The Mitsuba ``fisheye`` sensor evaluates a zoo model's own image-to-ray
formula through this namespace, traced into the render kernel (float32 in
the ``*_rgb`` variants).  ``dr`` is passed in (the ``drjit`` module that
:func:`scenes.plugin.register` imported after the LLVM set-up), so that this
module imports without Dr.Jit.
"""
from __future__ import annotations

import functools


@functools.lru_cache(maxsize=None)
def drjit_ops(dr):
    """The array namespace (``sqrt``, ``sin``, ..., ``select``) of :meth:`_unproject_xp` on Dr.Jit."""

    class DrJitOps:
        sqrt = staticmethod(dr.sqrt)
        sin = staticmethod(dr.sin)
        cos = staticmethod(dr.cos)
        atan2 = staticmethod(dr.atan2)
        abs = staticmethod(dr.abs)
        maximum = staticmethod(dr.maximum)
        minimum = staticmethod(dr.minimum)
        select = staticmethod(dr.select)

        @staticmethod
        def settled(new, old):  # a traced kernel has no early exit: the fixed count of iterations
            return False

        @staticmethod
        def asin(x):
            return dr.asin(dr.clip(x, -1.0, 1.0))

    return DrJitOps


def unproject_drjit(dr, model, u, v):
    """``(ray (x, y, z) unit, valid)`` for Dr.Jit float arrays of pixel coordinates,
    with the same FOV test as :meth:`LensModel.unproject`."""
    x, y, z, ok = model._unproject_xp(drjit_ops(dr), u, v)
    n = dr.sqrt(x * x + y * y + z * z)
    x, y, z = x / n, y / n, z / n
    theta = dr.atan2(dr.sqrt(x * x + y * y), z)
    ok = ok & (theta <= model.theta_max * (1 + 1e-6)) & dr.isfinite(n)
    return (x, y, z), ok
