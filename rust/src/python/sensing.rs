//! Bindings of deformation → force: prescribed displacements and the force estimator.
//! Arrays in, dicts of arrays out; the Python layer (`finray_rs.sensing`) shapes them.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard};

use super::{array2, failure_to_py, path_dict, rows, to_py_err, PyModel};
use crate::control::prescribed::PrescribedSolver;
use crate::control::NewtonOptions;
use crate::error::Error;
use crate::inverse::{Estimate, Estimator, InverseOptions, LoadLocation};

pub(super) fn shape_err(e: numpy::ndarray::ShapeError) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(e.to_string())
}

pub(super) fn err(py: Python<'_>, e: Error) -> PyErr {
    to_py_err(py, &e, None, None)
}

/// An estimator behind its mutex, locked; a poisoned lock (a panic in another call) is
/// recovered: an estimator's state is a warm start only, never a result.
pub(super) fn lock_estimator<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The fit's arrays every estimate dict carries: params (np,), unit_covariance (np, np),
/// jacobian (m, np), residuals (m/2, 2) [m] and the state (n, 3).
pub(super) struct FitArrays<'a> {
    pub params: &'a [f64],
    pub unit_covariance: &'a [f64],
    pub jacobian: &'a [f64],
    pub residuals: &'a [f64],
    pub state: &'a [f64],
}

impl<'a> From<&'a Estimate> for FitArrays<'a> {
    fn from(e: &'a Estimate) -> Self {
        Self {
            params: &e.params,
            unit_covariance: &e.unit_covariance,
            jacobian: &e.jacobian,
            residuals: &e.residuals,
            state: &e.state,
        }
    }
}

/// The stacked fit arrays of a stream of k estimates: params (k, np), unit_covariance
/// (k, np, np), residuals (k, m, 2) [m], states (k, n, 3).
pub(super) fn set_fit_sequence<'a>(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    fits: &[FitArrays<'a>],
    np: usize,
    m: usize,
    n_nodes: usize,
) -> PyResult<()> {
    let k = fits.len();
    let cat = |f: &dyn Fn(&FitArrays<'a>) -> &'a [f64]| -> Vec<f64> {
        fits.iter().flat_map(|e| f(e).iter().copied()).collect()
    };
    let array3 = |shape, data| {
        Array3::from_shape_vec(shape, data)
            .map(|a| a.into_pyarray(py))
            .map_err(shape_err)
    };
    d.set_item("params", array2(py, (k, np), cat(&|e| e.params))?)?;
    d.set_item(
        "unit_covariance",
        array3((k, np, np), cat(&|e| e.unit_covariance))?,
    )?;
    d.set_item("residuals", array3((k, m, 2), cat(&|e| e.residuals))?)?;
    d.set_item("states", array3((k, n_nodes, 3), cat(&|e| e.state))?)?;
    Ok(())
}

pub(super) fn set_fit_arrays(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    fit: FitArrays<'_>,
    n_nodes: usize,
) -> PyResult<()> {
    let (np, m) = (fit.params.len(), fit.residuals.len());
    d.set_item(
        "params",
        Array1::from_vec(fit.params.to_vec()).into_pyarray(py),
    )?;
    d.set_item(
        "unit_covariance",
        array2(py, (np, np), fit.unit_covariance.to_vec())?,
    )?;
    d.set_item("jacobian", array2(py, (m, np), fit.jacobian.to_vec())?)?;
    d.set_item("residuals", array2(py, (m / 2, 2), fit.residuals.to_vec())?)?;
    d.set_item("state", array2(py, (n_nodes, 3), fit.state.to_vec())?)?;
    Ok(())
}

/// A stream of observation frames (k, m, 2) [m], flattened frame by frame: (values, k, m);
/// another shape is a named error (`what` names the middle axis).
pub(super) fn stream_frames(
    py: Python<'_>,
    frames: &PyReadonlyArray3<'_, f64>,
    what: &str,
) -> PyResult<(Vec<f64>, usize, usize)> {
    let a = frames.as_array();
    let (k, m, c) = a.dim();
    if c != 2 {
        return Err(err(
            py,
            Error::InvalidInput(format!(
                "frames must have shape (k, {what}, 2), got {:?}",
                a.shape()
            )),
        ));
    }
    Ok((a.iter().copied().collect(), k, m))
}

fn indices(py: Python<'_>, v: &[i64], what: &str) -> PyResult<Vec<usize>> {
    v.iter()
        .map(|&i| {
            usize::try_from(i)
                .map_err(|_| err(py, Error::InvalidInput(format!("{what} {i} is negative"))))
        })
        .collect()
}

/// The same error with "frame k: " in front of its message.
fn in_frame(k: usize, e: Error) -> Error {
    let p = |m: String| format!("frame {k}: {m}");
    match e {
        Error::InvalidInput(m) => Error::InvalidInput(p(m)),
        Error::Geometry(m) => Error::Geometry(p(m)),
        Error::InvalidOption(m) => Error::InvalidOption(p(m)),
        Error::Convergence(m) => Error::Convergence(p(m)),
        Error::Unobservable(m) => Error::Unobservable(p(m)),
        Error::Contact(m) => Error::Contact(p(m)),
        Error::SelfContact(m) => Error::SelfContact(p(m)),
        Error::CriticalPoint(m) => Error::CriticalPoint(p(m)),
        Error::Budget(m) => Error::Budget(p(m)),
        Error::Interrupted => Error::Interrupted,
        Error::Mechanism { node, dof, detail } => Error::Mechanism {
            node,
            dof,
            detail: p(detail),
        },
    }
}

/// Prescribed-displacement solve: `dofs` global dof indices (3·node + k), `values` [m or
/// rad], `loads` (n, 3) scaled with the prescribed values. Returns the path dict plus
/// `forces` (k, p): the force each prescribed dof's constraint exerts, per state.
#[pyfunction]
#[pyo3(signature = (model, dofs, values, loads, increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump))]
#[allow(clippy::too_many_arguments)]
fn solve_prescribed<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    dofs: Vec<i64>,
    values: Vec<f64>,
    loads: PyReadonlyArray2<'_, f64>,
    increments: Option<usize>,
    adaptive: bool,
    tol: f64,
    tol_disp: f64,
    max_iter: usize,
    min_step: f64,
    max_jump: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let model = model.get().inner.clone();
    let dofs = indices(py, &dofs, "prescribed dof")?;
    let loads: Vec<[f64; 3]> = rows(py, &loads, "loads")?;
    let fref = model.load_vector(&loads, &[]).map_err(|e| err(py, e))?;
    let ctl = super::load_control(
        increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump,
    );
    let solver = py
        .detach(|| PrescribedSolver::new(&model, &dofs))
        .map_err(|e| err(py, e))?;
    let result = super::detach_interruptible(py, || solver.solve(&values, &fref, &ctl));
    match result {
        Ok(out) => {
            let d = path_dict(py, &out.path, solver.constrained())?;
            let k = out.forces.len();
            let flat: Vec<f64> = out.forces.concat();
            d.set_item(
                "forces",
                Array2::from_shape_vec((k, dofs.len()), flat)
                    .map_err(shape_err)?
                    .into_pyarray(py),
            )?;
            Ok(d)
        }
        Err(f) => Err(failure_to_py(py, &f, solver.constrained())),
    }
}

