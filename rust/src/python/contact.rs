//! Bindings of the contact solve: bodies as plain tuples in, the path as a dict of numpy
//! arrays out (the Python `finray_rs.contact` module builds the objects).

use numpy::ndarray::{Array1, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

use super::{array2, rows, PyModel};
use crate::contact::selfcheck::{SelfContact, SelfContactCheck};
use crate::contact::solve::ContactPath;
use crate::contact::{
    Body, BodyLoad, ContactControl, ContactProblem, Motion, MovingBody, Pose, Shape, SkinElement,
    Surface,
};
use crate::control::NewtonOptions;
use crate::error::Error;
use crate::model::Model;

/// The path dict and, for a failed solve, the error's (kind, message).
type ContactResult<'py> = (Bound<'py, PyDict>, Option<(String, String)>);

/// One body as passed from Python: (kind, parameters, vertices (v, 2), pose (x, y, angle),
/// motion per unit travel (dx, dy, dangle), friction, and for a free body its load
/// (Fx, Fy, M) and load per unit travel).
type BodyTuple<'py> = (
    String,
    Vec<f64>,
    PyReadonlyArray2<'py, f64>,
    [f64; 3],
    [f64; 3],
    f64,
    Option<([f64; 3], [f64; 3])>,
);

pub(super) fn shape(kind: &str, p: &[f64], vertices: Vec<[f64; 2]>) -> Result<Shape, Error> {
    let need = |n: usize| -> Result<(), Error> {
        if p.len() == n {
            Ok(())
        } else {
            Err(Error::InvalidInput(format!(
                "a {kind} takes {n} parameters, got {}",
                p.len()
            )))
        }
    };
    match kind {
        "circle" => {
            need(1)?;
            Ok(Shape::Circle { radius: p[0] })
        }
        "ellipse" => {
            need(2)?;
            Ok(Shape::Ellipse { a: p[0], b: p[1] })
        }
        "box" => {
            need(3)?;
            Shape::rounded_box(p[0], p[1], p[2])
        }
        "half_plane" => {
            need(0)?;
            Ok(Shape::HalfPlane)
        }
        "rounded_convex" => {
            need(1)?;
            Ok(Shape::RoundedConvex {
                vertices,
                radius: p[0],
            })
        }
        "polygon" => {
            need(0)?;
            Ok(Shape::Polygon { vertices })
        }
        other => Err(Error::InvalidInput(format!("unknown body shape {other:?}"))),
    }
}

