//! PyO3 bindings: numpy arrays in, numpy arrays out. Thin by design: argument normalisation
//! (scalars to arrays, support names to masks) lives in the Python package, the numerics in
//! the crate. Errors become the exceptions of `finray_rs.errors`.

mod contact;
mod contact_sensing;
mod sensing;
mod sensitivity;

use std::sync::Arc;

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

mod path;

use crate::assembly;
use crate::control::load::{self, LoadControl};
use crate::control::{Failure, NewtonOptions, Path};
use crate::error::Error;
use crate::finray::{self, Connection, FinRayParams, MemberValues};
use crate::model::{Model, ModelSpec};

mod batch;

/// Raise the `finray_rs.errors` exception that corresponds to `e` (with the converged path,
/// as a dict, for convergence failures).
pub(crate) fn to_py_err(
    py: Python<'_>,
    e: &Error,
    path: Option<&Path>,
    model: Option<&Model>,
) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let errors = py.import("finray_rs.errors")?;
        let msg = e.to_string();
        let obj = match e {
            Error::InvalidInput(_) => errors.getattr("ModelError")?.call1((msg,))?,
            Error::Geometry(_) => errors.getattr("GeometryError")?.call1((msg,))?,
            Error::InvalidOption(_) => errors.getattr("OptionsError")?.call1((msg,))?,
            Error::Mechanism { node, dof, .. } => errors
                .getattr("MechanismError")?
                .call1((msg, *node, *dof))?,
            Error::Convergence(_) | Error::CriticalPoint(_) | Error::Budget(_) => {
                let partial = match (path, model) {
                    (Some(p), Some(m)) => path_dict(py, p, m)?.into_any(),
                    _ => py.None().into_bound(py),
                };
                let class = match e {
                    Error::CriticalPoint(_) => "CriticalPointError",
                    Error::Budget(_) => "WorkLimitError",
                    _ => "ConvergenceError",
                };
                errors.getattr(class)?.call1((msg, partial))?
            }
            Error::Interrupted => {
                return Ok(pyo3::exceptions::PyKeyboardInterrupt::new_err(
                    "finray_rs: solve interrupted (Ctrl-C)",
                ))
            }
            Error::Unobservable(_) => errors.getattr("ObservabilityError")?.call1((msg,))?,
            Error::Contact(_) => errors.getattr("ContactError")?.call1((msg,))?,
            Error::SelfContact(_) => errors.getattr("ContactError")?.call1((msg,))?,
        };
        Ok(PyErr::from_value(obj))
    };
    build().unwrap_or_else(|err| err)
}

/// Run a solve with the GIL released and Ctrl-C honoured: the core's interrupt hook
/// ([`crate::control::interrupt`]) takes the GIL briefly, at most every 100 ms, to run the
/// Python signal handlers; a pending KeyboardInterrupt stops the solve with
/// `Error::Interrupted`, raised again as KeyboardInterrupt.
pub(crate) fn detach_interruptible<T, F>(py: Python<'_>, f: F) -> T
where
    F: FnOnce() -> T + Send,
    T: Send,
{
    py.detach(|| {
        crate::control::interrupt::with_interrupt(
            || Python::attach(|py| py.check_signals().is_err()),
            f,
        )
    })
}

pub(crate) fn failure_to_py(py: Python<'_>, f: &Failure, model: &Model) -> PyErr {
    to_py_err(py, &f.error, Some(&f.path), Some(model))
}

/// The rows of a (k, N) array; another shape raises `ModelError` naming `what`.
pub(crate) fn rows<const N: usize, T: Copy + numpy::Element>(
    py: Python<'_>,
    a: &PyReadonlyArray2<'_, T>,
    what: &str,
) -> PyResult<Vec<[T; N]>> {
    let v = a.as_array();
    if v.ncols() != N {
        return Err(to_py_err(
            py,
            &Error::InvalidInput(format!(
                "{what} must have shape (k, {N}), got {:?}",
                v.shape()
            )),
            None,
            None,
        ));
    }
    Ok(v.rows()
        .into_iter()
        .map(|r| std::array::from_fn(|j| r[j]))
        .collect())
}

/// Path as a dict of numpy arrays (the Python `Solution` is built from it).
pub(crate) fn path_dict<'py>(py: Python<'py>, p: &Path, m: &Model) -> PyResult<Bound<'py, PyDict>> {
    let n = m.n_nodes();
    let k = p.states.len();
    let d = PyDict::new(py);
    let flat: Vec<f64> = p.states.iter().flatten().copied().collect();
    let states = Array3::from_shape_vec((k, n, 3), flat)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    let reactions = if p.reactions.len() == 3 * n {
        p.reactions.clone()
    } else {
        vec![0.0; 3 * n]
    };
    d.set_item("states", states.into_pyarray(py))?;
    d.set_item("nodes", array2(py, (n, 2), m.nodes().concat())?)?;
    d.set_item(
        "load_factors",
        Array1::from_vec(p.load_factors.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "iterations",
        Array1::from_iter(p.iterations.iter().map(|&i| i as i64)).into_pyarray(py),
    )?;
    d.set_item(
        "residuals",
        Array1::from_vec(p.residuals.clone()).into_pyarray(py),
    )?;
    // one bound per state (a path built elsewhere without them: NaN, "not recorded")
    let bounds = if p.residual_bounds.len() == k {
        p.residual_bounds.clone()
    } else {
        vec![f64::NAN; k]
    };
    d.set_item("residual_bounds", Array1::from_vec(bounds).into_pyarray(py))?;
    d.set_item("extended_precision", p.extended_precision)?;
    d.set_item(
        "negative_eigenvalues",
        Array1::from_iter(p.negative_pivots.iter().map(|o| o.map_or(-1, |v| v as i64)))
            .into_pyarray(py),
    )?;
    d.set_item("reactions", array2(py, (n, 3), reactions)?)?;
    d.set_item("n_iterations", p.n_iterations)?;
    d.set_item("n_factorizations", p.n_factorizations)?;
    d.set_item("n_cuts", p.n_cuts)?;
    Ok(d)
}

