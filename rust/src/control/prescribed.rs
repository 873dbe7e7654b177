//! Prescribed displacements: a set of dofs driven to given values, incrementally, the rest
//! free (and optionally loaded); the forces needed to hold the prescribed dofs come back as
//! reactions.
//!
//! Prescribed dofs are supports with non-zero values: [`constrained_model`] builds a model
//! whose fixed set is the original supports ∪ the prescribed dofs (its own pattern and
//! symbolic factorization, sharing nothing mutable with the original). [`PrescribedSolver`]
//! builds it once and solves any number of prescribed-value cases on it.
//!
//! Step `λ → λ + Δλ` (prescribed dofs at `λ·ū`, loads at `λ·F`): the predictor is the tangent
//! extrapolation `K_ff δu_f = −K_fc δū + Δλ F_f` at the converged state, then Newton at fixed
//! prescribed values. Steps that fail are cut and retried, steps regrow after fast
//! convergence (the same step control as load control, [`LoadControl`]). Because the
//! prescribed dofs are eliminated, the solve passes load maxima (limit points in the load)
//! as long as the tangent with those dofs held stays regular.

use super::{newton_fixed_load, Failure, Path, StepFailure, Workspace};
use crate::control::load::LoadControl;
use crate::element;
use crate::error::{dof_name, invalid, Error, Result};
use crate::linalg::FactorError;
use crate::model::{Model, ModelSpec, NOT_FREE};

/// A model identical to `model` with the global dofs `extra` fixed too.
///
/// Errors: a dof out of range, repeated, already fixed by a support, or a dropped rotation
/// (a node whose every element end is released has no rotation dof to prescribe).
pub fn constrained_model(model: &Model, extra: &[usize]) -> Result<Model> {
    let n = model.n_nodes();
    let mut fixed: Vec<[bool; 3]> = (0..n)
        .map(|i| std::array::from_fn(|d| model.fixed()[3 * i + d]))
        .collect();
    for &dof in extra {
        if dof >= model.n_dofs() {
            return Err(invalid(format!(
                "prescribed dof {dof} (node {}) is out of range: the model has {n} nodes",
                dof / 3
            )));
        }
        let (node, d) = (dof / 3, dof % 3);
        if model.fixed()[dof] {
            return Err(invalid(format!(
                "dof {} of node {node} is fixed by a support and cannot be prescribed",
                dof_name(d)
            )));
        }
        if model.free_index()[dof] == NOT_FREE {
            return Err(invalid(format!(
                "node {node} has no rotation dof (every element end there is released): theta cannot be prescribed"
            )));
        }
        if fixed[node][d] {
            return Err(invalid(format!(
                "dof {} of node {node} is prescribed twice",
                dof_name(d)
            )));
        }
        fixed[node][d] = true;
    }
    let els = model.elements();
    // E·A and E·I are what the element uses: rebuild with E = 1, A = EA, I = EI.
    let spec = ModelSpec {
        nodes: model.nodes().to_vec(),
        elements: els.iter().map(|e| e.nodes).collect(),
        e: vec![1.0; els.len()],
        area: els.iter().map(|e| e.section.ea).collect(),
        inertia: els.iter().map(|e| e.section.ei).collect(),
        fixed,
        releases: els.iter().map(|e| e.releases).collect(),
    };
    let mut constrained = Model::new(spec)?;
    // The section is the whole section: the shear rigidity (Timoshenko) is carried over too.
    let gas: Vec<f64> = els.iter().map(|e| e.section.gas).collect();
    constrained.set_shear_rigidity(&gas)?;
    Ok(constrained)
}

/// The result of a prescribed-displacement solve.
#[derive(Clone, Debug, Default)]
pub struct PrescribedPath {
    /// the equilibrium path; `load_factors` are the fractions λ of the prescribed values (and
    /// loads); `reactions` are at the supports and the prescribed dofs
    pub path: Path,
    /// per converged state: the force (N, or N·m for a rotation) the constraint exerts on the
    /// structure at each prescribed dof, in the order the dofs were given
    pub forces: Vec<Vec<f64>>,
}

/// Prescribed-displacement solves on one model and one set of prescribed dofs: the
/// constrained model (pattern, symbolic factorization) is built once, here.
#[derive(Debug)]
pub struct PrescribedSolver {
    constrained: Model,
    dofs: Vec<usize>,
}

fn boxed(error: Error, path: Path) -> Box<Failure> {
    Box::new(Failure { error, path })
}

impl PrescribedSolver {
    /// Prescribe the global dofs `dofs` (`3·node + k`, k = 0 u, 1 w, 2 θ) of `model`.
    pub fn new(model: &Model, dofs: &[usize]) -> Result<Self> {
        if dofs.is_empty() {
            return Err(invalid("no dof is prescribed"));
        }
        Ok(Self {
            constrained: constrained_model(model, dofs)?,
            dofs: dofs.to_vec(),
        })
    }

