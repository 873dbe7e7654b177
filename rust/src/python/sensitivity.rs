//! Binding of the design sensitivities (`crate::sensitivity`): one call evaluates a Fin-Ray
//! design (values of its continuous variables) — compliance at a loaded contact junction,
//! the first critical load at each requested junction, the material volume — with exact
//! gradients. Thin: the Python layer (`finray_rs.gradient_opt`) shapes the problem.

use std::time::Instant;

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::to_py_err;
use crate::error::Error;
use crate::finray::{Connection, FinRayParams, MemberValues};
use crate::model::Model;
use crate::sensitivity::finray_design::{DesignValues, FinRayDesign, Variable};
use crate::sensitivity::quantities::{
    critical_load_gradient, first_critical_point, magnitude_sensitivity, node_sensitivity,
    solve_state, Adjoint,
};
use crate::sensitivity::selfcontact::{
    self_contact_bracket, self_contact_load, GapFunction, GapKind,
};
use crate::sensitivity::DesignField;

fn err(py: Python<'_>, e: Error) -> PyErr {
    to_py_err(py, &e, None, None)
}

fn params(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<FinRayParams> {
    let def = FinRayParams::default();
    let f = |k: &str, v: f64| -> PyResult<f64> { d.get_item(k)?.map_or(Ok(v), |x| x.extract()) };
    let u =
        |k: &str, v: usize| -> PyResult<usize> { d.get_item(k)?.map_or(Ok(v), |x| x.extract()) };
    let mv = |k: &str, v: f64| -> PyResult<MemberValues> {
        Ok(MemberValues {
            contact: f(&format!("{k}_contact"), v)?,
            back: f(&format!("{k}_back"), v)?,
            ribs: f(&format!("{k}_ribs"), v)?,
        })
    };
    let connection = match d.get_item("connection")? {
        None => def.connection,
        Some(v) => match v.extract::<String>()?.as_str() {
            "rigid" => Connection::Rigid,
            "simple" => Connection::Simple,
            o => {
                return Err(err(
                    py,
                    Error::InvalidInput(format!(
                        "connection must be \"rigid\" or \"simple\", got {o:?}"
                    )),
                ))
            }
        },
    };
    Ok(FinRayParams {
        height: f("height", def.height)?,
        width: None,
        top_angle: Some(f("top_angle", 0.5)?),
        n_crossbeams: u("n_crossbeams", def.n_crossbeams)?,
        inclination: 0.0,
        connection,
        e: mv("E", def.e.contact)?,
        b: mv("b", def.b.contact)?,
        h: MemberValues::uniform(def.h.contact),
        elems_per_segment: u("elems_per_segment", def.elems_per_segment)?,
        segment_elems: match d.get_item("segment_elems")? {
            Some(v) if !v.is_none() => v.extract()?,
            _ => Vec::new(),
        },
    })
}

fn values(design: &FinRayDesign, d: &Bound<'_, PyDict>) -> PyResult<DesignValues> {
    let mut v = design.initial_values();
    let f = |k: &str, x: f64| -> PyResult<f64> { d.get_item(k)?.map_or(Ok(x), |o| o.extract()) };
    let l = |k: &str, x: &[f64]| -> PyResult<Vec<f64>> {
        d.get_item(k)?.map_or(Ok(x.to_vec()), |o| o.extract())
    };
    v.h_contact = f("h_contact", v.h_contact)?;
    v.h_back = f("h_back", v.h_back)?;
    v.h_ribs = l("h_ribs", &v.h_ribs)?;
    v.rib_heights = l("rib_heights", &v.rib_heights)?;
    v.top_angle = f("top_angle", v.top_angle)?;
    v.inclination = f("inclination", v.inclination)?;
    Ok(v)
}

/// Material volume Σ A_e L0_e [m³] and its gradient for each field (dA = dEA/E).
fn volume(model: &Model, e: &[f64], fields: &[DesignField]) -> (f64, Vec<f64>) {
    let mut vol = 0.0;
    let mut grad = vec![0.0; fields.len()];
    for (k, el) in model.elements().iter().enumerate() {
        let a = el.section.ea / e[k];
        let g = &el.geometry;
        vol += a * g.l0;
        let [n1, n2] = el.nodes;
        for (gi, f) in grad.iter_mut().zip(fields) {
            let ddx = f.dx[n2][0] - f.dx[n1][0];
            let ddy = f.dx[n2][1] - f.dx[n1][1];
            let dl = (g.dx0 * ddx + g.dy0 * ddy) / g.l0;
            *gi += f.dea[k] / e[k] * g.l0 + a * dl;
        }
    }
    (vol, grad)
}

/// Evaluate a Fin-Ray design with exact gradients (see `finray_rs.gradient_opt`).
///
/// `params`: fixed data (height, n_crossbeams, connection, E_/b_ + contact/back/ribs,
/// elems_per_segment, segment_elems); `values`: h_contact, h_back, h_ribs (k), rib_heights
/// (k), top_angle, inclination (SI); `variables`: names of the gradient's columns
/// (h_contact, h_back, h_rib<j>, y_rib<j>, top_angle, inclination); `load_node`: contact
/// junction i of the compliance under `force` [N] along +x (0: none); `critical_nodes`:
/// junctions whose first critical load (reference 1 N, up to `max_force` N, until |u| of the
/// node reaches the height) is wanted. `full_jacobian`: also the Jacobian of the node's
/// (u, w, θ) (three adjoint solves; false: the compliance's gradient alone, one solve).
#[pyfunction]
#[pyo3(signature = (params, values, variables, load_node, force, critical_nodes, max_force=100.0, critical_tol=1e-12, full_jacobian=true))]
#[allow(clippy::too_many_arguments)]
fn finray_design_evaluate<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    values: &Bound<'py, PyDict>,
    variables: Vec<String>,
    load_node: usize,
    force: f64,
    critical_nodes: Vec<usize>,
    max_force: f64,
    critical_tol: f64,
    full_jacobian: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = self::params(py, params)?;
    let design = FinRayDesign::new(&p).map_err(|e| err(py, e))?;
    let v = self::values(&design, values)?;
    let k = design.n_crossbeams();
    let vars: Vec<Variable> = variables
        .iter()
        .map(|n| Variable::parse(n, k))
        .collect::<Result<_, _>>()
        .map_err(|e| err(py, e))?;
    for &i in critical_nodes.iter().chain(std::iter::once(&load_node)) {
        if i > k + 1 {
            return Err(err(
                py,
                Error::InvalidInput(format!(
                    "contact junction {i} does not exist (0..{})",
                    k + 1
                )),
            ));
        }
    }
    if !(force.is_finite() && force > 0.0 && max_force.is_finite() && max_force > 0.0) {
        return Err(err(
            py,
            Error::InvalidInput(format!(
                "force ({force}) and max_force ({max_force}) must be finite and > 0 N"
            )),
        ));
    }
    struct Crit {
        node: usize,
        found: bool,
        force: f64,
        kind: &'static str,
        gradient: Vec<f64>,
        breaking: Vec<f64>,
        /// the load factor as located on the path (`force` is refined at a bifurcation)
        located: f64,
        refined: bool,
        refinement_iterations: usize,
        /// (load factor, gradient, kind)
        self_contact: Option<(f64, Vec<f64>, &'static str)>,
    }
    type Out = (
        crate::finray::FinRayMesh,
        (f64, Vec<f64>),
        Option<([f64; 3], Option<Vec<[f64; 3]>>, f64, Vec<f64>)>,
        Vec<Crit>,
        [f64; 4],
    );
    let run = || -> Result<Out, Error> {
        let mesh = design.mesh(&v)?;
        let model = Model::new(mesh.model_spec())?;
        let fields = design.fields(&v, &vars)?;
        let vol = volume(&model, &mesh.e, &fields);
        let mut times = [0.0; 4];
        let load = |i: usize, f: f64| {
            let mut r = vec![0.0; model.n_dofs()];
            r[3 * mesh.contact_junctions[i]] = f;
            r
        };
        let disp = if load_node > 0 {
            let t = Instant::now();
            let state = solve_state(&model, &load(load_node, force))?;
            times[0] = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let mut adj = Adjoint::new(&model, &state)?;
            times[3] = t.elapsed().as_secs_f64();
            let node = mesh.contact_junctions[load_node];
            let (value, jac, mag, g) = if full_jacobian {
                let ns = node_sensitivity(&mut adj, node, &fields)?;
                let (mag, g) = ns.magnitude();
                (ns.value, Some(ns.gradient), mag, g)
            } else {
                let (mag, g) = magnitude_sensitivity(&mut adj, node, &fields)?;
                let st = adj.state();
                (
                    [st[3 * node], st[3 * node + 1], st[3 * node + 2]],
                    None,
                    mag,
                    g,
                )
            };
            times[1] = t.elapsed().as_secs_f64();
            Some((
                value,
                jac,
                mag / force,
                g.iter().map(|x| x / force).collect(),
            ))
        } else {
            None
        };
        let thickness: Vec<f64> = mesh
            .area
            .iter()
            .zip(&mesh.inertia)
            .map(|(a, i)| (12.0 * i / a).sqrt())
            .collect();
        let gapf = GapFunction::new(&model, &thickness, Some(0.0));
        let t = Instant::now();
        let mut crits = Vec::new();
        for &i in &critical_nodes {
            let node = mesh.contact_junctions[i];
            let f = load(i, 1.0);
            let (cp, trace) = first_critical_point(
                &model,
                &f,
                max_force,
                Some((3 * node, p.height)),
                critical_tol,
            )?;
            // the first self-contact on the rising, stable part of the path before the
            // critical point (as FinRay.max_allowable_force screens it), as a bracket
            let lam_c = cp.as_ref().map_or(f64::INFINITY, |c| c.load_factor);
            let mut sc = None;
            let path = &trace.path;
            if let Some((s, hi)) = self_contact_bracket(&model, &gapf, path, cp.as_ref(), lam_c) {
                let r = self_contact_load(
                    &model,
                    &f,
                    &gapf,
                    path.load_factors[s - 1],
                    &path.states[s - 1],
                    hi,
                    &fields,
                )?;
                let kind = match r.kind {
                    GapKind::Members { .. } => "members",
                    GapKind::BelowBase { .. } => "below-base",
                };
                sc = Some((r.load_factor, r.gradient, kind));
            }
            let mut c = Crit {
                node: i,
                found: cp.is_some(),
                force: lam_c,
                kind: "none",
                gradient: vec![f64::NAN; vars.len()],
                breaking: vec![f64::NAN; vars.len()],
                located: lam_c,
                refined: false,
                refinement_iterations: 0,
                self_contact: sc,
            };
            if let Some(cp) = cp {
                // the traced path's du/dλ across the critical point picks the primary branch
                let st = cp.step.min(path.states.len().saturating_sub(2));
                let hint: Option<Vec<f64>> = (path.states.len() >= 2).then(|| {
                    let dl = path.load_factors[st + 1] - path.load_factors[st];
                    path.states[st + 1]
                        .iter()
                        .zip(&path.states[st])
                        .map(|(a, b)| (a - b) / dl)
                        .collect()
                });
                let s = critical_load_gradient(&model, &f, &cp, &fields, hint.as_deref())?;
                c.kind = s.kind.as_str();
                c.force = s.load_factor;
                c.refined = s.refined;
                c.refinement_iterations = s.refinement_iterations;
                c.gradient = s.gradient;
                c.breaking = s.symmetry_breaking;
            }
            crits.push(c);
        }
        times[2] = t.elapsed().as_secs_f64();
        Ok((mesh, vol, disp, crits, times))
    };
    let (mesh, vol, disp, crits, times) = py.detach(run).map_err(|e| err(py, e))?;
    let out = PyDict::new(py);
    let nv = vars.len();
    out.set_item("variables", PyList::new(py, vars.iter().map(|v| v.name()))?)?;
    let nn = mesh.nodes.len();
    let shape =
        |e: numpy::ndarray::ShapeError| pyo3::exceptions::PyRuntimeError::new_err(e.to_string());
    out.set_item(
        "nodes",
        Array2::from_shape_vec((nn, 2), mesh.nodes.concat())
            .map_err(shape)?
            .into_pyarray(py),
    )?;
    out.set_item("width", mesh.width)?;
    out.set_item("volume", vol.0)?;
    out.set_item("volume_gradient", Array1::from_vec(vol.1).into_pyarray(py))?;
    if let Some((value, grad, c, cg)) = disp {
        out.set_item(
            "displacement",
            Array1::from_vec(value.to_vec()).into_pyarray(py),
        )?;
        if let Some(grad) = grad {
            out.set_item(
                "displacement_jacobian",
                Array2::from_shape_fn((3, nv), |(r, j)| grad[j][r]).into_pyarray(py),
            )?;
        }
        out.set_item("compliance", c)?;
        out.set_item("compliance_gradient", Array1::from_vec(cg).into_pyarray(py))?;
    }
    let list = PyList::empty(py);
    for c in crits {
        let d = PyDict::new(py);
        d.set_item("node", c.node)?;
        d.set_item("found", c.found)?;
        d.set_item("force", c.force)?;
        d.set_item("located_force", c.located)?;
        d.set_item("refined", c.refined)?;
        d.set_item("refinement_iterations", c.refinement_iterations)?;
        d.set_item("kind", c.kind)?;
        d.set_item("gradient", Array1::from_vec(c.gradient).into_pyarray(py))?;
        d.set_item(
            "symmetry_breaking",
            Array1::from_vec(c.breaking).into_pyarray(py),
        )?;
        match c.self_contact {
            None => d.set_item("self_contact", py.None())?,
            Some((lam, g, kind)) => {
                let sd = PyDict::new(py);
                sd.set_item("force", lam)?;
                sd.set_item("gradient", Array1::from_vec(g).into_pyarray(py))?;
                sd.set_item("kind", kind)?;
                d.set_item("self_contact", sd)?;
            }
        }
        list.append(d)?;
    }
    out.set_item("critical", list)?;
    out.set_item("time_solve", times[0])?;
    out.set_item("time_adjoint", times[1])?;
    out.set_item("time_adjoint_factorization", times[3])?;
    out.set_item("time_critical", times[2])?;
    Ok(out)
}

/// Design fields (nv variables) from arrays: `dx` (nv, n, 2) [m per unit], `dea`, `dei`,
/// `dga` (nv, m) [N, N·m², N per unit].
fn fields_from_arrays(
    model: &Model,
    names: &[String],
    dx: &PyReadonlyArray3<'_, f64>,
    dea: &PyReadonlyArray2<'_, f64>,
    dei: &PyReadonlyArray2<'_, f64>,
    dga: &PyReadonlyArray2<'_, f64>,
) -> Result<Vec<DesignField>, Error> {
    let (dx, dea, dei, dga) = (
        dx.as_array(),
        dea.as_array(),
        dei.as_array(),
        dga.as_array(),
    );
    let (nv, n, m) = (names.len(), model.n_nodes(), model.n_elements());
    if dx.shape() != [nv, n, 2]
        || [dea.shape(), dei.shape(), dga.shape()]
            .iter()
            .any(|s| *s != [nv, m])
    {
        return Err(Error::InvalidInput(format!(
            "design fields of {nv} variables need dx ({nv}, {n}, 2) and dea, dei, dga ({nv}, {m}); got {:?}, {:?}, {:?}, {:?}",
            dx.shape(),
            dea.shape(),
            dei.shape(),
            dga.shape()
        )));
    }
    let fields: Vec<DesignField> = names
        .iter()
        .enumerate()
        .map(|(v, name)| {
            let mut f = DesignField::zero(name, n, m);
            for (i, d) in f.dx.iter_mut().enumerate() {
                *d = [dx[[v, i, 0]], dx[[v, i, 1]]];
            }
            for k in 0..m {
                f.dea[k] = dea[[v, k]];
                f.dei[k] = dei[[v, k]];
                f.dga[k] = dga[[v, k]];
            }
            f
        })
        .collect();
    for f in &fields {
        f.check(model)?;
    }
    Ok(fields)
}

/// Design sensitivities of any model (`finray_rs.joint_design` builds the fields of the
/// joint model's parameters).
///
/// `names`, `dx` (nv, n, 2), `dea`, `dei`, `dga` (nv, m): the design fields (derivatives of
/// node coordinates, EA, EI and κGA per unit of each variable); `load` (n, 3): the dead load.
/// `node`: the node whose displacement (u, w, θ) under `load` and its Jacobian (3, nv) are
/// wanted (load control to λ = 1, tight tolerances). `critical`: also the first critical
/// point on the arc-length path of `load` (first step 0.1, up to `max_load_factor`, until
/// |u| of global dof `watch[0]` reaches `watch[1]`) and the gradient of its load factor.
#[pyfunction]
#[pyo3(signature = (model, names, dx, dea, dei, dga, load, node=None, critical=false, max_load_factor=100.0, watch=None, critical_tol=1e-12))]
#[allow(clippy::too_many_arguments)]
fn model_design_evaluate<'py>(
    py: Python<'py>,
    model: PyRef<'py, super::PyModel>,
    names: Vec<String>,
    dx: PyReadonlyArray3<'py, f64>,
    dea: PyReadonlyArray2<'py, f64>,
    dei: PyReadonlyArray2<'py, f64>,
    dga: PyReadonlyArray2<'py, f64>,
    load: PyReadonlyArray2<'py, f64>,
    node: Option<usize>,
    critical: bool,
    max_load_factor: f64,
    watch: Option<(usize, f64)>,
    critical_tol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let model: &Model = &model.inner;
    let fields =
        fields_from_arrays(model, &names, &dx, &dea, &dei, &dga).map_err(|e| err(py, e))?;
    let fref = super::checked_state(py, model, &load)?;
    if let Some(i) = node.filter(|&i| i >= model.n_nodes()) {
        return Err(err(
            py,
            Error::InvalidInput(format!(
                "node {i} does not exist ({} nodes)",
                model.n_nodes()
            )),
        ));
    }
    if !(max_load_factor.is_finite() && max_load_factor > 0.0) {
        return Err(err(
            py,
            Error::InvalidInput(format!(
                "max_load_factor must be finite and > 0, got {max_load_factor}"
            )),
        ));
    }
    type Disp = Option<([f64; 3], Vec<[f64; 3]>)>;
    type Crit = Option<(
        Option<crate::sensitivity::quantities::CriticalSensitivity>,
        f64,
    )>;
    let run = || -> Result<(Disp, Crit, [f64; 2]), Error> {
        let mut times = [0.0; 2];
        let disp = match node {
            Some(i) => {
                let t = Instant::now();
                let state = solve_state(model, &fref)?;
                let mut adj = Adjoint::new(model, &state)?;
                let ns = node_sensitivity(&mut adj, i, &fields)?;
                times[0] = t.elapsed().as_secs_f64();
                Some((ns.value, ns.gradient))
            }
            None => None,
        };
        let crit = if critical {
            let t = Instant::now();
            let (cp, trace) =
                first_critical_point(model, &fref, max_load_factor, watch, critical_tol)?;
            let out = match cp {
                None => (None, f64::INFINITY),
                Some(cp) => {
                    let path = &trace.path;
                    let st = cp.step.min(path.states.len().saturating_sub(2));
                    let hint: Option<Vec<f64>> = (path.states.len() >= 2).then(|| {
                        let dl = path.load_factors[st + 1] - path.load_factors[st];
                        path.states[st + 1]
                            .iter()
                            .zip(&path.states[st])
                            .map(|(a, b)| (a - b) / dl)
                            .collect()
                    });
                    let s = critical_load_gradient(model, &fref, &cp, &fields, hint.as_deref())?;
                    (Some(s), cp.load_factor)
                }
            };
            times[1] = t.elapsed().as_secs_f64();
            Some(out)
        } else {
            None
        };
        Ok((disp, crit, times))
    };
    let (disp, crit, times) = py.detach(run).map_err(|e| err(py, e))?;
    let out = PyDict::new(py);
    let nv = names.len();
    out.set_item("variables", PyList::new(py, &names)?)?;
    if let Some((value, grad)) = disp {
        out.set_item(
            "displacement",
            Array1::from_vec(value.to_vec()).into_pyarray(py),
        )?;
        out.set_item(
            "displacement_jacobian",
            Array2::from_shape_fn((3, nv), |(r, j)| grad[j][r]).into_pyarray(py),
        )?;
    }
    if let Some((s, located)) = crit {
        let d = PyDict::new(py);
        d.set_item("found", s.is_some())?;
        d.set_item("located_force", located)?;
        match s {
            None => {
                d.set_item("force", f64::INFINITY)?;
                d.set_item("kind", "none")?;
                d.set_item("gradient", Array1::from_elem(nv, f64::NAN).into_pyarray(py))?;
                d.set_item("refined", false)?;
            }
            Some(s) => {
                d.set_item("force", s.load_factor)?;
                d.set_item("kind", s.kind.as_str())?;
                d.set_item("gradient", Array1::from_vec(s.gradient).into_pyarray(py))?;
                d.set_item(
                    "symmetry_breaking",
                    Array1::from_vec(s.symmetry_breaking).into_pyarray(py),
                )?;
                d.set_item("refined", s.refined)?;
            }
        }
        out.set_item("critical", d)?;
    }
    out.set_item("time_displacement", times[0])?;
    out.set_item("time_critical", times[1])?;
    Ok(out)
}