/// Load-control settings from the flat option list every solve binding takes.
#[allow(clippy::too_many_arguments)]
pub(crate) fn load_control(
    increments: Option<usize>,
    adaptive: bool,
    tol: f64,
    tol_disp: f64,
    max_iter: usize,
    min_step: f64,
    max_jump: f64,
) -> LoadControl {
    LoadControl {
        increments,
        adaptive,
        min_step,
        max_jump,
        newton: NewtonOptions {
            tol,
            tol_disp,
            max_iter,
        },
        ..Default::default()
    }
}

/// An (r, c) numpy array from row-major data of that size.
pub(crate) fn array2<'py, T: numpy::Element>(
    py: Python<'py>,
    shape: (usize, usize),
    data: Vec<T>,
) -> PyResult<Bound<'py, numpy::PyArray2<T>>> {
    Array2::from_shape_vec(shape, data)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

/// A global state (3n) from an (n, 3) array, checked for shape and finiteness.
fn checked_state(
    py: Python<'_>,
    model: &Model,
    state: &PyReadonlyArray2<'_, f64>,
) -> PyResult<Vec<f64>> {
    let s: Vec<f64> = rows::<3, f64>(py, state, "state")?.concat();
    model
        .check_state(&s)
        .map_err(|e| to_py_err(py, &e, None, None))?;
    Ok(s)
}

/// A validated planar frame (see `finray_rs.Model` for the documented Python API).
#[pyclass(frozen, module = "finray_rs._core", name = "Model")]
pub struct PyModel {
    pub(crate) inner: Arc<Model>,
    /// the last self-contact checker built for this model, with its thickness and base:
    /// its candidate pairs cost O(elements²) to find, and a finger's every solve is checked
    pub(crate) self_check: std::sync::Mutex<Option<contact::SelfCheckCache>>,
}

