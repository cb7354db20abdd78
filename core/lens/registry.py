"""Name -> model class, for every model of the zoo.

A model joins with the class decorator :func:`register` in its own module
(``core/lens/__init__.py`` imports the zoo's modules once, in the order of
:data:`MODELS`); :func:`unregister` takes one out again (for tests of a
temporary model).
"""
from __future__ import annotations

from core.lens.base import LensModel, LensSpecError

MODELS: dict[str, type[LensModel]] = {}


def register(cls: type[LensModel]) -> type[LensModel]:
    """Class decorator: add a :class:`LensModel` subclass to :data:`MODELS` under ``cls.name``.

    Raises
    ------
    LensSpecError
        If the class has no name, or another class holds it.
    """
    if not (isinstance(cls, type) and issubclass(cls, LensModel)) or not cls.name:
        raise LensSpecError(f"register needs a named LensModel subclass, got {cls!r}")
    if MODELS.get(cls.name, cls) is not cls:
        raise LensSpecError(f"lens model {cls.name!r} is already registered ({MODELS[cls.name].__qualname__})")
    MODELS[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove the model registered as ``name`` (no-op when absent)."""
    MODELS.pop(name, None)


def model_names() -> list[str]:
    return list(MODELS)


def get_model(name: str) -> type[LensModel]:
    """The model class registered as ``name``; LensSpecError listing the valid ones."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise LensSpecError(f"unknown lens model {name!r}; valid: {', '.join(MODELS)}") from None
