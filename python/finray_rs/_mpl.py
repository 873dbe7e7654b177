"""matplotlib is optional (the ``plot`` extra): one check with one message for every figure."""

from __future__ import annotations

PLOT_HINT = ("figures need matplotlib, which is not installed: "
             "install finray_rs[plot] (pip install 'finray_rs[plot]') or pass --no-plot")


def require_matplotlib():
    """Import and return matplotlib (Agg backend), or raise ImportError with :data:`PLOT_HINT`."""
    try:
        import matplotlib
    except ImportError as exc:
        from .errors import MissingDependencyError

        raise MissingDependencyError(PLOT_HINT) from exc
    return matplotlib


def have_matplotlib() -> bool:
    """True when matplotlib can be imported."""
    try:
        require_matplotlib()
    except ImportError:
        return False
    return True