/// The converged path as a dict of arrays; contact points as one flat table with the index
/// of their state.
fn path_dict<'py>(
    py: Python<'py>,
    p: &ContactPath,
    m: &Model,
    surface: &Surface,
) -> PyResult<Bound<'py, PyDict>> {
    let n = m.n_nodes();
    let k = p.states.len();
    let d = PyDict::new(py);
    let err =
        |e: numpy::ndarray::ShapeError| pyo3::exceptions::PyRuntimeError::new_err(e.to_string());
    let states = Array3::from_shape_vec((k, n, 3), p.states.concat()).map_err(err)?;
    let reactions = Array3::from_shape_vec((k, n, 3), p.reactions.concat()).map_err(err)?;
    d.set_item(
        "travel",
        Array1::from_vec(p.travel.clone()).into_pyarray(py),
    )?;
    d.set_item("states", states.into_pyarray(py))?;
    d.set_item("reactions", reactions.into_pyarray(py))?;
    d.set_item("nodes", array2(py, (n, 2), m.nodes().concat())?)?;
    let ints = |v: &[usize]| Array1::from_iter(v.iter().map(|&x| x as i64));
    d.set_item("iterations", ints(&p.iterations).into_pyarray(py))?;
    d.set_item(
        "residuals",
        Array1::from_vec(p.residuals.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "penetrations",
        Array1::from_vec(p.penetrations.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "negative_eigenvalues",
        ints(&p.negative_eigenvalues).into_pyarray(py),
    )?;
    let nb = p.min_gaps.first().map_or(0, |g| g.len());
    d.set_item("min_gaps", array2(py, (k, nb), p.min_gaps.concat())?)?;
    let flat =
        |v: &[Vec<[f64; 3]>]| -> Vec<f64> { v.iter().flatten().flatten().copied().collect() };
    let poses = Array3::from_shape_vec((k, nb, 3), flat(&p.poses)).map_err(err)?;
    let wrenches = Array3::from_shape_vec((k, nb, 3), flat(&p.wrenches)).map_err(err)?;
    d.set_item("poses", poses.into_pyarray(py))?;
    let (mn, mp) = &p.final_multipliers;
    d.set_item("final_nodes", array2(py, (mn.len(), 3), mn.concat())?)?;
    d.set_item("final_points", array2(py, (mp.len(), 6), mp.concat())?)?;
    d.set_item("wrenches", wrenches.into_pyarray(py))?;
    let mut state = Vec::new();
    let mut body = Vec::new();
    let mut element = Vec::new();
    let mut node = Vec::new();
    let mut xi = Vec::new();
    let mut s = Vec::new();
    let mut pos = Vec::new();
    let mut nrm = Vec::new();
    let mut force = Vec::new();
    let mut gap = Vec::new();
    let mut tangent = Vec::new();
    let mut tforce = Vec::new();
    let mut fvec = Vec::new();
    let mut slip = Vec::new();
    let mut stick = Vec::new();
    for (i, cs) in p.contacts.iter().enumerate() {
        for c in cs {
            state.push(i as i64);
            body.push(c.body as i64);
            element.push(c.element as i64);
            node.push(c.node.map_or(-1, |v| v as i64));
            xi.push(c.xi);
            s.push(c.s);
            pos.extend_from_slice(&c.position);
            nrm.extend_from_slice(&c.normal);
            force.push(c.force);
            gap.push(c.gap);
            tangent.extend_from_slice(&c.tangent);
            tforce.push(c.tangential_force);
            fvec.extend_from_slice(&c.force_vector);
            slip.push(c.slip);
            stick.push(c.sticking);
        }
    }
    let c = state.len();
    let t = PyDict::new(py);
    t.set_item("state", Array1::from_vec(state).into_pyarray(py))?;
    t.set_item("body", Array1::from_vec(body).into_pyarray(py))?;
    t.set_item("element", Array1::from_vec(element).into_pyarray(py))?;
    t.set_item("node", Array1::from_vec(node).into_pyarray(py))?;
    t.set_item("xi", Array1::from_vec(xi).into_pyarray(py))?;
    t.set_item("s", Array1::from_vec(s).into_pyarray(py))?;
    t.set_item("position", array2(py, (c, 2), pos)?)?;
    t.set_item("normal", array2(py, (c, 2), nrm)?)?;
    t.set_item("force", Array1::from_vec(force).into_pyarray(py))?;
    t.set_item("gap", Array1::from_vec(gap).into_pyarray(py))?;
    t.set_item("tangent", array2(py, (c, 2), tangent)?)?;
    t.set_item(
        "tangential_force",
        Array1::from_vec(tforce).into_pyarray(py),
    )?;
    t.set_item("force_vector", array2(py, (c, 2), fvec)?)?;
    t.set_item("slip", Array1::from_vec(slip).into_pyarray(py))?;
    t.set_item("sticking", Array1::from_vec(stick).into_pyarray(py))?;
    d.set_item("contacts", t)?;
    // the surface: its nodes in order and their arc lengths
    let mut snodes = Vec::new();
    let mut ss = Vec::new();
    for (k, se) in surface.elements.iter().enumerate() {
        let nodes = m.elements()[se.element].nodes;
        let (first, second) = if surface.forward[k] {
            (nodes[0], nodes[1])
        } else {
            (nodes[1], nodes[0])
        };
        let l0 = m.elements()[se.element].geometry.l0;
        if snodes.last() != Some(&(first as i64)) {
            snodes.push(first as i64);
            ss.push(surface.s_start[k]);
        }
        snodes.push(second as i64);
        ss.push(surface.s_start[k] + l0);
    }
    d.set_item("surface_nodes", Array1::from_vec(snodes).into_pyarray(py))?;
    d.set_item("surface_s", Array1::from_vec(ss).into_pyarray(py))?;
    d.set_item("n_iterations", p.n_iterations)?;
    d.set_item("n_factorizations", p.n_factorizations)?;
    d.set_item("n_cuts", p.n_cuts)?;
    Ok(d)
}

/// Frictionless contact solve. Returns `(path, error)`: `error` is None, or
/// `(kind, message)` with kind "contact", "convergence", "input" or "options"; `path` holds
/// the converged states either way (the Python wrapper raises).
#[pyfunction]
#[pyo3(signature = (model, elements, sides, offsets, bodies, travel, steps, tol, tol_disp, max_iter, tol_gap, skin_tol, min_step, max_states, thickness=None, base=None, max_jump=20.0, prescribed=Vec::new(), start=None, start_nodes=None, start_points=None, stop_at_slip=0.0))]
#[allow(clippy::too_many_arguments)]
fn solve_contact<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    elements: Vec<i64>,
    sides: PyReadonlyArray1<'py, f64>,
    offsets: PyReadonlyArray1<'py, f64>,
    bodies: Vec<BodyTuple<'py>>,
    travel: f64,
    steps: usize,
    tol: f64,
    tol_disp: f64,
    max_iter: usize,
    tol_gap: f64,
    skin_tol: f64,
    min_step: f64,
    max_states: usize,
    thickness: Option<PyReadonlyArray1<'py, f64>>,
    base: Option<f64>,
    max_jump: f64,
    prescribed: Vec<(usize, f64)>,
    start: Option<PyReadonlyArray1<'py, f64>>,
    start_nodes: Option<PyReadonlyArray2<'py, f64>>,
    start_points: Option<PyReadonlyArray2<'py, f64>>,
    stop_at_slip: f64,
) -> PyResult<ContactResult<'py>> {
    let model = model.get().inner.clone();
    let sides = sides.as_slice()?;
    let offsets = offsets.as_slice()?;
    let kind = |e: &Error| match e {
        Error::Contact(_) => "contact",
        Error::SelfContact(_) => "self-contact",
        Error::Convergence(_) => "convergence",
        Error::InvalidOption(_) => "options",
        _ => "input",
    };
    let setup = || -> Result<(Surface, Vec<MovingBody>), Error> {
        if sides.len() != elements.len() || offsets.len() != elements.len() {
            return Err(Error::InvalidInput(format!(
                "surface: {} elements but {} sides and {} offsets",
                elements.len(),
                sides.len(),
                offsets.len()
            )));
        }
        let mut skin = Vec::with_capacity(elements.len());
        for (i, &e) in elements.iter().enumerate() {
            if e < 0 {
                return Err(Error::InvalidInput(format!(
                    "surface element index must be >= 0, got {e}"
                )));
            }
            skin.push(SkinElement {
                element: e as usize,
                side: sides[i],
                offset: offsets[i],
            });
        }
        let surface = Surface::new(&model, skin)?;
        let mut out = Vec::with_capacity(bodies.len());
        for (kind, params, vertices, pose, motion, friction, free) in &bodies {
            let verts: Vec<[f64; 2]> = rows::<2, f64>(py, vertices, "body vertices")
                .map_err(|e| Error::InvalidInput(e.to_string()))?;
            let shape = shape(kind, params, verts)?;
            let body = Body::new(
                shape,
                Pose {
                    x: pose[0],
                    y: pose[1],
                    angle: pose[2],
                },
                *friction,
            )?;
            out.push(MovingBody {
                body,
                motion: Motion {
                    dx: motion[0],
                    dy: motion[1],
                    dangle: motion[2],
                },
                free: free.map(|(load, rate)| BodyLoad { load, rate }),
            });
        }
        Ok((surface, out))
    };
    let (surface, moving) = match setup() {
        Ok(v) => v,
        Err(e) => return Ok((PyDict::new(py), Some((kind(&e).into(), e.to_string())))),
    };
    let ctl = ContactControl {
        travel,
        steps,
        newton: NewtonOptions {
            tol,
            tol_disp,
            max_iter,
        },
        tol_gap,
        skin_tol,
        min_step,
        max_states,
        max_jump,
        stop_at_slip,
    };
    let thickness: Option<Vec<f64>> = match thickness {
        Some(t) => Some(t.as_slice()?.to_vec()),
        None => None,
    };
    let start: Option<Vec<f64>> = match start {
        Some(s) => Some(s.as_slice()?.to_vec()),
        None => None,
    };
    let multipliers = match (start_nodes, start_points) {
        (Some(n), Some(p)) => Some((
            rows::<3, f64>(py, &n, "start multipliers")?,
            rows::<6, f64>(py, &p, "start points")?,
        )),
        _ => None,
    };
    let problem = ContactProblem::new(&model, surface.clone(), moving)
        .and_then(|p| match &thickness {
            Some(t) => p.with_self_contact_check(t, base),
            None => Ok(p),
        })
        .and_then(|p| p.with_prescribed_motion(prescribed))
        .and_then(|p| match start {
            Some(s) => p.with_start(s, multipliers),
            None => Ok(p),
        });
    let problem = match problem {
        Ok(p) => p,
        Err(e) => return Ok((PyDict::new(py), Some((kind(&e).into(), e.to_string())))),
    };
    let result = py.detach(|| problem.solve(&ctl));
    match result {
        Ok(path) => Ok((path_dict(py, &path, &model, &surface)?, None)),
        Err(f) => Ok((
            path_dict(py, &f.path, &model, &surface)?,
            Some((kind(&f.error).into(), f.error.to_string())),
        )),
    }
}