/// The press force of a Fin-Ray design with its exact gradients (docs/optimization.md, grasp
/// objectives): the finger pressed by a frictionless rigid cylinder of radius `radius` [m] at
/// height `height` [m] (fixed in space), starting at x = −h_contact/2 − R − `clearance` and
/// moving along +x to `travel` [m] in steps of at most `max_step` [m] (the polished contact
/// state of `crate::contact::sensing`). `params`, `values`, `variables` as in
/// `finray_design_evaluate`; `q`: the point-force norm's exponent (0: none).
#[pyfunction]
#[pyo3(signature = (params, values, variables, travel, radius=0.010, height=None, clearance=0.0, max_step=1e-3, q=8.0, tol=1e-12))]
#[allow(clippy::too_many_arguments)]
fn finray_press_evaluate<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    values: &Bound<'py, PyDict>,
    variables: Vec<String>,
    travel: f64,
    radius: f64,
    height: Option<f64>,
    clearance: f64,
    max_step: f64,
    q: f64,
    tol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = self::params(py, params)?;
    let design = FinRayDesign::new(&p).map_err(|e| err(py, e))?;
    let v = self::values(&design, values)?;
    let k = design.n_crossbeams();
    let vars: Vec<Variable> = variables
        .iter()
        .map(|n| Variable::parse(n, k))
        .collect::<Result<_, _>>()
        .map_err(|e| err(py, e))?;
    let y = height.unwrap_or(2.0 * p.height / (k as f64 + 1.0));
    let run = || -> Result<PressRun, Error> {
        let model = design.model(&v)?;
        let fields = design.fields(&v, &vars)?;
        press(
            &model, &fields, travel, radius, y, clearance, max_step, q, tol,
        )
    };
    let r = py.detach(run).map_err(|e| err(py, e))?;
    let names: Vec<String> = vars.iter().map(|v| v.name()).collect();
    press_dict(py, &names, y, r)
}

