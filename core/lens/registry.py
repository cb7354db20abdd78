"""Name -> model class, for every model of the zoo."""
from __future__ import annotations

from core.lens.base import LensModel, LensSpecError
from core.lens.classical import Equidistant, Equisolid, Orthographic, Stereographic
from core.lens.kannala_brandt import KannalaBrandt
from core.lens.ocamcalib import OCamCalib
from core.lens.paper import PaperPoly
from core.lens.ucm import DoubleSphere, UnifiedCamera

MODELS: dict[str, type[LensModel]] = {
    cls.name: cls
    for cls in (Equidistant, Equisolid, Stereographic, Orthographic, KannalaBrandt,
                PaperPoly, UnifiedCamera, DoubleSphere, OCamCalib)
}


def model_names() -> list[str]:
    return list(MODELS)


def get_model(name: str) -> type[LensModel]:
    """The model class registered as ``name``; LensSpecError listing the valid ones."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise LensSpecError(f"unknown lens model {name!r}; valid: {', '.join(MODELS)}") from None
