//! Bindings of path following: arc-length and displacement control with critical points,
//! branch switching at bifurcations.
//! Argument normalisation lives in `finray_rs.model`; this file only converts.

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::{path_dict, rows, to_py_err, PyModel};
use crate::control::arclength::{self, ArcLengthControl};
use crate::control::branch::{self, BranchOptions};
use crate::control::continuation::{CriticalKind, CriticalPoint, Trace, TraceResult};
use crate::control::critical::CriticalOptions;
use crate::control::displacement::{self, DisplacementControl};
use crate::control::NewtonOptions;
use crate::error::Error;
use crate::model::Model;

fn shape_err(e: numpy::ndarray::ShapeError) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(e.to_string())
}

/// The trace as the dict `Solution` is built from: `path_dict` plus critical points, path
/// length and stop reason.
fn trace_dict<'py>(py: Python<'py>, t: &Trace, m: &Model) -> PyResult<Bound<'py, PyDict>> {
    let d = path_dict(py, &t.path, m)?;
    let n = m.n_nodes();
    let list = PyList::empty(py);
    for c in &t.critical {
        let cd = PyDict::new(py);
        cd.set_item("kind", c.kind.as_str())?;
        cd.set_item("load_factor", c.load_factor)?;
        cd.set_item(
            "state",
            Array2::from_shape_vec((n, 3), c.state.clone())
                .map_err(shape_err)?
                .into_pyarray(py),
        )?;
        cd.set_item(
            "mode",
            Array2::from_shape_vec((n, 3), c.mode.clone())
                .map_err(shape_err)?
                .into_pyarray(py),
        )?;
        cd.set_item("eigenvalue", c.eigenvalue)?;
        cd.set_item("load_alignment", c.load_alignment)?;
        cd.set_item("negative_before", c.negative_before)?;
        cd.set_item("negative_after", c.negative_after)?;
        cd.set_item("step", c.step)?;
        list.append(cd)?;
    }
    d.set_item("critical_points", list)?;
    d.set_item(
        "path_length",
        Array1::from_vec(t.path_length.clone()).into_pyarray(py),
    )?;
    d.set_item("stop", t.stop.map(|s| s.as_str()))?;
    Ok(d)
}

fn result_to_py<'py>(py: Python<'py>, r: TraceResult, m: &Model) -> PyResult<Bound<'py, PyDict>> {
    match r {
        Ok(t) => trace_dict(py, &t, m),
        Err(f) => {
            let partial = trace_dict(py, &f.trace, m)?;
            let err = to_py_err(py, &f.error, Some(&f.trace.path), Some(m));
            // The Python layer rebuilds `.solution` from this, with the critical points.
            err.value(py).setattr("_partial_trace", partial)?;
            Err(err)
        }
    }
}

fn load_vector(
    py: Python<'_>,
    m: &Model,
    loads: &PyReadonlyArray2<'_, f64>,
    distributed: &PyReadonlyArray2<'_, f64>,
) -> PyResult<Vec<f64>> {
    let loads: Vec<[f64; 3]> = rows(py, loads, "loads")?;
    let distributed: Vec<[f64; 2]> = rows(py, distributed, "distributed")?;
    m.load_vector(&loads, &distributed)
        .map_err(|e| to_py_err(py, &e, None, None))
}

/// The arc-length options, shared by `solve_arclength` and `switch_branch`: the dict
/// `finray_rs.stability._arc_options` builds (validated there for types, here for ranges).
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct ArcOptions {
    arc_length: Option<f64>,
    initial_load_step: f64,
    psi: f64,
    max_steps: usize,
    max_load_factor: f64,
    min_load_factor: f64,
    max_path_length: f64,
    watch: Option<(usize, f64)>,
    max_critical: Option<usize>,
    detect: bool,
    locate: bool,
    bifurcation_tol: f64,
    target_iterations: usize,
    min_arc_ratio: f64,
    max_arc_ratio: f64,
    max_arc_length: f64,
    tol: f64,
    tol_disp: f64,
    max_iter: usize,
}