/// A solved press scene and its sensitivities.
struct PressRun {
    state: crate::contact::sensing::SensedState,
    work: crate::contact::sensing::Work,
    sens: crate::sensitivity::contact::PressForceSensitivity,
    /// model element of each active point
    elements: Vec<usize>,
    /// [s]: the contact path, the adjoint
    times: [f64; 2],
}

/// The press scene on `model`: solve to `travel` and differentiate (see
/// `finray_press_evaluate`).
#[allow(clippy::too_many_arguments)]
fn press(
    model: &Model,
    fields: &[DesignField],
    travel: f64,
    radius: f64,
    height: f64,
    clearance: f64,
    max_step: f64,
    q: f64,
    tol: f64,
) -> Result<PressRun, Error> {
    use crate::contact::sensing::SensingOptions;
    use crate::sensitivity::contact::{press_force_sensitivity, press_scene, press_state};
    if !(tol > 0.0 && tol < 1e-3) {
        return Err(Error::InvalidInput(format!(
            "tol must be in (0, 1e-3), got {tol}"
        )));
    }
    if !(q == 0.0 || (q.is_finite() && q >= 2.0)) {
        return Err(Error::InvalidInput(format!(
            "q must be 0 (none) or finite and >= 2, got {q}"
        )));
    }
    let (surface, body, dpose) = press_scene(model, radius, height, clearance, fields)?;
    let mut opts = SensingOptions {
        max_travel: travel.max(max_step),
        ..Default::default()
    };
    opts.contact.newton.tol = tol;
    opts.contact.newton.tol_disp = tol;
    let t = Instant::now();
    let (state, work) = press_state(model, &surface, &body, travel, max_step, &opts)?;
    let t_solve = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let sens = press_force_sensitivity(
        model,
        &surface,
        &body,
        &state,
        fields,
        &dpose,
        (q > 0.0).then_some(q),
    )?;
    let t_adj = t.elapsed().as_secs_f64();
    let elements = sens
        .active
        .iter()
        .map(|a| surface.elements[a.surface_element].element)
        .collect();
    Ok(PressRun {
        state,
        work,
        sens,
        elements,
        times: [t_solve, t_adj],
    })
}

