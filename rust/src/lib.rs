//! finray_rs: co-rotational beam models of compliant grippers (Fin-Ray fingers first), in both
//! directions: force → deformation and deformation → force.
//!
//! The Rust core builds and tests without Python; the PyO3 bindings live behind the `python`
//! feature in [`python`].

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN. Index loops read like the math.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod assembly;
pub mod batch;
pub mod contact;
pub mod control;
pub mod element;
pub mod error;
pub mod finray;
pub mod inverse;
pub mod linalg;
pub mod model;
pub mod sensitivity;

#[cfg(feature = "python")]
mod python;

pub use control::load::LoadControl;
pub use control::{NewtonOptions, Path};
pub use error::{Error, Result};
pub use model::{Model, ModelSpec};
