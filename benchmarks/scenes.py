"""The benchmark scenes of docs/scenes.md, as plain arrays every method consumes.

A :class:`Case` is one scene at one mesh: nodes (n, 2) [m], elements (m, 2), E, A, I (m,),
fixed (n, 3) bool, releases (m, 2) bool, loads (n, 3) [N, N, N m], the reported nodes, and
their reference displacements (k, 2) [m]:

* ``cantilever-tip``: L = 1, EI = 1, EA = 1e7, clamped at x = 0, dead tip force with
  PL^2/EI = 10; reference: the exact elastica at the tip (tests/reference.py, shooting method).
* ``end-moment``: the same cantilever, tip moment M = 2 * 2 pi EI/L (two full turns);
  reference: the exact circular arc at every node.
* ``finray-default``: the default Fin-Ray finger (docs/scenes.md §1), 0.8 N at node 2;
  reference: the converged mesh (docs/scenes.md §3), reported at C1..C4 and the tip.
* ``finray-simple``: the same with ``connection="simple"`` (pinned rib ends).
* ``finray-bank``: the scaling frame: ``copies`` default fingers side by side (pitch 60 mm),
  tips tied by one beam each, 0.8 N at node 2 of every finger.

Error of a run: max over the reported nodes of |d - d_ref|, divided by max |d_ref|
(d = (u, w)); for a single reported node this is docs/scenes.md §3's |u - u_ref| / |u_ref|.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import dataclass, field

import numpy as np

import finray_rs as fr

_TESTS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests")
if _TESTS not in sys.path:
    sys.path.insert(0, _TESTS)
import reference as exact  # noqa: E402  (tests/reference.py: numpy/scipy only)

SCENES = ("cantilever-tip", "end-moment", "finray-default", "finray-simple")
PL2_EI = 10.0
TURNS = 2.0
FINRAY_NODE = 2
FINRAY_FORCE = 0.8


@dataclass
class Case:
    scene: str
    mesh: int  # elements per segment
    nodes: np.ndarray
    elements: np.ndarray
    E: np.ndarray
    A: np.ndarray
    I: np.ndarray
    fixed: np.ndarray
    releases: np.ndarray
    loads: np.ndarray
    report: np.ndarray  # node indices
    reference: np.ndarray | None = None  # (k, 2) displacements [m]
    meta: dict = field(default_factory=dict)

    @property
    def n_elements(self) -> int:
        return len(self.elements)

    def model(self) -> fr.Model:
        return fr.Model(self.nodes, self.elements, E=self.E, A=self.A, I=self.I,
                        supports=self.fixed, releases=self.releases)

    def error(self, states: np.ndarray) -> float:
        """Relative displacement error of states (n, 3) against the reference."""
        d = np.asarray(states)[self.report, :2]
        ref = self.reference
        return float(np.max(np.linalg.norm(d - ref, axis=1)) / np.max(np.linalg.norm(ref, axis=1)))


def _cantilever(n_el: int):
    n = n_el + 1
    nodes = np.column_stack([np.linspace(0.0, 1.0, n), np.zeros(n)])
    elements = np.column_stack([np.arange(n_el), np.arange(1, n)])
    fixed = np.zeros((n, 3), bool)
    fixed[0] = True
    ones = np.ones(n_el)
    return nodes, elements, ones, 1e7 * ones, ones, fixed, np.zeros((n_el, 2), bool)


def cantilever_tip(mesh: int) -> Case:
    nodes, el, E, A, I, fixed, rel = _cantilever(mesh)
    loads = np.zeros((len(nodes), 3))
    loads[-1, 1] = -PL2_EI
    u, w, _ = exact.elastica_cantilever_tip(PL2_EI)
    return Case("cantilever-tip", mesh, nodes, el, E, A, I, fixed, rel, loads,
                np.array([len(nodes) - 1]), np.array([[u, w]]),
                {"reference": "exact elastica (shooting), PL^2/EI = 10"})


def end_moment(mesh: int) -> Case:
    nodes, el, E, A, I, fixed, rel = _cantilever(mesh)
    M = TURNS * 2.0 * math.pi
    loads = np.zeros((len(nodes), 3))
    loads[-1, 2] = M
    x = nodes[:, 0]
    R = 1.0 / M
    ref = np.column_stack([R * np.sin(M * x) - x, R * (1.0 - np.cos(M * x))])
    return Case("end-moment", mesh, nodes, el, E, A, I, fixed, rel, loads,
                np.arange(len(nodes)), ref, {"reference": "exact circular arc, two turns"})


def _finger_arrays(f: fr.FinRay):
    fixed = np.zeros((len(f.nodes), 3), bool)
    fixed[f.clamped] = True
    return f.nodes, f.elements, f.E, f.A, f.I, fixed, f.releases


def finray(mesh: int, connection: str = "rigid") -> Case:
    f = fr.FinRay(elems_per_segment=mesh, connection=connection)
    nodes, el, E, A, I, fixed, rel = _finger_arrays(f)
    loads = f.point_load(FINRAY_NODE, FINRAY_FORCE)
    report = np.array([f.node(i) for i in range(1, f.n_crossbeams + 2)])
    name = "finray-default" if connection == "rigid" else "finray-simple"
    return Case(name, mesh, nodes, el, E, A, I, fixed, rel, loads, report, None,
                {"connection": connection})


def finray_bank(copies: int, mesh: int = 4, pitch: float = 0.06) -> Case:
    """`copies` default fingers at x = k * pitch, tip k tied to tip k+1 by one beam element
    (the contact side's section), 0.8 N at node 2 of each: a connected frame of
    copies * (14 * mesh) + copies - 1 elements whose sparse factor grows linearly."""
    f = fr.FinRay(elems_per_segment=mesh)
    nodes0, el0, E0, A0, I0, fixed0, rel0 = _finger_arrays(f)
    n0 = len(nodes0)
    offs = np.arange(copies)
    nodes = np.concatenate([nodes0 + [k * pitch, 0.0] for k in offs])
    el = np.concatenate([el0 + k * n0 for k in offs])
    ties = np.column_stack([f.tip + offs[:-1] * n0, f.tip + offs[1:] * n0])
    el = np.concatenate([el, ties]) if copies > 1 else el
    nt = copies - 1
    E = np.concatenate([np.tile(E0, copies), np.full(nt, E0[0])])
    A = np.concatenate([np.tile(A0, copies), np.full(nt, A0[0])])
    I = np.concatenate([np.tile(I0, copies), np.full(nt, I0[0])])
    fixed = np.tile(fixed0, (copies, 1))
    rel = np.concatenate([np.tile(rel0, (copies, 1)), np.zeros((nt, 2), bool)])
    loads = np.tile(f.point_load(FINRAY_NODE, FINRAY_FORCE), (copies, 1))
    report = np.array([f.node(FINRAY_NODE) + k * n0 for k in offs])
    return Case("finray-bank", mesh, nodes, el, E, A, I, fixed, rel, loads, report, None,
                {"copies": copies})


def build(scene: str, mesh: int) -> Case:
    if scene == "cantilever-tip":
        return cantilever_tip(mesh)
    if scene == "end-moment":
        return end_moment(mesh)
    if scene == "finray-default":
        return finray(mesh, "rigid")
    if scene == "finray-simple":
        return finray(mesh, "simple")
    raise ValueError(f"unknown scene {scene!r}; use one of {SCENES}")


def converged_reference(scene: str, cache: str | None = None, start: int = 32,
                        rel_change: float = 1e-6, max_mesh: int = 1024) -> tuple[np.ndarray, dict]:
    """docs/scenes.md §3's converged reference of a Fin-Ray scene: double ``elems_per_segment``
    from ``start`` until the reported displacements change by less than ``rel_change``
    (relative to their max), solved by finray_rs at tol 1e-12. Cached as JSON in ``cache``."""
    if cache and os.path.exists(cache):
        with open(cache) as fh:
            data = json.load(fh)
        if scene in data:
            return np.array(data[scene]["reference"]), data[scene]["info"]
    prev = None
    mesh = start
    info = {}
    while True:
        case = build(scene, mesh)
        sol = case.model().solve(case.loads, increments=10, tol=1e-12, tol_disp=1e-12)
        d = sol.displacements[case.report, :2]
        if prev is not None:
            change = float(np.max(np.linalg.norm(d - prev, axis=1)) / np.max(np.linalg.norm(d, axis=1)))
            info = {"mesh": mesh, "change_from_half_mesh": change}
            if change < rel_change or mesh >= max_mesh:
                info["converged"] = change < rel_change
                break
        prev = d
        mesh *= 2
    if cache:
        data = {}
        if os.path.exists(cache):
            with open(cache) as fh:
                data = json.load(fh)
        data[scene] = {"reference": d.tolist(), "info": info}
        with open(cache, "w") as fh:
            json.dump(data, fh, indent=1)
    return d, info