/// The Python dict of a press run (keys in `finray_press_evaluate`'s stub).
fn press_dict<'py>(
    py: Python<'py>,
    names: &[String],
    height: f64,
    r: PressRun,
) -> PyResult<Bound<'py, PyDict>> {
    let PressRun {
        state,
        work,
        sens,
        elements,
        times,
    } = r;
    let nv = names.len();
    let out = PyDict::new(py);
    out.set_item("variables", PyList::new(py, names)?)?;
    out.set_item("travel", state.p[0])?;
    out.set_item("height", height)?;
    out.set_item(
        "force",
        Array1::from_vec(sens.force.to_vec()).into_pyarray(py),
    )?;
    out.set_item(
        "force_jacobian",
        Array2::from_shape_fn((2, nv), |(r, j)| sens.force_gradient[j][r]).into_pyarray(py),
    )?;
    out.set_item("push", sens.push)?;
    out.set_item(
        "push_gradient",
        Array1::from_vec(sens.push_gradient.clone()).into_pyarray(py),
    )?;
    match &sens.peak {
        Some((val, g)) => {
            out.set_item("peak", *val)?;
            out.set_item(
                "peak_gradient",
                Array1::from_vec(g.clone()).into_pyarray(py),
            )?;
        }
        None => {
            out.set_item("peak", py.None())?;
            out.set_item("peak_gradient", py.None())?;
        }
    }
    out.set_item("max_point_force", sens.max_point_force)?;
    out.set_item("n_contacts", sens.active.len())?;
    out.set_item(
        "active_elements",
        Array1::from_vec(elements).into_pyarray(py),
    )?;
    out.set_item(
        "active_nodes",
        Array1::from_vec(sens.active.iter().map(|a| a.node).collect::<Vec<bool>>())
            .into_pyarray(py),
    )?;
    out.set_item(
        "active_xi",
        Array1::from_vec(sens.active.iter().map(|a| a.xi).collect::<Vec<f64>>()).into_pyarray(py),
    )?;
    out.set_item(
        "active_lambda",
        Array1::from_vec(sens.active.iter().map(|a| a.lambda).collect::<Vec<f64>>())
            .into_pyarray(py),
    )?;
    out.set_item("polished", sens.polished)?;
    out.set_item("gap_residual", sens.gap_residual)?;
    out.set_item("equilibrium_residual", state.residual)?;
    out.set_item("penetration", state.penetration)?;
    out.set_item(
        "state",
        Array1::from_vec(state.state.clone()).into_pyarray(py),
    )?;
    out.set_item("newton_iterations", work.newton_iterations)?;
    out.set_item("forward_solves", work.forward_solves)?;
    out.set_item("time_solve", times[0])?;
    out.set_item("time_adjoint", times[1])?;
    Ok(out)
}

