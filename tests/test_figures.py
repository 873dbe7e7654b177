"""Every figure the commands write, rendered at the size and resolution it is written: no text
is clipped by the figure's edge and no two labels overlap."""

from __future__ import annotations

import itertools
import math
import pathlib
import sys

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import finray_rs as fr  # noqa: E402
from finray_rs import report  # noqa: E402
from finray_rs.study import paper_studies, sweep  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _hidden_tick_labels(fig) -> set:
    """ids of tick labels matplotlib does not draw (their tick lies outside the view)."""
    hidden = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            span = hi - lo
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                loc = tick.get_loc()
                if loc is None or not (lo - 1e-9 * span <= loc <= hi + 1e-9 * span):
                    hidden.update({id(tick.label1), id(tick.label2)})
    return hidden


def _texts(fig, dpi):
    """[(text artist, window extent)] of every text drawn on the figure at ``dpi``."""
    from matplotlib.text import Text

    fig.set_dpi(dpi)
    renderer = fig.canvas.get_renderer()
    fig.draw(renderer)
    hidden = _hidden_tick_labels(fig)
    out = []
    for t in fig.findobj(Text):
        if id(t) in hidden or not t.get_text().strip():
            continue
        if not all(a.get_visible() for a in _ancestors(t)):
            continue
        out.append((t, t.get_window_extent(renderer)))
    return out


def _ancestors(artist):
    """The artist and the Axes/legend it belongs to (a hidden axes hides its texts)."""
    chain = [artist]
    if artist.axes is not None:
        chain.append(artist.axes)
    return chain


def clipped_texts(fig, dpi=120, tol=1.0):
    """Texts whose extent leaves the figure (more than ``tol`` pixels)."""
    items = _texts(fig, dpi)
    W, H = fig.bbox.width, fig.bbox.height
    return [t.get_text() for t, b in items
            if b.x0 < -tol or b.y0 < -tol or b.x1 > W + tol or b.y1 > H + tol]


def overlapping_texts(fig, dpi=120, tol=1.0):
    """Pairs of texts whose extents overlap by more than ``tol`` pixels each way."""
    items = _texts(fig, dpi)
    bad = []
    for (ta, a), (tb, b) in itertools.combinations(items, 2):
        if min(a.x1, b.x1) - max(a.x0, b.x0) > tol and min(a.y1, b.y1) - max(a.y0, b.y0) > tol:
            bad.append((ta.get_text(), tb.get_text()))
    return bad


def _check(fig, dpi):
    assert clipped_texts(fig, dpi) == []
    assert overlapping_texts(fig, dpi) == []


def test_the_check_finds_a_clipped_and_an_overlapping_label():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3, 2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.set_ylabel("a very long y label that cannot fit in two inches of height")
    ax.text(0.5, 0.5, "one")
    ax.text(0.5, 0.5, "two")
    assert clipped_texts(fig)
    assert ("one", "two") in overlapping_texts(fig)


@pytest.fixture(scope="module")
def study():
    studies = paper_studies()
    designs = [p for variants in studies.values() for _, p in variants]
    flat = sweep(designs, (0.2, 0.4, 0.6, 0.8), elems_per_segment=2)
    results, k = {}, 0
    for name, variants in studies.items():
        results[name] = flat[k:k + len(variants)]
        k += len(variants)
    return studies, results


def test_study_shapes_figures(study):
    studies, results = study
    for name, variants in studies.items():
        _check(report.shapes_figure(name, variants, results[name], 2), 120)


def test_study_force_displacement_figure(study):
    _check(report.force_displacement_figure(*study, 2), 120)


def test_study_summary_figure(study):
    _check(report.summary_figure(*study, 2), 120)


def test_study_summary_without_allowable_forces():
    studies = {"crossbeams": paper_studies()["crossbeams"]}
    results = {"crossbeams": sweep([p for _, p in studies["crossbeams"]], (0.2, 0.4), elems_per_segment=2,
                                   allowable=False)}
    _check(report.summary_figure(studies, results, 2), 120)


def test_finray_main_figure():
    from finray_rs.cli import run_study
    from finray_rs.plotting import plot_study

    finger = fr.FinRay(elems_per_segment=2)
    st = run_study(finger, (0.2, 0.4, 0.6, 0.8))
    _check(plot_study(finger, st.solutions), 150)


def test_optimize_tradeoff_figure():
    from finray_rs._cli_commands import QUICK_GRID
    from finray_rs.figures import tradeoff_figure
    from finray_rs.optimize import optimize_grid

    res = optimize_grid(1.5, QUICK_GRID, node=2, force=0.4, elems_per_segment=2)
    fig = tradeoff_figure(res, 1.5, 2)
    _check(fig, 120)
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    labelled = [t for t in ax.get_yticklabels() if t.get_text() and lo <= t.get_position()[1] <= hi]
    assert len(labelled) >= 3  # a readable force axis, log or not


def test_frame_plot_and_docs_figure():
    model = fr.FinRay(elems_per_segment=2)
    sol = model.solve(2, 0.8)
    _check(fr.plot(model, sol, loads=model.point_load(2, 0.8), color_by="moment"), 120)
    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import make_finger_figure
    finally:
        sys.path.pop(0)
    _check(make_finger_figure.finger_figure(), 130)


def test_scene_figure_of_finray_solve():
    from finray_rs.figures import scene_figure
    from finray_rs.scene import load_scene, solve_scene

    results = solve_scene(load_scene(ROOT / "examples" / "design_variants.toml"))
    _check(scene_figure(results), 120)
