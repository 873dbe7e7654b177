"""The optional CAD dependencies (the ``cad`` extra): one check, one message."""

from __future__ import annotations

import importlib
from typing import Any

from ..errors import MissingDependencyError

CAD_HINT = "install finray_rs[cad] (pip install 'finray_rs[cad]': ezdxf, shapely >= 2.1, trimesh)"


def require(module: str, purpose: str) -> Any:
    """Import and return ``module``, or raise :class:`MissingDependencyError` naming what it is
    needed for and the extra that brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(f"{purpose} needs {module.split('.')[0]}, which is not installed: "
                                     f"{CAD_HINT}") from exc
