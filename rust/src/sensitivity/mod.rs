//! Exact design sensitivities of converged states and critical loads (issue 16).
//!
//! A *design variable* p enters the model through the undeformed node coordinates X(p) and
//! the rigidities EA(p), EI(p) (and the shear rigidity κGA(p) of Timoshenko elements) of the
//! elements; a [`DesignField`] holds their first derivatives (dX/dp per node, dEA/dp, dEI/dp
//! and d(κGA)/dp per element). The residual of a
//! dead-load equilibrium is R(u, p) = f_int(u, X(p), EA(p), EI(p)) − λF, and:
//!
//! * a quantity J(u) of the converged state (a displacement, the compliance) has
//!   dJ/dp = −ψᵀ ∂R/∂p with the adjoint K ψ = ∂J/∂u — one solve per quantity with the
//!   factorized tangent K of the converged state, whatever the number of variables
//!   ([`quantities::functional_gradient`]);
//! * the load factor of a limit point has dλc/dp = φᵀ(∂f_int/∂p)/(φᵀF) with φ the null
//!   vector of K there (no solve at all): φᵀ(K du + ∂f_int/∂p dp − F dλ) = 0 and φᵀK = 0
//!   (the −φᵀ(∂R/∂p)/(φᵀF) of the issue, whose residual is R = λF − f_int);
//! * at a bifurcation (φᵀF = 0) λc is where the zero eigenvalue μ(λ, p) of K on the primary
//!   path crosses zero: dλc/dp = −(∂μ/∂p)/(∂μ/∂λ), μ_p = φᵀ(∂K/∂p + ∂K/∂u[u_p])φ,
//!   μ_λ = φᵀ ∂K/∂u[u_λ] φ, with u_p = −K⁻¹ ∂R/∂p and u_λ = K⁻¹F solved in the complement of φ
//!   ([`quantities::critical_load_gradient`]).
//!
//! ∂R/∂p, ∂K/∂p·φ and ∂K/∂u[v]·φ come from the element's internal force evaluated over
//! hyper-dual numbers ([`dual`], [`element`]): exact, no step size, assembled element by
//! element with no global matrix ([`actions`]). [`finray_design`] is the parametrization of
//! the Fin-Ray finger: per-member thicknesses (contact side, back side, each rib), rib heights
//! along the contact side, top angle and inclination.

pub mod actions;
pub mod contact;
pub mod dual;
pub mod element;
pub mod finray_design;
pub mod quantities;
pub mod selfcontact;
pub mod vdual;

/// First derivatives of the model's inputs with respect to one design variable.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignField {
    /// the variable's name (e.g. "h_contact", "y_rib2", "top_angle")
    pub name: String,
    /// per node: d(X, Y)/dp [m per unit of p]
    pub dx: Vec<[f64; 2]>,
    /// per element: dEA/dp [N per unit of p]
    pub dea: Vec<f64>,
    /// per element: dEI/dp [N·m² per unit of p]
    pub dei: Vec<f64>,
    /// per element: d(κGA)/dp [N per unit of p] (only for shear-deformable elements: an
    /// Euler–Bernoulli element, κGA = ∞, ignores it)
    pub dga: Vec<f64>,
}

impl DesignField {
    /// A field that changes nothing, for a model of `n_nodes` nodes and `n_elements` elements.
    pub fn zero(name: &str, n_nodes: usize, n_elements: usize) -> Self {
        Self {
            name: name.to_string(),
            dx: vec![[0.0; 2]; n_nodes],
            dea: vec![0.0; n_elements],
            dei: vec![0.0; n_elements],
            dga: vec![0.0; n_elements],
        }
    }

    /// Does the field touch element `k` (nodes `nodes`)?
    #[inline]
    pub fn touches(&self, k: usize, nodes: [usize; 2]) -> bool {
        self.dea[k] != 0.0
            || self.dei[k] != 0.0
            || self.dga[k] != 0.0
            || nodes.iter().any(|&n| self.dx[n] != [0.0, 0.0])
    }

    /// Checks the field's sizes against a model.
    pub fn check(&self, model: &crate::Model) -> crate::Result<()> {
        if self.dx.len() != model.n_nodes()
            || self.dea.len() != model.n_elements()
            || self.dei.len() != model.n_elements()
            || self.dga.len() != model.n_elements()
        {
            return Err(crate::Error::InvalidInput(format!(
                "design field {:?} has {} node and {}/{} element entries, the model {} nodes and {} elements",
                self.name,
                self.dx.len(),
                self.dea.len(),
                self.dei.len(),
                model.n_nodes(),
                model.n_elements()
            )));
        }
        if self
            .dx
            .iter()
            .flatten()
            .chain(&self.dea)
            .chain(&self.dei)
            .chain(&self.dga)
            .any(|v| !v.is_finite())
        {
            return Err(crate::Error::InvalidInput(format!(
                "design field {:?} has non-finite entries",
                self.name
            )));
        }
        Ok(())
    }
}