    /// The model with the prescribed dofs fixed.
    pub fn constrained(&self) -> &Model {
        &self.constrained
    }

    pub fn dofs(&self) -> &[usize] {
        &self.dofs
    }

    /// Drive the prescribed dofs from 0 to `values` (m or rad, one per dof) with the loads
    /// `fref` (3n; the load at a prescribed dof is irrelevant: the constraint takes it)
    /// scaled by the same factor λ, from the undeformed state.
    pub fn solve(
        &self,
        values: &[f64],
        fref: &[f64],
        ctl: &LoadControl,
    ) -> std::result::Result<PrescribedPath, Box<Failure>> {
        let model = &self.constrained;
        let mut out = PrescribedPath::default();
        let check = ctl.validate().and_then(|_| {
            if values.len() != self.dofs.len() {
                return Err(invalid(format!(
                    "{} prescribed values for {} prescribed dofs",
                    values.len(),
                    self.dofs.len()
                )));
            }
            if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                return Err(invalid(format!(
                    "prescribed value {k} (node {}, dof {}) is not finite",
                    self.dofs[k] / 3,
                    dof_name(self.dofs[k] % 3)
                )));
            }
            if fref.len() != model.n_dofs() {
                return Err(invalid(format!(
                    "load vector has {} entries, expected {}",
                    fref.len(),
                    model.n_dofs()
                )));
            }
            if fref.iter().any(|v| !v.is_finite()) {
                return Err(invalid("load vector is not finite"));
            }
            Ok(())
        });
        if let Err(e) = check {
            return Err(boxed(e, out.path));
        }
        let fref_norm = fref.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut ws = Workspace::new(model);
        let nd = model.n_dofs();
        let mut state = vec![0.0; nd];
        let mut trial = state.clone();
        // prescribed increment per global dof for a unit step in λ
        let mut ubar = vec![0.0; nd];
        for (&d, &v) in self.dofs.iter().zip(values) {
            ubar[d] = v;
        }
        // elements touching a prescribed dof (the coupling K_fc lives there)
        let coupled: Vec<usize> = model
            .elements()
            .iter()
            .enumerate()
            .filter(|(_, el)| {
                el.nodes
                    .iter()
                    .any(|&nd| (0..3).any(|d| ubar[3 * nd + d] != 0.0))
            })
            .map(|(k, _)| k)
            .collect();
        let mut rhs = vec![0.0; model.n_free()];

        let record = |out: &mut PrescribedPath, ws: &Workspace, lambda: f64| {
            out.forces.push(
                self.dofs
                    .iter()
                    .map(|&d| ws.fint[d] - lambda * fref[d])
                    .collect(),
            );
        };
        let finish = |mut out: PrescribedPath, ws: &Workspace| -> PrescribedPath {
            for s in out.path.states.iter_mut() {
                model.complete_state(s);
            }
            out.path.n_factorizations = ws.n_factorizations;
            out.path.extended_precision = ws.extended == Some(true);
            out
        };

        out.path.push(0.0, &state, 0, 0.0, 0.0);
        ws.assemble(&state);
        record(&mut out, &ws, 0.0);
        match ws.factorize() {
            Ok(inertia) => out.path.negative_pivots[0] = Some(inertia.negative),
            Err(FactorError::Singular { free_dof, ratio }) => {
                let detail = format!(
                    "the tangent stiffness of the undeformed structure with the prescribed dofs held is singular (pivot ratio {ratio:.1e})"
                );
                let e = ws.mechanism_error(free_dof, &detail);
                return Err(boxed(e, finish(out, &ws).path));
            }
            Err(FactorError::NotFinite) => {
                return Err(boxed(
                    invalid("the undeformed tangent is not finite"),
                    finish(out, &ws).path,
                ))
            }
        }

