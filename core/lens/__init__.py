"""The lens-model zoo: one interface, exact and vectorised (float64 numpy).

>>> from core import lens
>>> m = lens.from_dict({"model": "equidistant", "image_size": [640, 640],
...                     "principal_point": [319.5, 319.5], "fov_deg": 185.0,
...                     "params": {"f": 200.0}})
>>> px, ok = m.project([[0.0, 0.0, 1.0]])
>>> px.tolist(), ok.tolist()
([[319.5, 319.5]], [True])

Models (``lens.MODELS``): equidistant, equisolid, stereographic,
orthographic, kannala_brandt, paper_poly, ucm, double_sphere, ocamcalib.
Each declares its parameters (``params_spec``: groups, bounds, vector
scales), its initialiser and preset, and the Jacobians of ``project``
beside its formulas, and registers itself (``@register``); the imports
below, in this order, fill ``MODELS`` (the zoo before ``io``, whose
``formats`` import some of it).  Other tools' lens files and the families
only they use: :mod:`core.lens.formats`.
"""
from __future__ import annotations

from core.lens.base import LensModel, LensSpecError, NumpyOps, Param, RadialLens

# the registration order: the zoo's modules, then io (whose formats import some of them)
# isort: off
from core.lens.classical import Equidistant, Equisolid, Orthographic, Stereographic
from core.lens.kannala_brandt import KannalaBrandt
from core.lens.ocamcalib import OCamCalib
from core.lens.paper import PaperPoly, c5_from
from core.lens.ucm import DoubleSphere, UnifiedCamera
from core.lens.io import from_dict, load, load_ocamcalib, load_opencv_fisheye, save, save_opencv_fisheye
# isort: on
from core.lens.presets import preset, preset_names
from core.lens.registry import MODELS, get_model, model_names, register, unregister

__all__ = [
    "LensModel", "RadialLens", "LensSpecError", "NumpyOps", "Param", "MODELS", "get_model", "model_names",
    "register", "unregister",
    "Equidistant", "Equisolid", "Stereographic", "Orthographic", "KannalaBrandt", "PaperPoly",
    "UnifiedCamera", "DoubleSphere", "OCamCalib", "c5_from",
    "preset", "preset_names", "from_dict", "load", "save", "load_ocamcalib", "load_opencv_fisheye", "save_opencv_fisheye",
]