/// A self-contact checker kept by a [`PyModel`] for the thickness and base it was built for.
pub(crate) struct SelfCheckCache {
    thickness: Vec<f64>,
    base: Option<f64>,
    check: Arc<SelfContactCheck>,
}

/// The first state of `states` (k, n, 3) in self-contact: None, or (state index, kind
/// "members" | "below-base", element a, element b, node, distance [m], allowed [m]) with -1
/// for the fields that do not apply (for "below-base", distance is the depth).
#[pyfunction]
#[pyo3(signature = (model, states, thickness, base=None))]
#[allow(clippy::type_complexity)]
fn self_contact(
    model: &Bound<'_, PyModel>,
    states: numpy::PyReadonlyArray3<'_, f64>,
    thickness: PyReadonlyArray1<'_, f64>,
    base: Option<f64>,
) -> PyResult<Option<(usize, &'static str, i64, i64, i64, f64, f64)>> {
    let py_model = model.get();
    let model = &py_model.inner;
    let th = thickness.as_slice()?;
    let st = states.as_array();
    let n = model.n_nodes();
    if th.len() != model.n_elements() || st.shape()[1] != n || st.shape()[2] != 3 {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "self_contact: thickness needs {} values and states shape (k, {n}, 3), got {} and {:?}",
            model.n_elements(),
            th.len(),
            st.shape()
        )));
    }
    let check = {
        let mut cache = py_model
            .self_check
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        match cache.as_ref() {
            Some(c) if c.thickness == th && c.base == base => c.check.clone(),
            _ => {
                let check = Arc::new(SelfContactCheck::new(model, th, base));
                *cache = Some(SelfCheckCache {
                    thickness: th.to_vec(),
                    base,
                    check: check.clone(),
                });
                check
            }
        }
    };
    for (k, s) in st.outer_iter().enumerate() {
        let flat: Vec<f64> = s.iter().copied().collect();
        match check.check(model, &flat) {
            None => {}
            Some(SelfContact::Members {
                a,
                b,
                distance,
                allowed,
            }) => {
                return Ok(Some((
                    k, "members", a as i64, b as i64, -1, distance, allowed,
                )))
            }
            Some(SelfContact::BelowBase { node, depth }) => {
                return Ok(Some((k, "below-base", -1, -1, node as i64, depth, 0.0)))
            }
        }
    }
    Ok(None)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_contact, m)?)?;
    m.add_function(wrap_pyfunction!(self_contact, m)?)?;
    Ok(())
}
