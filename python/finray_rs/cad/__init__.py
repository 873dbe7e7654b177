"""A finger you can print, and a finger drawn in CAD: export any frame's solid as DXF / SVG
outlines and an STL solid (mm), and build a model from a DXF or SVG of member centerlines.

Needs the ``cad`` extra (``pip install 'finray_rs[cad]'``: ezdxf, shapely, trimesh); without
it each function raises :class:`finray_rs.MissingDependencyError` saying so. See docs/export.md.
"""

from __future__ import annotations

from .drawing import (DanglingMemberError, DrawingError, DrawnFrame, OpenGeometryError, model_from_dxf,
                      model_from_svg)
from .export import FORMATS, export, solid_mesh, to_dxf, to_stl, to_svg
from .outline import GRID, Outline, frame_of, outline

__all__ = [
    "outline", "Outline", "frame_of", "GRID",
    "export", "to_dxf", "to_svg", "to_stl", "solid_mesh", "FORMATS",
    "model_from_dxf", "model_from_svg", "DrawnFrame", "DrawingError", "DanglingMemberError", "OpenGeometryError",
]
