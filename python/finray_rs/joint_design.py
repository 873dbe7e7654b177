"""Exact design sensitivities of the joint model's parameters (:class:`finray_rs.JointFinRay`).

Variables (:data:`JOINT_VARIABLES`):

* ``rigid_zones`` — ζ, the fraction of the geometric overlap made rigid at the rib junctions
  (and at the tip, unless ``tip_zone`` is given);
* ``tip_zone`` — ζ at the tip alone (needs ``tip_zone`` among the options);
* ``rigid_factor`` — the stiffness multiplier c of the rigid-zone elements (E·A, E·I, κGA × c);
* ``shear_factor`` — the shear coefficient κ of the Timoshenko elements (κGA of every element).

Each enters the beam model through fields the Rust sensitivity layer takes (``dX/dp`` per
node, ``dEA/dp``, ``dEI/dp``, ``d(κGA)/dp`` per element, ``rust/src/sensitivity``). With the
mesh topology fixed (the same zones present, the same element counts), the joint model is
*affine* in each of these parameters: a zone's length is ζ·h/(2 sin γ) and every node of a
segment sits at a fraction of the way that is linear in the two zone lengths, and the rigid
elements' rigidities are linear in c, every κGA in κ. So the field is the exact difference
quotient of two models built at p ± s (no truncation error; round-off ~1e-16·|X|/s), and the
affinity is checked at a third point: a parameter that is not affine (ν, a zone that appears
or vanishes) is a :class:`ModelError`, never a silently wrong field.

SI units; the quantities are those of :func:`evaluate_joint_design`.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from . import _core
from .errors import ModelError
from .joints import DEFAULT_RIGID_ZONES, JointFinRay

__all__ = ["JOINT_VARIABLES", "joint_fields", "evaluate_joint_design"]

#: the joint model's parameters that can be design variables
JOINT_VARIABLES = ("rigid_zones", "tip_zone", "rigid_factor", "shear_factor")

_DEFAULTS = {"rigid_zones": DEFAULT_RIGID_ZONES, "rigid_factor": 1e3, "shear_factor": 5.0 / 6.0}


def _arrays(j: JointFinRay):
    d = j.model.description()
    ga = d["shear"] if d["shear"] is not None else np.full(len(d["E"]), math.inf)
    return d["nodes"], d["E"] * d["A"], d["E"] * d["I"], ga, d["elements"], d["releases"]


def _value(options: dict, name: str) -> float:
    if name == "tip_zone":
        if options.get("tip_zone") is None:
            raise ModelError("tip_zone is a design variable only when it is given (it defaults to rigid_zones)")
        return float(options["tip_zone"])
    return float(options.get(name, _DEFAULTS[name]))


def joint_fields(variables: Sequence[str], **options):
    """The joint model at ``options`` (JointFinRay keyword arguments) and the design fields of
    ``variables``: ``(finger, fields)`` with ``fields = (dx (nv, n, 2), dea, dei, dga (nv, m))``
    per unit of each variable.

    Raises :class:`ModelError` for an unknown variable, a parameter at which the topology
    changes under a small change (a zone of length 0: ζ = 0 or a zone below ``MIN_ZONE``), or
    one that is not affine (the check at a third point)."""
    variables = list(variables)
    for v in variables:
        if v not in JOINT_VARIABLES:
            raise ModelError(f"unknown joint design variable {v!r}: use one of {JOINT_VARIABLES}")
    if len(set(variables)) != len(variables):
        raise ModelError(f"joint design variables repeat: {variables}")
    if "shear_factor" in variables and not options.get("timoshenko", True):
        raise ModelError("shear_factor is a design variable only of the Timoshenko model (timoshenko=True)")
    finger = JointFinRay(**options)
    x0, ea0, ei0, ga0, el0, rel0 = _arrays(finger)
    nv, n, m = len(variables), len(x0), len(ea0)
    dx, dea, dei, dga = np.zeros((nv, n, 2)), np.zeros((nv, m)), np.zeros((nv, m)), np.zeros((nv, m))
    for c, v in enumerate(variables):
        p0 = _value(options, v)
        if not p0 > 0:
            raise ModelError(f"{v} = {p0}: the derivative needs a positive value (at 0 the zones vanish)")
        s = 0.05 * p0
        at = {}
        for t in (-1.0, 1.0, 2.0):
            opts = dict(options)
            opts[v] = p0 + t * s
            if v == "rigid_zones" and options.get("tip_zone") is None:
                opts["tip_zone"] = None  # the tip follows ζ, as in the constructor
            at[t] = _arrays(JointFinRay(**opts))
            if at[t][0].shape != x0.shape or not np.array_equal(at[t][4], el0) or not np.array_equal(at[t][5], rel0):
                raise ModelError(f"the joint model's mesh changes near {v} = {p0:g}: no derivative there")
        for k, (q0, out) in enumerate(((x0, dx), (ea0, dea), (ei0, dei), (ga0, dga))):
            qm, qp, q2 = at[-1.0][k], at[1.0][k], at[2.0][k]
            if k == 3 and not np.all(np.isfinite(q0)):
                continue  # Euler–Bernoulli: no shear rigidity
            d = (qp - qm) / (2 * s)
            # affine: the central value and the third point lie on the same line
            scale = max(float(np.abs(q0).max()), 1e-300)
            if (np.abs(q0 - 0.5 * (qp + qm)).max() > 1e-12 * scale
                    or np.abs(q2 - (qp + s * d)).max() > 1e-12 * scale):
                raise ModelError(f"the joint model is not affine in {v} near {p0:g}: no exact field")  # pragma: no cover
            out[c] = d
    return finger, (dx, dea, dei, dga)


def evaluate_joint_design(variables: Sequence[str], *, node: int = 2, force: float = 0.4,
                          critical_node: int | None = None, max_force: float = 100.0, **options) -> dict:
    """The joint model's quantities with exact gradients in ``variables`` (JointFinRay options
    as keywords):

    * ``compliance`` |d|/F [m/N] of contact junction ``node`` under ``force`` [N] along +x and
      ``compliance_gradient`` (nv,); ``displacement`` (u, w, θ) and its Jacobian (3, nv);
    * with ``critical_node``: ``critical`` — the first critical point under a force at that
      junction (reference 1 N, up to ``max_force`` N, until |u| of the node reaches the
      height): ``force`` [N], ``kind``, ``gradient`` (nv,) [N per unit], ``refined``
      (bifurcations, see docs/optimization.md). Self-contact is not screened here (unlike
      :class:`finray_rs.gradient_opt.DesignEvaluator` on the plain model)."""
    finger, (dx, dea, dei, dga) = joint_fields(variables, **options)
    mdl = finger.model
    load = finger.point_load(node, force)
    r = _core.model_design_evaluate(mdl._core, list(variables), dx, dea, dei, dga, load, node=finger.node(node))
    d, jac = np.asarray(r["displacement"]), np.asarray(r["displacement_jacobian"])
    mag = float(np.hypot(d[0], d[1]))
    out = {"variables": list(variables), "finger": finger, "displacement": d, "displacement_jacobian": jac,
           "compliance": mag / force, "compliance_gradient": (d[0] * jac[0] + d[1] * jac[1]) / mag / force}
    if critical_node is not None:
        cn = finger.node(critical_node)
        c = _core.model_design_evaluate(mdl._core, list(variables), dx, dea, dei, dga,
                                        finger.point_load(critical_node, 1.0), critical=True,
                                        max_load_factor=max_force, watch=(3 * cn, finger.height))["critical"]
        out["critical"] = {"force": float(c["force"]), "kind": c["kind"], "found": bool(c["found"]),
                           "gradient": np.asarray(c["gradient"]), "refined": bool(c["refined"])}
    return out
