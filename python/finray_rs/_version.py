"""The installed distribution's version (``finray_rs.__version__``), from its metadata."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__: str = version("finray_rs")
except PackageNotFoundError:  # not installed (e.g. the source tree on sys.path)
    from ._core import __version__  # the crate's version, the same number