#[pymethods]
impl PyModel {
    #[new]
    #[pyo3(signature = (nodes, elements, e, area, inertia, fixed, releases, shear=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        nodes: PyReadonlyArray2<'_, f64>,
        elements: PyReadonlyArray2<'_, i64>,
        e: PyReadonlyArray1<'_, f64>,
        area: PyReadonlyArray1<'_, f64>,
        inertia: PyReadonlyArray1<'_, f64>,
        fixed: PyReadonlyArray2<'_, bool>,
        releases: PyReadonlyArray2<'_, bool>,
        shear: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let elements: Vec<[i64; 2]> = rows(py, &elements, "elements")?;
        let mut conn = Vec::with_capacity(elements.len());
        for (k, [a, b]) in elements.into_iter().enumerate() {
            if a < 0 || b < 0 {
                return Err(to_py_err(
                    py,
                    &Error::InvalidInput(format!(
                        "element {k} refers to a negative node index ({a}, {b})"
                    )),
                    None,
                    None,
                ));
            }
            conn.push([a as usize, b as usize]);
        }
        let spec = ModelSpec {
            nodes: rows(py, &nodes, "nodes")?,
            elements: conn,
            e: e.as_array().to_vec(),
            area: area.as_array().to_vec(),
            inertia: inertia.as_array().to_vec(),
            fixed: rows(py, &fixed, "fixed")?,
            releases: rows(py, &releases, "releases")?,
        };
        let mut model = py
            .detach(|| Model::new(spec))
            .map_err(|e| to_py_err(py, &e, None, None))?;
        if let Some(gas) = shear {
            model
                .set_shear_rigidity(&gas.as_array().to_vec())
                .map_err(|e| to_py_err(py, &e, None, None))?;
        }
        Ok(Self {
            inner: Arc::new(model),
            self_check: std::sync::Mutex::new(None),
        })
    }

    #[getter]
    fn n_nodes(&self) -> usize {
        self.inner.n_nodes()
    }
    #[getter]
    fn n_elements(&self) -> usize {
        self.inner.n_elements()
    }
    #[getter]
    fn n_dofs(&self) -> usize {
        self.inner.n_dofs()
    }
    #[getter]
    fn n_free_dofs(&self) -> usize {
        self.inner.n_free()
    }
    /// Stored entries of the tangent's upper triangle and of its LDLᵀ factor.
    #[getter]
    fn nnz(&self) -> (usize, usize) {
        (
            self.inner.pattern().nnz(),
            self.inner.symbolic().factor_nnz(),
        )
    }
    /// Bounding-box diagonal of the nodes [m].
    #[getter]
    fn size(&self) -> f64 {
        self.inner.size()
    }

    /// Load-controlled solve; returns the converged path as a dict of arrays.
    #[pyo3(signature = (loads, distributed, increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump))]
    #[allow(clippy::too_many_arguments)]
    fn solve_load<'py>(
        &self,
        py: Python<'py>,
        loads: PyReadonlyArray2<'_, f64>,
        distributed: PyReadonlyArray2<'_, f64>,
        increments: Option<usize>,
        adaptive: bool,
        tol: f64,
        tol_disp: f64,
        max_iter: usize,
        min_step: f64,
        max_jump: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = &*self.inner;
        let loads: Vec<[f64; 3]> = rows(py, &loads, "loads")?;
        let distributed: Vec<[f64; 2]> = rows(py, &distributed, "distributed")?;
        let fref = model
            .load_vector(&loads, &distributed)
            .map_err(|e| to_py_err(py, &e, None, None))?;
        let ctl = load_control(
            increments, adaptive, tol, tol_disp, max_iter, min_step, max_jump,
        );
        let result = detach_interruptible(py, || load::solve(model, &fref, &ctl));
        match result {
            Ok(path) => path_dict(py, &path, model),
            Err(f) => Err(failure_to_py(py, &f, model)),
        }
    }

    /// Global internal force (n, 3) at a state (n, 3).
    fn internal_force<'py>(
        &self,
        py: Python<'py>,
        state: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let model = &*self.inner;
        let s = checked_state(py, model, &state)?;
        let mut f = vec![0.0; model.n_dofs()];
        assembly::assemble(model, &s, &mut f, None);
        array2(py, (model.n_nodes(), 3), f)
    }

    /// Full (unconstrained) tangent (3n, 3n) at a state (n, 3), dense: tests and small models.
    fn tangent_dense<'py>(
        &self,
        py: Python<'py>,
        state: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let model = &*self.inner;
        let s = checked_state(py, model, &state)?;
        let nd = model.n_dofs();
        let k = assembly::tangent_dense(model, &s);
        array2(py, (nd, nd), k)
    }

    /// Strain energy [J] per element (m,) at a state (n, 3).
    fn element_energy<'py>(
        &self,
        py: Python<'py>,
        state: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let model = &*self.inner;
        let s = checked_state(py, model, &state)?;
        let en: Vec<f64> = model
            .elements()
            .iter()
            .enumerate()
            .map(|(k, el)| {
                crate::element::strain_energy(
                    &el.geometry,
                    &el.section,
                    el.releases,
                    &model.element_dofs(k, &s),
                )
            })
            .collect();
        Ok(Array1::from_vec(en).into_pyarray(py))
    }

    /// Local forces (m, 3) = (N [N], M1 [N·m], M2 [N·m]) per element at a state (n, 3).
    fn local_forces<'py>(
        &self,
        py: Python<'py>,
        state: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let model = &*self.inner;
        let s = checked_state(py, model, &state)?;
        let mut out = Vec::with_capacity(3 * model.n_elements());
        for k in 0..model.n_elements() {
            let ls = model.local_state(k, &s);
            out.extend_from_slice(&[ls.n, ls.m[0], ls.m[1]]);
        }
        array2(py, (model.n_elements(), 3), out)
    }
}