        let grid = ctl.increments.map(|n| n as f64);
        let max_step = grid.map_or(1.0, |n| 1.0 / n);
        let mut step = max_step;
        let mut lambda = 0.0f64;
        // the factorization in `ws` is the tangent at `state`
        let mut factor_at_state = true;
        const EPS: f64 = 1e-12;
        while lambda < 1.0 - EPS {
            let target = super::load::next_target(lambda, step, grid);
            let dl = target - lambda;
            // Tangent predictor at the converged state.
            let mut predicted = 0.0f64;
            let outcome = (|| {
                if !factor_at_state {
                    ws.assembled = false;
                    ws.assemble(&state);
                    ws.factorize().map_err(|e| match e {
                        FactorError::Singular { free_dof, .. } => {
                            StepFailure::Singular { free_dof }
                        }
                        FactorError::NotFinite => StepFailure::NotFinite,
                    })?;
                    factor_at_state = true;
                }
                for (r, &g) in rhs.iter_mut().zip(&ws.free_dofs) {
                    *r = dl * fref[g];
                }
                let fi = model.free_index();
                for &k in &coupled {
                    let el = &model.elements()[k];
                    let p = model.element_dofs(k, &state);
                    let (_, kt) =
                        element::force_and_tangent(&el.geometry, &el.section, el.releases, &p);
                    let [a, b] = el.nodes;
                    let dofs = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2];
                    for (i, &gi) in dofs.iter().enumerate() {
                        if fi[gi] == NOT_FREE {
                            continue;
                        }
                        for (j, &gj) in dofs.iter().enumerate() {
                            if ubar[gj] != 0.0 {
                                rhs[fi[gi]] -= kt[(i, j)] * dl * ubar[gj];
                            }
                        }
                    }
                }
                ws.factor.solve_in_place(&mut rhs);
                trial.copy_from_slice(&state);
                for ((&g, &d), w) in ws.free_dofs.iter().zip(&rhs).zip(&ws.disp_weight) {
                    if !d.is_finite() {
                        return Err(StepFailure::NotFinite);
                    }
                    trial[g] += d;
                    predicted = predicted.max((d * w).abs());
                }
                for &d in &self.dofs {
                    trial[d] = target * ubar[d];
                }
                ws.assembled = false;
                factor_at_state = false;
                let stats =
                    newton_fixed_load(&mut ws, &mut trial, target, fref, fref_norm, &ctl.newton)?;
                // Reject a step that moved far more than its predictor (a jump to a remote
                // branch); with a zero predictor there is nothing to compare.
                let change = ws
                    .free_dofs
                    .iter()
                    .zip(&ws.disp_weight)
                    .map(|(&g, w)| ((trial[g] - state[g]) * w).abs())
                    .fold(0.0, f64::max);
                let scale = predicted.max(1e-12);
                if predicted > 0.0 && change / scale > ctl.max_jump {
                    return Err(StepFailure::Jumped {
                        ratio: change / scale,
                    });
                }
                Ok(stats)
            })();
            match outcome {
                Ok(stats) => {
                    std::mem::swap(&mut state, &mut trial);
                    lambda = target;
                    out.path.n_iterations += stats.iterations;
                    let bound = ws.residual_bound(ctl.newton.tol, stats.residual);
                    out.path
                        .push(lambda, &state, stats.iterations, stats.residual, bound);
                    // `ws` holds the assembly of the converged state.
                    record(&mut out, &ws, lambda);
                    // Exact tangent there: the next predictor and the stability count.
                    match ws.factorize() {
                        Ok(inertia) => {
                            let last = out.path.states.len() - 1;
                            out.path.negative_pivots[last] = Some(inertia.negative);
                            factor_at_state = true;
                        }
                        Err(_) => factor_at_state = false,
                    }
                    if ctl.adaptive && stats.iterations_to_floor <= ctl.fast_iterations {
                        step = (step * 1.5).min(max_step);
                    }
                }
                Err(why) => {
                    if let Some(e) = why.hard_stop() {
                        ws.assembled = false;
                        ws.assemble(&state);
                        out.path.reactions = ws.reactions(lambda, fref);
                        let path = finish(out, &ws).path;
                        return Err(boxed(e, path));
                    }
                    out.path.n_cuts += 1;
                    let cut = if matches!(why, StepFailure::NotFinite) {
                        0.25
                    } else {
                        0.5
                    };
                    factor_at_state = false;
                    if !ctl.adaptive || step * cut < ctl.min_step {
                        let hint = if ctl.adaptive {
                            " The structure with the prescribed dofs held may be at a bifurcation or \
                             limit point in the prescribed displacement; try other prescribed dofs or smaller values."
                        } else {
                            " Adaptive step cutting is off (adaptive=False)."
                        };
                        let msg = format!(
                            "prescribed-displacement step from λ = {lambda:.6} to {target:.6} failed: {why}; \
                             the step was cut to {step:.2e} of the total.{hint}"
                        );
                        ws.assembled = false;
                        ws.assemble(&state);
                        out.path.reactions = ws.reactions(lambda, fref);
                        let path = finish(out, &ws).path;
                        return Err(boxed(Error::Convergence(msg), path));
                    }
                    step *= cut;
                }
            }
        }
        ws.assembled = false;
        ws.assemble(&state);
        out.path.reactions = ws.reactions(lambda, fref);
        Ok(finish(out, &ws))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::load;

    /// Cantilever along +x, L = 1, EI = 1, EA = 1e4, clamped at node 0.
    fn cantilever(n: usize) -> Model {
        let nodes = (0..=n).map(|i| [i as f64 / n as f64, 0.0]).collect();
        let elements = (0..n).map(|i| [i, i + 1]).collect();
        let mut fixed = vec![[false; 3]; n + 1];
        fixed[0] = [true; 3];
        Model::new(ModelSpec {
            nodes,
            elements,
            e: vec![1.0; n],
            area: vec![1e4; n],
            inertia: vec![1.0; n],
            fixed,
            releases: vec![],
        })
        .unwrap()
    }

    #[test]
    fn small_prescribed_tip_deflection_needs_the_linear_force_3ei_over_l3() {
        // Linear beam theory: a tip deflection δ needs P = 3EI δ / L³ (Euler–Bernoulli).
        let n = 16;
        let model = cantilever(n);
        let solver = PrescribedSolver::new(&model, &[3 * n + 1]).unwrap();
        let delta = 1e-6;
        let out = solver
            .solve(
                &[delta],
                &vec![0.0; model.n_dofs()],
                &LoadControl::default(),
            )
            .unwrap();
        let p = out.forces.last().unwrap()[0];
        assert!((p / (3.0 * delta) - 1.0).abs() < 1e-5, "P = {p}");
    }

    #[test]
    fn prescribed_tip_deflection_of_a_timoshenko_cantilever_needs_the_shear_flexible_force() {
        // Timoshenko beam theory (exact for this element under a tip force): a tip deflection
        // δ needs P = δ / (L³/(3EI) + L/(κGA)); L = 1, EI = 1, κGA = 5 → P/δ = 1/(1/3 + 1/5).
        let n = 5;
        let mut model = cantilever(n);
        model.set_shear_rigidity(&[5.0; 5]).unwrap();
        let solver = PrescribedSolver::new(&model, &[3 * n + 1]).unwrap();
        let delta = 1e-6;
        let zero = vec![0.0; model.n_dofs()];
        let out = solver
            .solve(&[delta], &zero, &LoadControl::default())
            .unwrap();
        let p = out.forces.last().unwrap()[0];
        let exact = 1.0 / (1.0 / 3.0 + 1.0 / 5.0);
        assert!(
            (p / delta / exact - 1.0).abs() < 1e-5,
            "P/δ = {}",
            p / delta
        );
        // and the forward solve under that force moves the tip by δ
        let mut loads = vec![[0.0; 3]; n + 1];
        loads[n] = [0.0, p, 0.0];
        let fref = model.load_vector(&loads, &[]).unwrap();
        let fwd = load::solve(&model, &fref, &LoadControl::default()).unwrap();
        let w = fwd.states.last().unwrap()[3 * n + 1];
        assert!((w / delta - 1.0).abs() < 1e-5, "w = {w}");
    }

    #[test]
    fn prescribed_tip_displacement_and_load_control_with_its_force_agree() {
        let n = 16;
        let model = cantilever(n);
        // Large deflection: tip (u, w) driven to a point of the elastica region.
        let dofs = [3 * n, 3 * n + 1];
        let solver = PrescribedSolver::new(&model, &dofs).unwrap();
        let out = solver
            .solve(
                &[-0.1, -0.4],
                &vec![0.0; model.n_dofs()],
                &LoadControl::default(),
            )
            .unwrap();
        let f = out.forces.last().unwrap();
        let mut loads = vec![[0.0; 3]; n + 1];
        loads[n] = [f[0], f[1], 0.0];
        let fref = model.load_vector(&loads, &[]).unwrap();
        let fwd = load::solve(&model, &fref, &LoadControl::default()).unwrap();
        let s = fwd.states.last().unwrap();
        assert!((s[3 * n] + 0.1).abs() < 1e-7, "u = {}", s[3 * n]);
        assert!((s[3 * n + 1] + 0.4).abs() < 1e-7, "w = {}", s[3 * n + 1]);
        let sp = out.path.states.last().unwrap();
        for (a, b) in s.iter().zip(sp) {
            assert!((a - b).abs() < 1e-7);
        }
    }

    #[test]
    fn bad_prescribed_dofs_are_named_errors() {
        let model = cantilever(4);
        assert!(matches!(
            PrescribedSolver::new(&model, &[1]),
            Err(Error::InvalidInput(_))
        ));
        assert!(matches!(
            PrescribedSolver::new(&model, &[100]),
            Err(Error::InvalidInput(_))
        ));
        assert!(matches!(
            PrescribedSolver::new(&model, &[13, 13]),
            Err(Error::InvalidInput(_))
        ));
        let s = PrescribedSolver::new(&model, &[13]).unwrap();
        let f = vec![0.0; model.n_dofs()];
        let r = s.solve(&[f64::NAN], &f, &LoadControl::default());
        assert!(matches!(r, Err(b) if matches!(b.error, Error::InvalidInput(_))));
    }
}
