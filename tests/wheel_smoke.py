"""Smoke test of an installed wheel (``make wheel-test``; not collected by pytest).

Run by the venv the wheel was installed in, from outside the source tree, with no Rust
toolchain on PATH: the package imports from that venv (not the checkout), its compiled core is
the stable-ABI one, a solve agrees with the exact elastica of a cantilever, the ``finray``
command prints the version of the wheel it came from, and without the ``cad`` extra the export
says what to install. Exits non-zero on any failure.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def main(wheel: str) -> int:
    for tool in ("cargo", "rustc"):
        assert shutil.which(tool) is None, f"{tool} is on PATH: this would not prove a Rust-free install"
    import numpy as np

    import finray_rs as fr

    where = Path(fr.__file__).resolve()
    assert Path(sys.prefix).resolve() in where.parents, f"imported from {where}, not from the venv {sys.prefix}"
    core = Path(fr._core.__file__).name
    assert ".abi3." in core, f"the compiled core {core} is not the stable-ABI (abi3) build"
    version = Path(wheel).name.split("-")[1]
    assert fr.__version__ == version, (fr.__version__, wheel)

    # Cantilever, tip load P L^2 / EI = 1: the exact elastica (Bisshopp & Drucker) at the tip
    # is u/L = -0.05643, w/L = -0.30172, theta = -0.46135 rad; 32 elements are within 2e-4.
    n = 33
    nodes = np.column_stack([np.linspace(0.0, 1.0, n), np.zeros(n)])
    elements = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    beam = fr.Model(nodes, elements, E=1.0, A=1e7, I=1.0, supports={0: "clamped"})
    loads = np.zeros((n, 3))
    loads[-1] = (0.0, -1.0, 0.0)
    tip = beam.solve(loads, increments=10, tol=1e-8).displacements[-1]
    assert np.allclose(tip, [-0.05643, -0.30172, -0.46135], rtol=0, atol=2e-4), tip

    finger = fr.FinRay()
    sol = finger.solve(2, 0.8)  # the README's first example, which prints |d| = 11.498 mm at C2
    d = sol.displacement(finger.node(2)) * 1e3
    assert sol.stable and f"{d:.3f}" == "11.498", d

    exe = Path(sys.prefix) / "bin" / "finray"
    out = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == f"finray {version}", (out.returncode, out.stdout, out.stderr)

    # no extras installed: the cad functions and `finray export` say what to install
    from finray_rs import cad

    try:
        cad.outline(finger)
    except fr.MissingDependencyError as exc:
        assert "finray_rs[cad]" in str(exc), exc
    else:
        raise AssertionError("cad.outline worked without the cad extra: is shapely in the fresh venv?")
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([str(exe), "export", "finger.dxf"], capture_output=True, text=True, timeout=60, cwd=tmp)
    assert out.returncode == 1 and "finray_rs[cad]" in out.stderr and "Traceback" not in out.stderr, out.stderr
    print(f"wheel smoke test passed: {Path(wheel).name} in {sys.prefix} (Python {sys.version.split()[0]}), "
          f"core {core}, cantilever tip {np.round(tip, 5).tolist()}, FinRay C2 |d| = {d:.3f} mm, "
          f"{out.stdout.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
