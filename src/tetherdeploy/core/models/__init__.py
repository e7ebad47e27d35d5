"""The dynamics models, one file each, and their one registry.

Every model is a :class:`~tetherdeploy.core.models.protocol.Model` (its states, its
compiled right-hand side, its :class:`~tetherdeploy.core.models.protocol.Capabilities`
and hooks); :data:`REGISTRY` lists them by name, in the order the docs and the command
line show them. Adding a model is one file here and one line in :data:`_MODULES`
(docs/adding-a-model.md).

The registry is built on first use: importing a model module (or the protocol) does
not import them all.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["NAMES", "REGISTRY", "get_model", "models"]

#: The module of each model, in the registry's order (``module.MODEL`` is the model).
_MODULES = ("rigid", "elastic", "cartesian", "elastic_reel", "beads", "payout")

_built: dict = {}


def _registry() -> dict:
    if not _built:
        for module in _MODULES:
            model = importlib.import_module(f"{__name__}.{module}").MODEL
            _built[model.name] = model
    return _built


def models() -> tuple:
    """Return every registered model, in the registry's order."""
    return tuple(_registry().values())


def get_model(name: str):
    """Return the model called ``name``.

    Raises
    ------
    KeyError
        For a name not in :data:`NAMES`.
    """
    return _registry()[name]


def __getattr__(name: str) -> Any:
    # REGISTRY (name -> Model) and NAMES (the names), built on first access.
    if name == "REGISTRY":
        return dict(_registry())
    if name == "NAMES":
        return tuple(_registry())
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