impl ArcOptions {
    fn control(&self) -> ArcLengthControl {
        ArcLengthControl {
            arc_length: self.arc_length,
            initial_load_step: self.initial_load_step,
            min_arc_ratio: self.min_arc_ratio,
            max_arc_ratio: self.max_arc_ratio,
            max_arc_length: self.max_arc_length,
            psi: self.psi,
            target_iterations: self.target_iterations,
            max_steps: self.max_steps,
            max_load_factor: self.max_load_factor,
            min_load_factor: self.min_load_factor,
            max_path_length: self.max_path_length,
            watch: self.watch,
            critical: CriticalOptions {
                detect: self.detect,
                locate: self.locate,
                bifurcation_tol: self.bifurcation_tol,
                max_critical: self.max_critical,
                ..Default::default()
            },
            newton: NewtonOptions {
                tol: self.tol,
                tol_disp: self.tol_disp,
                max_iter: self.max_iter,
            },
            ..Default::default()
        }
    }
}

/// Arc-length solve; returns the traced path as a dict (see `Model.solve_arclength`).
#[pyfunction]
fn solve_arclength<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    loads: PyReadonlyArray2<'_, f64>,
    distributed: PyReadonlyArray2<'_, f64>,
    options: ArcOptions,
) -> PyResult<Bound<'py, PyDict>> {
    let inner = model.get().inner.clone();
    let m = &*inner;
    let fref = load_vector(py, m, &loads, &distributed)?;
    let ctl = options.control();
    let r = super::detach_interruptible(py, || arclength::solve(m, &fref, &ctl));
    result_to_py(py, r, m)
}

/// Branch switching at a bifurcation (see `Model.switch_branch`): the critical point's
/// kind, load factor, state and mode (n, 3) in, the secondary branch's trace dict out.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn switch_branch<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    loads: PyReadonlyArray2<'_, f64>,
    distributed: PyReadonlyArray2<'_, f64>,
    kind: &str,
    load_factor: f64,
    state: PyReadonlyArray2<'_, f64>,
    mode: PyReadonlyArray2<'_, f64>,
    direction: f64,
    amplitude: f64,
    options: ArcOptions,
) -> PyResult<Bound<'py, PyDict>> {
    let inner = model.get().inner.clone();
    let m = &*inner;
    let fref = load_vector(py, m, &loads, &distributed)?;
    let kind = match kind {
        "bifurcation" => CriticalKind::Bifurcation,
        "limit" => CriticalKind::Limit,
        other => {
            let e = Error::InvalidInput(format!(
                "critical point kind must be 'limit' or 'bifurcation', got {other:?}"
            ));
            return Err(to_py_err(py, &e, None, None));
        }
    };
    let point = CriticalPoint {
        kind,
        load_factor,
        state: state.as_array().iter().copied().collect(),
        mode: mode.as_array().iter().copied().collect(),
        // not used by the switch
        eigenvalue: f64::NAN,
        load_alignment: f64::NAN,
        negative_before: 0,
        negative_after: 0,
        step: 0,
        bracket: f64::NAN,
    };
    let ctl = options.control();
    let opts = BranchOptions {
        direction,
        amplitude,
    };
    let r =
        super::detach_interruptible(py, || branch::switch_branch(m, &fref, &point, &ctl, &opts));
    result_to_py(py, r, m)
}

/// Displacement-controlled solve of one dof; returns the traced path as a dict.
#[pyfunction]
#[pyo3(signature = (model, loads, distributed, dof, target, increments, adaptive, min_step,
    max_load_factor, max_critical, detect, locate, bifurcation_tol, tol, tol_disp, max_iter))]
#[allow(clippy::too_many_arguments)]
fn solve_displacement<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    loads: PyReadonlyArray2<'_, f64>,
    distributed: PyReadonlyArray2<'_, f64>,
    dof: usize,
    target: f64,
    increments: usize,
    adaptive: bool,
    min_step: f64,
    max_load_factor: Option<f64>,
    max_critical: Option<usize>,
    detect: bool,
    locate: bool,
    bifurcation_tol: f64,
    tol: f64,
    tol_disp: f64,
    max_iter: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let inner = model.get().inner.clone();
    let m = &*inner;
    let fref = load_vector(py, m, &loads, &distributed)?;
    let ctl = DisplacementControl {
        dof,
        target,
        increments,
        adaptive,
        min_step,
        max_load_factor,
        critical: CriticalOptions {
            detect,
            locate,
            bifurcation_tol,
            max_critical,
            ..Default::default()
        },
        newton: NewtonOptions {
            tol,
            tol_disp,
            max_iter,
        },
        ..Default::default()
    };
    let r = super::detach_interruptible(py, || displacement::solve(m, &fref, &ctl));
    result_to_py(py, r, m)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_arclength, m)?)?;
    m.add_function(wrap_pyfunction!(solve_displacement, m)?)?;
    m.add_function(wrap_pyfunction!(switch_branch, m)?)?;
    Ok(())
}