fn member_values(d: &Bound<'_, PyDict>, key: &str, default: f64) -> PyResult<MemberValues> {
    let get = |k: &str| -> PyResult<f64> {
        match d.get_item(format!("{key}_{k}"))? {
            Some(v) => v.extract(),
            None => Ok(default),
        }
    };
    Ok(MemberValues {
        contact: get("contact")?,
        back: get("back")?,
        ribs: get("ribs")?,
    })
}

/// Build a Fin-Ray mesh (docs/scenes.md §1). `params` keys: height, width, top_angle,
/// n_crossbeams, inclination, connection ("rigid"/"simple"), elems_per_segment, and
/// E_/b_/h_ + contact/back/ribs. Returns a dict of arrays.
#[pyfunction]
fn build_finray<'py>(py: Python<'py>, params: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    let d = FinRayParams::default();
    let get_f = |k: &str, def: f64| -> PyResult<f64> {
        match params.get_item(k)? {
            Some(v) => v.extract(),
            None => Ok(def),
        }
    };
    let get_opt = |k: &str| -> PyResult<Option<f64>> {
        match params.get_item(k)? {
            Some(v) if !v.is_none() => Ok(Some(v.extract()?)),
            _ => Ok(None),
        }
    };
    let get_u = |k: &str, def: usize| -> PyResult<usize> {
        match params.get_item(k)? {
            Some(v) => v.extract(),
            None => Ok(def),
        }
    };
    let connection = match params.get_item("connection")? {
        None => d.connection,
        Some(v) => match v.extract::<String>()?.as_str() {
            "rigid" => Connection::Rigid,
            "simple" => Connection::Simple,
            other => {
                return Err(to_py_err(
                    py,
                    &Error::InvalidInput(format!(
                        "connection must be \"rigid\" or \"simple\", got {other:?}"
                    )),
                    None,
                    None,
                ))
            }
        },
    };
    let p = FinRayParams {
        height: get_f("height", d.height)?,
        width: get_opt("width")?,
        top_angle: get_opt("top_angle")?,
        n_crossbeams: get_u("n_crossbeams", d.n_crossbeams)?,
        inclination: get_f("inclination", d.inclination)?,
        connection,
        e: member_values(params, "E", d.e.contact)?,
        b: member_values(params, "b", d.b.contact)?,
        h: member_values(params, "h", d.h.contact)?,
        elems_per_segment: get_u("elems_per_segment", d.elems_per_segment)?,
        segment_elems: match params.get_item("segment_elems")? {
            Some(v) if !v.is_none() => v.extract()?,
            _ => Vec::new(),
        },
    };
    let mesh = finray::build(&p).map_err(|e| to_py_err(py, &e, None, None))?;
    let out = PyDict::new(py);
    let nn = mesh.nodes.len();
    let m = mesh.elements.len();
    let err =
        |e: numpy::ndarray::ShapeError| pyo3::exceptions::PyRuntimeError::new_err(e.to_string());
    out.set_item(
        "nodes",
        Array2::from_shape_vec((nn, 2), mesh.nodes.concat())
            .map_err(err)?
            .into_pyarray(py),
    )?;
    let conn: Vec<i64> = mesh.elements.iter().flatten().map(|&v| v as i64).collect();
    out.set_item(
        "elements",
        Array2::from_shape_vec((m, 2), conn)
            .map_err(err)?
            .into_pyarray(py),
    )?;
    out.set_item(
        "releases",
        Array2::from_shape_vec((m, 2), mesh.releases.concat())
            .map_err(err)?
            .into_pyarray(py),
    )?;
    let to_i64 = |v: &[usize]| Array1::from_iter(v.iter().map(|&x| x as i64));
    out.set_item("member", to_i64(&mesh.member).into_pyarray(py))?;
    out.set_item("E", Array1::from_vec(mesh.e.clone()).into_pyarray(py))?;
    out.set_item("A", Array1::from_vec(mesh.area.clone()).into_pyarray(py))?;
    out.set_item("I", Array1::from_vec(mesh.inertia.clone()).into_pyarray(py))?;
    out.set_item(
        "contact_junctions",
        to_i64(&mesh.contact_junctions).into_pyarray(py),
    )?;
    out.set_item(
        "back_junctions",
        to_i64(&mesh.back_junctions).into_pyarray(py),
    )?;
    out.set_item("clamped", to_i64(&mesh.clamped).into_pyarray(py))?;
    out.set_item("tip", mesh.tip)?;
    out.set_item("width", mesh.width)?;
    out.set_item("top_angle", mesh.top_angle)?;
    Ok(out)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_function(wrap_pyfunction!(build_finray, m)?)?;
    path::register(m)?;
    batch::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    sensing::register(m)?;
    contact::register(m)?;
    contact_sensing::register(m)?;
    sensitivity::register(m)?;
    Ok(())
}
