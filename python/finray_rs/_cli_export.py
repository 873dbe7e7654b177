"""``finray export``: write a finger as files to print or machine it from (DXF and SVG outlines,
an STL solid; mm). The finger is given by options (mm, deg) or by the first finger of a scene
file. Needs the ``cad`` extra."""

from __future__ import annotations

import math
import os
from argparse import Namespace

__all__ = ["add_export", "export_command"]

_EXAMPLES = """examples:
  finray export finger.dxf finger.svg finger.stl        the paper's finger, 1 mm members
  finray export rib3.stl --crossbeams 3 --h 1.2 --top-angle 30
  finray export f.dxf --scene examples/design_variants.toml   the scene's first finger
  finray export optimum.stl --crossbeams 2 --top-angle 40 --inclination -10 --h 0.8
                                 the optimum of `finray optimize` (README), 0.8 mm members
"""


def add_export(sub) -> None:
    """Register ``finray export`` on the subparsers ``sub``."""
    import argparse

    from ._cli_args import bounded_int, finite_float, positive_float

    p = sub.add_parser(
        "export", help="write a finger as DXF / SVG outlines and an STL solid (mm)",
        description="Write a finger's printable shape: the outline of its members (thickness h) as DXF "
        "(with the centerlines and supports) and SVG, and the outline extruded by the width b as a "
        "watertight STL; all in mm. The format follows each file's suffix. See docs/export.md.",
        epilog=_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", metavar="FILE", help="output files: .dxf, .svg or .stl")
    p.add_argument("--scene", default=None, metavar="SCENE", help="take the first finger of a scene file")
    p.add_argument("--crossbeams", type=bounded_int(1, 50), default=None, metavar="K", help="ribs (default 4)")
    p.add_argument("--height", type=positive_float, default=None, metavar="MM", help="tip height [mm] (default 72)")
    p.add_argument("--width", type=positive_float, default=None, metavar="MM",
                   help="base width [mm] (default 40); or --top-angle")
    p.add_argument("--top-angle", type=positive_float, default=None, metavar="DEG", help="tip angle [deg]")
    p.add_argument("--inclination", type=finite_float, default=None, metavar="DEG", help="rib angle [deg] (default 0)")
    p.add_argument("--connection", choices=("rigid", "simple"), default=None, help="rib joints (default rigid)")
    p.add_argument("--h", type=positive_float, default=None, metavar="MM", help="member thickness [mm] (default 1)")
    p.add_argument("--h-ribs", type=positive_float, default=None, metavar="MM",
                   help="rib thickness [mm] (default: --h; the sides keep --h)")
    p.add_argument("--b", type=positive_float, default=None, metavar="MM",
                   help="out-of-plane width [mm], the STL's depth (default 20)")


_FINGER_OPTIONS = ("crossbeams", "height", "width", "top_angle", "inclination", "connection", "h", "h_ribs", "b")


def _finger_kwargs(args: Namespace) -> dict:
    """FinRay keyword arguments (SI, radians) from the options (mm, deg); unset ones keep
    FinRay's defaults."""
    kw: dict = {}
    if args.crossbeams is not None:
        kw["n_crossbeams"] = args.crossbeams
    for name in ("height", "width", "b"):
        if getattr(args, name) is not None:
            kw[name] = getattr(args, name) / 1e3
    if args.top_angle is not None:
        kw["top_angle"] = math.radians(args.top_angle)
    if args.inclination is not None:
        kw["inclination"] = math.radians(args.inclination)
    if args.connection is not None:
        kw["connection"] = args.connection
    h = 1.0 if args.h is None else args.h
    if args.h_ribs is not None:
        kw["h"] = {"contact": h / 1e3, "back": h / 1e3, "ribs": args.h_ribs / 1e3}
    elif args.h is not None:
        kw["h"] = h / 1e3
    return kw


def export_command(args: Namespace) -> int:
    """Run ``finray export``; 0 on success, 1 with a message on a bad finger or file."""
    from ._cli_commands import error
    from .errors import FinRayError
    from .finray import FinRay

    try:
        from .cad import export, outline

        if args.scene is not None:
            given = [name for name in _FINGER_OPTIONS if getattr(args, name) is not None]
            if given:
                return error(f"--scene gives the finger: leave out --{given[0].replace('_', '-')}")
            from .scene import load_scene

            finger = FinRay(**load_scene(args.scene).fingers[0].params)
        else:
            finger = FinRay(**_finger_kwargs(args))
        shape = outline(finger)
        written = export(shape, *args.files)
    except FinRayError as exc:
        return error(str(exc))
    except OSError as exc:
        return error(str(exc))
    x0, y0, x1, y1 = shape.bounds()
    print(f"{finger!r}\noutline {1e3 * (x1 - x0):.3f} x {1e3 * (y1 - y0):.3f} mm, area {1e6 * shape.area:.3f} mm^2, "
          f"{sum(len(h) for _, h in shape.polygons)} holes")
    for path in written:
        print(f"wrote {os.path.abspath(path)}")
    return 0