/// The press force of any finger model with its exact gradients for the design fields `dx`
/// (nv, n, 2), `dea`, `dei`, `dga` (nv, m) (e.g. `finray_rs.joint_design.joint_fields` of the
/// joint model): the press scene of `finray_press_evaluate` (a cylinder of `radius` at
/// `height` [m], starting at x = −h/2 − R − `clearance` with h the contact side's thickness,
/// pushed along +x to `travel`); the same dict.
#[pyfunction]
#[pyo3(signature = (model, names, dx, dea, dei, dga, travel, height, radius=0.010, clearance=0.0, max_step=1e-3, q=8.0, tol=1e-12))]
#[allow(clippy::too_many_arguments)]
fn model_press_evaluate<'py>(
    py: Python<'py>,
    model: PyRef<'py, super::PyModel>,
    names: Vec<String>,
    dx: PyReadonlyArray3<'py, f64>,
    dea: PyReadonlyArray2<'py, f64>,
    dei: PyReadonlyArray2<'py, f64>,
    dga: PyReadonlyArray2<'py, f64>,
    travel: f64,
    height: f64,
    radius: f64,
    clearance: f64,
    max_step: f64,
    q: f64,
    tol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let model: &Model = &model.inner;
    let fields =
        fields_from_arrays(model, &names, &dx, &dea, &dei, &dga).map_err(|e| err(py, e))?;
    let r = py
        .detach(|| {
            press(
                model, &fields, travel, radius, height, clearance, max_step, q, tol,
            )
        })
        .map_err(|e| err(py, e))?;
    press_dict(py, &names, height, r)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(finray_design_evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(model_design_evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(finray_press_evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(model_press_evaluate, m)?)?;
    Ok(())
}
