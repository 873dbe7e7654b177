//! The one error type of the crate. Every failure a user can cause has a variant that says
//! which item is wrong; the Python bindings map each variant to a named exception.

use thiserror::Error;

/// A node's degree of freedom, for messages: 0 = u (x), 1 = w (y), 2 = θ.
pub fn dof_name(local: usize) -> &'static str {
    match local {
        0 => "u",
        1 => "w",
        _ => "theta",
    }
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// Input data of a model, a load case or a builder is invalid (shape, NaN, range, ...).
    #[error("invalid input: {0}")]
    InvalidInput(String),

    /// A Fin-Ray (or other generated) geometry is impossible.
    #[error("invalid geometry: {0}")]
    Geometry(String),

    /// Solver options out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),

    /// The constrained tangent is singular: the structure (or part of it) can move freely.
    #[error("the structure is a mechanism: dof {dof} of node {node} is free to move without resistance ({detail})")]
    Mechanism {
        node: usize,
        dof: &'static str,
        detail: String,
    },

    /// Newton could not converge a step even after the smallest allowed step cut.
    #[error("no convergence: {0}")]
    Convergence(String),

    /// A load- or displacement-controlled step crossed a critical point (the number of
    /// negative tangent eigenvalues changed) or jumped off the path, and cutting it down did
    /// not avoid that: the state past it is not returned.
    #[error("critical point: {0}")]
    CriticalPoint(String),

    /// A work limit (stored states, total Newton iterations) was reached.
    #[error("work limit: {0}")]
    Budget(String),

    /// The caller's interrupt hook asked to stop (Ctrl-C from Python).
    #[error("interrupted")]
    Interrupted,

    /// The observations cannot determine the unknown loads (a rank-deficient or
    /// ill-conditioned least-squares problem, or fewer observations than unknowns).
    #[error("unobservable: {0}")]
    Unobservable(String),

    /// A contact scene that cannot be solved as given (a body overlapping the finger at the
    /// start, a body pressing on a supported point).
    #[error("contact: {0}")]
    Contact(String),

    /// A path reached a state in which members touch each other (or pass below the base).
    #[error("self-contact: {0}")]
    SelfContact(String),
}

pub type Result<T> = std::result::Result<T, Error>;

/// Shorthand for an `InvalidInput` error.
pub(crate) fn invalid(msg: impl Into<String>) -> Error {
    Error::InvalidInput(msg.into())
}
