//! Bindings of force sensing through contact (`finray_rs.contact_sensing` shapes the
//! results): the scene as plain data in, dicts of numpy arrays out.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard};

use super::sensing::{
    err, lock_estimator, set_fit_arrays, set_fit_sequence, shape_err, stream_frames, FitArrays,
};
use super::{array2, rows, PyModel};
use crate::contact::sensing::{ContactEstimate, ContactEstimator, SensingOptions};
use crate::contact::{Body, Motion, MovingBody, Pose, SkinElement, Surface};
use crate::error::Error;

/// Force sensing through contact (see `finray_rs.contact_sensing.ContactForceEstimator`).
/// Calls on one estimator are serialized by a mutex (its warm start).
#[pyclass(frozen, module = "finray_rs._core", name = "ContactEstimator")]
pub struct PyContactEstimator {
    inner: Mutex<ContactEstimator>,
}

impl PyContactEstimator {
    fn lock(&self) -> MutexGuard<'_, ContactEstimator> {
        lock_estimator(&self.inner)
    }
}

impl<'a> From<&'a ContactEstimate> for FitArrays<'a> {
    fn from(e: &'a ContactEstimate) -> Self {
        Self {
            params: &e.params,
            unit_covariance: &e.unit_covariance,
            jacobian: &e.jacobian,
            residuals: &e.residuals,
            state: &e.state,
        }
    }
}

fn estimate_dict<'py>(
    py: Python<'py>,
    e: &ContactEstimate,
    n_nodes: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let np = e.params.len();
    set_fit_arrays(py, &d, e.into(), n_nodes)?;
    d.set_item("force", Array1::from_vec(e.force.to_vec()).into_pyarray(py))?;
    d.set_item(
        "force_jacobian",
        array2(py, (2, np), e.force_jacobian.clone())?,
    )?;
    d.set_item("n_contacts", e.n_contacts)?;
    d.set_item("iterations", e.iterations)?;
    d.set_item("newton_iterations", e.newton_iterations)?;
    d.set_item("forward_solves", e.forward_solves)?;
    d.set_item("factorizations", e.factorizations)?;
    d.set_item("negative_eigenvalues", e.negative_eigenvalues)?;
    d.set_item("equilibrium_residual", e.equilibrium_residual)?;
    d.set_item("penetration", e.penetration)?;
    d.set_item("rcond", e.rcond)?;
    d.set_item("cold_start", e.cold_start)?;
    d.set_item("polished", e.polished)?;
    d.set_item("damped_stop", e.damped_stop)?;
    Ok(d)
}

