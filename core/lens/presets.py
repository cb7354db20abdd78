"""Ground-truth lenses: one realistic member of every model family, sized so
that the ``fov/2`` cone fills 96 % of the shorter image side.

``preset("equisolid", image_size=(512, 512), fov_deg=185)`` is what scenes,
suites and tests mean by "the equisolid lens"; each class holds its own
(:meth:`core.lens.base.LensModel.preset`), this is the lookup by name.
"""
from __future__ import annotations

from core.lens.base import LensModel
from core.lens.registry import MODELS, get_model


def preset(name: str, image_size=(1024, 1024), fov_deg: float = 185.0, principal_point=None) -> LensModel:
    """A ground-truth lens of family ``name`` whose image circle fills the image."""
    return get_model(name).preset(image_size, fov_deg, principal_point)


def preset_names() -> list[str]:
    return list(MODELS)


__all__ = ["preset", "preset_names"]