/// Force estimator (see `finray_rs.sensing.ForceEstimator` for the documented API).
///
/// Safe to share between threads: the estimator (its warm start) sits behind a mutex, so
/// concurrent calls run one after the other (each waits with the GIL released) instead of
/// failing with PyO3's "Already borrowed".
#[pyclass(frozen, module = "finray_rs._core", name = "ForceEstimator")]
pub struct PyForceEstimator {
    inner: Mutex<Estimator>,
}

impl PyForceEstimator {
    fn lock(&self) -> MutexGuard<'_, Estimator> {
        lock_estimator(&self.inner)
    }
}

fn estimate_dict<'py>(
    py: Python<'py>,
    e: &Estimate,
    n_nodes: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    set_fit_arrays(py, &d, e.into(), n_nodes)?;
    d.set_item(
        "param_dofs",
        Array1::from_iter(e.param_dofs.iter().map(|&v| v as i64)).into_pyarray(py),
    )?;
    d.set_item("candidate", e.candidate)?;
    d.set_item(
        "candidate_costs",
        Array1::from_vec(e.candidate_costs.clone()).into_pyarray(py),
    )?;
    d.set_item("iterations", e.iterations)?;
    d.set_item("newton_iterations", e.newton_iterations)?;
    d.set_item("factorizations", e.factorizations)?;
    d.set_item("negative_eigenvalues", e.negative_eigenvalues)?;
    d.set_item("rcond", e.rcond)?;
    Ok(d)
}

