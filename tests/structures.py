"""Test structures shared by the path-following test modules: polyline frames, Lee's frame,
circular arches, the cantilever column, point loads (docs/scenes.md section 2)."""

from __future__ import annotations

import math

import numpy as np

import finray_rs as fr


def polyline(points, counts):
    """Nodes (k, 2) and elements (k-1, 2) of ``counts[i]`` equal elements from points[i]
    to points[i+1]."""
    nodes = [np.asarray(points[0], float)]
    for (a, b), k in zip(zip(points[:-1], points[1:]), counts):
        a, b = np.asarray(a, float), np.asarray(b, float)
        for i in range(1, k + 1):
            nodes.append(a + (b - a) * i / k)
    nodes = np.array(nodes)
    elems = np.column_stack([np.arange(len(nodes) - 1), np.arange(1, len(nodes))])
    return nodes, elems


def point_load(model, node, f):
    """(n, 3) nodal loads with ``f`` = (fx, fy, m) at ``node``."""
    loads = np.zeros((model.n_nodes, 3))
    loads[node] = f
    return loads


def lee_frame(n=2):
    """Lee's frame: E = 720, A = 6, I = 2, legs of 120, pinned at both ends, load at 24
    from the corner; ``n`` elements per 24. Returns (model, loaded node)."""
    nodes, elems = polyline([(0, 0), (0, 120), (24, 120), (120, 120)], [5 * n, n, 4 * n])
    m = fr.Model(nodes, elems, E=720.0, A=6.0, I=2.0,
                 supports={0: "pinned", len(nodes) - 1: "pinned"})
    return m, 6 * n


def shallow_arch(n=40, half_deg=5.0, thick=0.5):
    """Pinned-pinned circular arch R = 100, E = 1e6, b = 1; returns (model, crown node n/2)."""
    a = math.radians(half_deg)
    t = np.pi / 2 + a - 2 * a * np.arange(n + 1) / n
    nodes = np.column_stack([100 * np.cos(t), 100 * np.sin(t)])
    elems = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    m = fr.Model(nodes, elems, E=1e6, A=thick, I=thick**3 / 12,
                 supports={0: "pinned", n: "pinned"})
    return m, n // 2


def column(n, EI=1.0):
    """Cantilever column along +x, L = 1, EA = 1e7, clamped at x = 0."""
    nodes, elems = polyline([(0, 0), (1, 0)], [n])
    return fr.Model(nodes, elems, E=1.0, A=1e7, I=EI, supports={0: "clamped"})
