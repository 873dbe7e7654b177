"""Type checks: the compiled module matches its stub (stubtest), and the package type-checks
(mypy, configured in pyproject.toml). Skipped when mypy is not installed (``make test``
installs it)."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

import pytest

pytest.importorskip("mypy")

ROOT = pathlib.Path(__file__).resolve().parents[1]

# Modules allowed a number of known mypy errors (none now: the package type-checks clean).
KNOWN: dict[str, int] = {}


def test_the_stub_matches_the_compiled_module():
    proc = subprocess.run([sys.executable, "-m", "mypy.stubtest", "finray_rs._core"], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_reports_no_new_errors():
    proc = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental"], capture_output=True, text=True,
                          cwd=ROOT, timeout=600)
    errors: dict[str, int] = {}
    for line in proc.stdout.splitlines():
        m = re.match(r"^(\S+?\.pyi?):\d+: error:", line)
        if m:
            errors[m.group(1)] = errors.get(m.group(1), 0) + 1
    assert errors or proc.returncode == 0, proc.stdout + proc.stderr
    for path, n in errors.items():
        assert n <= KNOWN.get(path, 0), f"{path}: {n} mypy errors\n{proc.stdout}"