#[pymethods]
impl PyForceEstimator {
    #[new]
    #[pyo3(signature = (model, observed, load_nodes, candidates, direction, moment, tol, rcond, max_iter, locate_iter, newton_tol))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        observed: Vec<i64>,
        load_nodes: Option<Vec<i64>>,
        candidates: Option<Vec<i64>>,
        direction: Option<(f64, f64)>,
        moment: bool,
        tol: f64,
        rcond: f64,
        max_iter: usize,
        locate_iter: usize,
        newton_tol: f64,
    ) -> PyResult<Self> {
        let model = model.get().inner.clone();
        let observed = indices(py, &observed, "observed node")?;
        let location = match (load_nodes, candidates) {
            (Some(l), None) => LoadLocation::Known(indices(py, &l, "load node")?),
            (None, Some(c)) => LoadLocation::Candidates(indices(py, &c, "candidate node")?),
            _ => {
                return Err(err(
                    py,
                    Error::InvalidInput(
                        "give exactly one of load_nodes (known location) and candidate_nodes (unknown location)"
                            .into(),
                    ),
                ))
            }
        };
        let d = InverseOptions::default();
        let opts = InverseOptions {
            newton: NewtonOptions {
                tol: newton_tol,
                tol_disp: newton_tol,
                ..d.newton
            },
            max_iter,
            tol,
            rcond,
            locate_iter,
            ..d
        };
        let inner = Estimator::new(
            model,
            &observed,
            location,
            direction.map(|(x, y)| [x, y]),
            moment,
            opts,
        )
        .map_err(|e| err(py, e))?;
        Ok(Self {
            inner: Mutex::new(inner),
        })
    }

    #[getter]
    fn n_params(&self, py: Python<'_>) -> usize {
        py.detach(|| self.lock().n_params())
    }

    /// Forget the warm start.
    fn reset(&self, py: Python<'_>) {
        py.detach(|| self.lock().reset());
    }

    /// One frame: `observed` (n_obs, 2) displacements (u, w) [m]; returns a dict.
    fn estimate<'py>(
        &self,
        py: Python<'py>,
        observed: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let y: Vec<f64> = rows::<2, f64>(py, &observed, "observed displacements")?.concat();
        let (e, n) = py.detach(|| {
            let mut inner = self.lock();
            (inner.estimate(&y), inner.model().n_nodes())
        });
        let e = e.map_err(|e| err(py, e))?;
        estimate_dict(py, &e, n)
    }

    /// A sequence (k, n_obs, 2) [m], each frame warm-started from the previous; returns a
    /// dict of stacked arrays and `times` (k,) [s] per frame (measured in Rust).
    fn estimate_sequence<'py>(
        &self,
        py: Python<'py>,
        frames: PyReadonlyArray3<'_, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (flat, k, m) = stream_frames(py, &frames, "n_obs")?;
        let slices: Vec<&[f64]> = flat.chunks(2 * m).collect();
        let mut times = vec![0.0; k];
        let (res, n, np) = py.detach(|| {
            let mut inner = self.lock();
            let res = inner.estimate_sequence(&slices, |i, t| times[i] = t);
            (res, inner.model().n_nodes(), inner.n_params())
        });
        let est = res.map_err(|(i, e)| err(py, in_frame(i, e)))?;
        let d = PyDict::new(py);
        let fits: Vec<FitArrays<'_>> = est.iter().map(FitArrays::from).collect();
        set_fit_sequence(py, &d, &fits, np, m, n)?;
        d.set_item(
            "param_dofs",
            Array2::from_shape_vec(
                (k, np),
                est.iter()
                    .flat_map(|e| e.param_dofs.iter().map(|&v| v as i64))
                    .collect(),
            )
            .map_err(shape_err)?
            .into_pyarray(py),
        )?;
        let ints = |f: &dyn Fn(&Estimate) -> usize| -> Array1<i64> {
            Array1::from_iter(est.iter().map(|e| f(e) as i64))
        };
        d.set_item("candidate", ints(&|e| e.candidate).into_pyarray(py))?;
        d.set_item("iterations", ints(&|e| e.iterations).into_pyarray(py))?;
        d.set_item(
            "newton_iterations",
            ints(&|e| e.newton_iterations).into_pyarray(py),
        )?;
        d.set_item(
            "factorizations",
            ints(&|e| e.factorizations).into_pyarray(py),
        )?;
        d.set_item(
            "negative_eigenvalues",
            ints(&|e| e.negative_eigenvalues).into_pyarray(py),
        )?;
        d.set_item(
            "rcond",
            Array1::from_iter(est.iter().map(|e| e.rcond)).into_pyarray(py),
        )?;
        d.set_item("times", Array1::from_vec(times).into_pyarray(py))?;
        Ok(d)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyForceEstimator>()?;
    m.add_function(wrap_pyfunction!(solve_prescribed, m)?)?;
    Ok(())
}