#[pymethods]
impl PyContactEstimator {
    /// `body`: (kind, parameters, vertices (v, 2), pose at travel 0, motion per unit travel,
    /// friction), as `finray_rs.contact` bodies pass it; `markers` node indices.
    #[new]
    #[pyo3(signature = (model, elements, sides, offsets, body, markers, estimate_radius, thickness, base, max_travel, cold_steps, max_iter, tol, noise_tol, rcond, newton_tol, tol_gap, skin_tol, max_jump))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyModel>,
        elements: Vec<i64>,
        sides: PyReadonlyArray1<'_, f64>,
        offsets: PyReadonlyArray1<'_, f64>,
        body: (
            String,
            Vec<f64>,
            PyReadonlyArray2<'_, f64>,
            [f64; 3],
            [f64; 3],
            f64,
        ),
        markers: Vec<i64>,
        estimate_radius: bool,
        thickness: Option<PyReadonlyArray1<'_, f64>>,
        base: Option<f64>,
        max_travel: f64,
        cold_steps: usize,
        max_iter: usize,
        tol: f64,
        noise_tol: f64,
        rcond: f64,
        newton_tol: f64,
        tol_gap: f64,
        skin_tol: f64,
        max_jump: f64,
    ) -> PyResult<Self> {
        let model = model.get().inner.clone();
        let (sides, offsets) = (sides.as_slice()?, offsets.as_slice()?);
        if sides.len() != elements.len() || offsets.len() != elements.len() {
            return Err(err(
                py,
                Error::InvalidInput(format!(
                    "surface: {} elements but {} sides and {} offsets",
                    elements.len(),
                    sides.len(),
                    offsets.len()
                )),
            ));
        }
        let mut skin = Vec::with_capacity(elements.len());
        for (i, &e) in elements.iter().enumerate() {
            let element = usize::try_from(e).map_err(|_| {
                err(
                    py,
                    Error::InvalidInput(format!("surface element index {e} is negative")),
                )
            })?;
            skin.push(SkinElement {
                element,
                side: sides[i],
                offset: offsets[i],
            });
        }
        let surface = Surface::new(&model, skin).map_err(|e| err(py, e))?;
        let (kind, params, vertices, pose, motion, friction) = body;
        let verts = rows::<2, f64>(py, &vertices, "body vertices")?;
        let shape = super::contact::shape(&kind, &params, verts).map_err(|e| err(py, e))?;
        let body = Body::new(
            shape,
            Pose {
                x: pose[0],
                y: pose[1],
                angle: pose[2],
            },
            friction,
        )
        .map_err(|e| err(py, e))?;
        let moving = MovingBody {
            body,
            motion: Motion {
                dx: motion[0],
                dy: motion[1],
                dangle: motion[2],
            },
            free: None,
        };
        let markers: Vec<usize> = markers
            .iter()
            .map(|&i| {
                usize::try_from(i).map_err(|_| {
                    err(
                        py,
                        Error::InvalidInput(format!("marker node {i} is negative")),
                    )
                })
            })
            .collect::<PyResult<_>>()?;
        let mut opts = SensingOptions {
            max_travel,
            cold_steps,
            max_iter,
            tol,
            noise_tol,
            rcond,
            ..Default::default()
        };
        opts.contact.newton.tol = newton_tol;
        opts.contact.newton.tol_disp = newton_tol;
        opts.contact.tol_gap = tol_gap;
        opts.contact.skin_tol = skin_tol;
        opts.contact.max_jump = max_jump;
        let thickness: Option<Vec<f64>> = match thickness {
            Some(t) => Some(t.as_slice()?.to_vec()),
            None => None,
        };
        let inner = ContactEstimator::new(
            model,
            surface,
            moving,
            &markers,
            estimate_radius,
            thickness.as_deref(),
            base,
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

    /// The warm start's state (n, 3), or None.
    fn warm_state<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, numpy::PyArray2<f64>>>> {
        let (s, n) = py.detach(|| {
            let inner = self.lock();
            (
                inner.warm_state().map(|s| s.to_vec()),
                inner.model().n_nodes(),
            )
        });
        s.map(|s| array2(py, (n, 3), s)).transpose()
    }

    /// One frame: `observed` (n_markers, 2) [m]; returns a dict.
    fn estimate<'py>(
        &self,
        py: Python<'py>,
        observed: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let y: Vec<f64> = rows::<2, f64>(py, &observed, "observed displacements")?.concat();
        let (e, n) = super::detach_interruptible(py, || {
            let mut inner = self.lock();
            (inner.estimate(&y), inner.model().n_nodes())
        });
        let e = e.map_err(|e| err(py, e))?;
        estimate_dict(py, &e, n)
    }

    /// A stream (k, n_markers, 2) [m], each frame warm-started from the one before; returns
    /// a dict of stacked arrays, `times` (k,) [s] per frame measured in Rust, and on failure
    /// `failed` = (frame, kind, message) with the frames before it.
    fn estimate_sequence<'py>(
        &self,
        py: Python<'py>,
        frames: PyReadonlyArray3<'_, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (flat, _, m) = stream_frames(py, &frames, "n_markers")?;
        let slices: Vec<&[f64]> = flat.chunks(2 * m).collect();
        let mut times = Vec::new();
        let (res, n, np) = super::detach_interruptible(py, || {
            let mut inner = self.lock();
            let res = inner.estimate_sequence(&slices, |_, t| times.push(t));
            (res, inner.model().n_nodes(), inner.n_params())
        });
        let (est, failed) = match res {
            Ok(v) => (v, None),
            Err((k, e, done)) => (done, Some((k, e))),
        };
        let k = est.len();
        let d = PyDict::new(py);
        let cat = |f: &dyn Fn(&ContactEstimate) -> Vec<f64>| -> Vec<f64> {
            est.iter().flat_map(f).collect()
        };
        let fits: Vec<FitArrays<'_>> = est.iter().map(FitArrays::from).collect();
        set_fit_sequence(py, &d, &fits, np, m, n)?;
        d.set_item("force", array2(py, (k, 2), cat(&|e| e.force.to_vec()))?)?;
        d.set_item(
            "force_jacobian",
            Array3::from_shape_vec((k, 2, np), cat(&|e| e.force_jacobian.clone()))
                .map_err(shape_err)?
                .into_pyarray(py),
        )?;
        let ints = |f: &dyn Fn(&ContactEstimate) -> usize| -> Array1<i64> {
            Array1::from_iter(est.iter().map(|e| f(e) as i64))
        };
        d.set_item("n_contacts", ints(&|e| e.n_contacts).into_pyarray(py))?;
        d.set_item("iterations", ints(&|e| e.iterations).into_pyarray(py))?;
        d.set_item(
            "newton_iterations",
            ints(&|e| e.newton_iterations).into_pyarray(py),
        )?;
        d.set_item(
            "forward_solves",
            ints(&|e| e.forward_solves).into_pyarray(py),
        )?;
        d.set_item(
            "factorizations",
            ints(&|e| e.factorizations).into_pyarray(py),
        )?;
        d.set_item(
            "negative_eigenvalues",
            ints(&|e| e.negative_eigenvalues).into_pyarray(py),
        )?;
        let floats = |f: &dyn Fn(&ContactEstimate) -> f64| -> Array1<f64> {
            Array1::from_iter(est.iter().map(f))
        };
        d.set_item(
            "equilibrium_residual",
            floats(&|e| e.equilibrium_residual).into_pyarray(py),
        )?;
        d.set_item("penetration", floats(&|e| e.penetration).into_pyarray(py))?;
        d.set_item("rcond", floats(&|e| e.rcond).into_pyarray(py))?;
        d.set_item(
            "cold_start",
            Array1::from_iter(est.iter().map(|e| e.cold_start)).into_pyarray(py),
        )?;
        d.set_item(
            "polished",
            Array1::from_iter(est.iter().map(|e| e.polished)).into_pyarray(py),
        )?;
        d.set_item(
            "damped_stop",
            Array1::from_iter(est.iter().map(|e| e.damped_stop)).into_pyarray(py),
        )?;
        d.set_item(
            "times",
            Array1::from_vec(times[..k].to_vec()).into_pyarray(py),
        )?;
        match failed {
            None => d.set_item("failed", py.None())?,
            Some((i, e)) => d.set_item("failed", (i, err(py, e).into_value(py)))?,
        }
        Ok(d)
    }

    /// The forward model at `params` (travel [, radius]) [m]: a dict with the state (n, 3),
    /// the total force (2,), `dstate` (np, n, 3) and `dforce` (np, 2) sensitivities,
    /// `n_contacts` and `polished`.
    fn forward<'py>(&self, py: Python<'py>, params: Vec<f64>) -> PyResult<Bound<'py, PyDict>> {
        let (r, n) = super::detach_interruptible(py, || {
            let mut inner = self.lock();
            (inner.forward(&params), inner.model().n_nodes())
        });
        let s = r.map_err(|e| err(py, e))?;
        let sens = s.sens.clone().unwrap_or_default();
        let np = sens.dstate.len();
        let d = PyDict::new(py);
        d.set_item("params", Array1::from_vec(s.p.clone()).into_pyarray(py))?;
        d.set_item("state", array2(py, (n, 3), s.state.clone())?)?;
        d.set_item("force", Array1::from_vec(s.force.to_vec()).into_pyarray(py))?;
        d.set_item(
            "dstate",
            Array3::from_shape_vec((np, n, 3), sens.dstate.concat())
                .map_err(shape_err)?
                .into_pyarray(py),
        )?;
        d.set_item(
            "dforce",
            Array2::from_shape_vec((np, 2), sens.dforce.iter().flatten().copied().collect())
                .map_err(shape_err)?
                .into_pyarray(py),
        )?;
        d.set_item("n_contacts", s.n_contacts)?;
        d.set_item("polished", s.polished)?;
        d.set_item("penetration", s.penetration)?;
        Ok(d)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyContactEstimator>()?;
    Ok(())
}
