//! Bindings of the batch solves (crate::batch) and of the per-iteration profile used by the
//! benchmarks. The GIL is released while Rust works; results come back as the same dicts as
//! `Model.solve_load`, a failed case as its exception object (the Python layer raises or keeps it).

use std::time::Instant;

use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::{failure_to_py, path_dict, rows, to_py_err, PyModel};
use crate::assembly::assemble;
use crate::batch;
use crate::control::{SolveResult, Workspace};
use crate::model::Model;

fn load_vector(
    py: Python<'_>,
    model: &Model,
    loads: &PyReadonlyArray2<'_, f64>,
) -> PyResult<Vec<f64>> {
    let l: Vec<[f64; 3]> = rows(py, loads, "loads")?;
    model
        .load_vector(&l, &[])
        .map_err(|e| to_py_err(py, &e, None, None))
}

fn results_to_list<'py>(
    py: Python<'py>,
    results: Vec<SolveResult>,
    models: &[&Model],
) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for (k, r) in results.into_iter().enumerate() {
        let model = models[k.min(models.len() - 1)];
        match r {
            Ok(path) => out.append(path_dict(py, &path, model)?)?,
            Err(f) => out.append(failure_to_py(py, &f, model).into_value(py))?,
        }
    }
    Ok(out)
}

/// Solve one model under many nodal load cases ((n, 3) arrays), in parallel, GIL released.
/// Returns a list: per case the solve's dict, or the exception a serial solve would raise.
#[pyfunction]
#[pyo3(signature = (model, loads, increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump, threads=None))]
#[allow(clippy::too_many_arguments)]
fn solve_load_cases<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    loads: Vec<PyReadonlyArray2<'py, f64>>,
    increments: Option<usize>,
    adaptive: bool,
    tol: f64,
    tol_disp: f64,
    max_iter: usize,
    min_step: f64,
    max_jump: f64,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyList>> {
    let model = model.get().inner.clone();
    let fs = loads
        .iter()
        .map(|l| load_vector(py, &model, l))
        .collect::<PyResult<Vec<_>>>()?;
    let ctl = super::load_control(
        increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump,
    );
    let m = &*model;
    let results = py
        .detach(|| batch::solve_load_cases(m, &fs, &ctl, threads))
        .map_err(|e| to_py_err(py, &e, None, None))?;
    results_to_list(py, results, &[m])
}

/// Solve each (model, (n, 3) loads) pair, in parallel, GIL released. Same return as
/// `solve_load_cases`.
#[pyfunction]
#[pyo3(signature = (models, loads, increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump, threads=None))]
#[allow(clippy::too_many_arguments)]
fn solve_models<'py>(
    py: Python<'py>,
    models: Vec<Bound<'py, PyModel>>,
    loads: Vec<PyReadonlyArray2<'py, f64>>,
    increments: Option<usize>,
    adaptive: bool,
    tol: f64,
    tol_disp: f64,
    max_iter: usize,
    min_step: f64,
    max_jump: f64,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyList>> {
    if models.len() != loads.len() {
        return Err(to_py_err(
            py,
            &crate::Error::InvalidInput(format!(
                "{} models but {} load arrays: give one load array per model",
                models.len(),
                loads.len()
            )),
            None,
            None,
        ));
    }
    let arcs: Vec<_> = models.iter().map(|m| m.get().inner.clone()).collect();
    let fs = arcs
        .iter()
        .zip(&loads)
        .map(|(m, l)| load_vector(py, m, l))
        .collect::<PyResult<Vec<_>>>()?;
    let ctl = super::load_control(
        increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump,
    );
    let refs: Vec<&Model> = arcs.iter().map(|m| &**m).collect();
    let cases: Vec<(&Model, &[f64])> = refs
        .iter()
        .zip(&fs)
        .map(|(&m, f)| (m, f.as_slice()))
        .collect();
    let results = py
        .detach(|| batch::solve_models(&cases, &ctl, threads))
        .map_err(|e| to_py_err(py, &e, None, None))?;
    results_to_list(py, results, &refs)
}

/// (median, minimum) wall time [s] of `f` over `repeats` runs.
fn median(repeats: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut ts: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    ts.sort_by(f64::total_cmp);
    (ts[ts.len() / 2], ts[0])
}

/// The pieces of one Newton iteration at a state (n, 3), each timed alone in Rust (median of
/// `repeats`, seconds): `sweep` (element loop: internal force + tangent into the fixed
/// pattern), `refactor` (numeric sparse LDLᵀ, symbolic part reused), `trisolve` (one solve
/// with the factor), `residual` (free-dof residual and its norm); and each minimum as
/// `<name>_min`.
#[pyfunction]
#[pyo3(signature = (model, state, loads, repeats=50))]
fn profile_iteration<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    state: PyReadonlyArray2<'py, f64>,
    loads: PyReadonlyArray2<'py, f64>,
    repeats: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let model = model.get().inner.clone();
    let s: Vec<f64> = rows::<3, f64>(py, &state, "state")?.concat();
    model
        .check_state(&s)
        .map_err(|e| to_py_err(py, &e, None, None))?;
    let f = load_vector(py, &model, &loads)?;
    let fnorm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
    let m = &*model;
    let times = py.detach(|| {
        let mut ws = Workspace::new(m);
        let sweep = median(repeats, || {
            assemble(m, &s, &mut ws.fint, Some(&mut ws.values));
        });
        let residual = median(repeats, || {
            std::hint::black_box(ws.residual(1.0, &f, fnorm));
        });
        let factored = ws.factorize().is_ok();
        let refactor = median(repeats, || {
            std::hint::black_box(ws.factorize().is_ok());
        });
        let trisolve = if factored {
            median(repeats, || {
                std::hint::black_box(ws.correction());
            })
        } else {
            (f64::NAN, f64::NAN)
        };
        (sweep, refactor, trisolve, residual, factored)
    });
    let d = PyDict::new(py);
    for (name, (med, min)) in [
        ("sweep", times.0),
        ("refactor", times.1),
        ("trisolve", times.2),
        ("residual", times.3),
    ] {
        d.set_item(name, med)?;
        d.set_item(format!("{name}_min"), min)?;
    }
    d.set_item("regular", times.4)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_load_cases, m)?)?;
    m.add_function(wrap_pyfunction!(solve_models, m)?)?;
    m.add_function(wrap_pyfunction!(profile_iteration, m)?)?;
    Ok(())
}
