//! Global vectors from the hyper-dual element force, assembled element by element (3n, all
//! dofs; the free part is what the adjoint uses): ∂R/∂p (`residual_design_derivative`),
//! K·φ (`tangent_action`), ∂K/∂p·φ (`tangent_design_action`) and ∂K/∂u[v]·φ
//! (`tangent_state_action`). No global matrix is formed.

use super::dual::HD;
use super::element::internal_force;
use super::vdual::VD;
use super::DesignField;
use crate::model::Model;

/// Element `k`'s force with ε₁ parts from the design field `d1` and/or the state direction
/// `v1`, and ε₂ parts from the state direction `v2` (all global 3n vectors).
fn element_force(
    model: &Model,
    k: usize,
    state: &[f64],
    d1: Option<&DesignField>,
    v1: Option<&[f64]>,
    v2: Option<&[f64]>,
) -> [HD; 6] {
    let el = &model.elements()[k];
    let [a, b] = el.nodes;
    let x = model.nodes();
    let dxa = d1.map_or([0.0; 2], |d| d.dx[a]);
    let dxb = d1.map_or([0.0; 2], |d| d.dx[b]);
    let x1 = [HD::new(x[a][0], dxa[0], 0.0), HD::new(x[a][1], dxa[1], 0.0)];
    let x2 = [HD::new(x[b][0], dxb[0], 0.0), HD::new(x[b][1], dxb[1], 0.0)];
    let ea = HD::new(el.section.ea, d1.map_or(0.0, |d| d.dea[k]), 0.0);
    let ei = HD::new(el.section.ei, d1.map_or(0.0, |d| d.dei[k]), 0.0);
    let gas = HD::new(el.section.gas, d1.map_or(0.0, |d| d.dga[k]), 0.0);
    let dofs = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2];
    let p: [HD; 6] = std::array::from_fn(|i| {
        let g = dofs[i];
        HD::new(state[g], v1.map_or(0.0, |v| v[g]), v2.map_or(0.0, |v| v[g]))
    });
    internal_force(x1, x2, ea, ei, gas, el.releases, &p)
}

fn scatter(model: &Model, k: usize, q: &[HD; 6], part: impl Fn(&HD) -> f64, out: &mut [f64]) {
    let [a, b] = model.elements()[k].nodes;
    for d in 0..3 {
        out[3 * a + d] += part(&q[d]);
        out[3 * b + d] += part(&q[3 + d]);
    }
}

/// ∂R/∂p = ∂f_int/∂p at `state` (3n) for the design field `d` (dead loads do not depend on
/// p). Only the elements the field touches are evaluated.
pub fn residual_design_derivative(model: &Model, state: &[f64], d: &DesignField) -> Vec<f64> {
    let mut out = vec![0.0; model.n_dofs()];
    for (k, el) in model.elements().iter().enumerate() {
        if d.touches(k, el.nodes) {
            let q = element_force(model, k, state, Some(d), None, None);
            scatter(model, k, &q, |h| h.e1, &mut out);
        }
    }
    out
}

/// Design fields evaluated together in one pass of the element force (`VD<LANES>`).
const LANES: usize = 8;

/// ∂R/∂p (3n each) at `state` for every field of `fields`: the same vectors as
/// [`residual_design_derivative`] field by field, in one evaluation of each touched element
/// per group of [`LANES`] fields over the N-direction dual [`VD`] (the element's value part is
/// computed once per group instead of once per field).
pub fn residual_design_derivatives(
    model: &Model,
    state: &[f64],
    fields: &[DesignField],
) -> Vec<Vec<f64>> {
    let mut out = vec![vec![0.0; model.n_dofs()]; fields.len()];
    for (group, outs) in fields.chunks(LANES).zip(out.chunks_mut(LANES)) {
        for (k, el) in model.elements().iter().enumerate() {
            if !group.iter().any(|f| f.touches(k, el.nodes)) {
                continue;
            }
            let [a, b] = el.nodes;
            let dofs = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2];
            let q = element_design_force(model, state, group, k);
            for (i, o) in outs.iter_mut().enumerate() {
                for (j, &g) in dofs.iter().enumerate() {
                    o[g] += q[j].d[i];
                }
            }
        }
    }
    out
}

/// Element `k`'s internal force at `state` with, per lane, its derivative along one field of
/// `group` (at most LANES fields): the one VD evaluation both design products need.
fn element_design_force(
    model: &Model,
    state: &[f64],
    group: &[DesignField],
    k: usize,
) -> [VD<LANES>; 6] {
    let x = model.nodes();
    let el = &model.elements()[k];
    let [a, b] = el.nodes;
    let lane = |g: &dyn Fn(&DesignField) -> f64| -> [f64; LANES] {
        std::array::from_fn(|i| group.get(i).map_or(0.0, g))
    };
    let coord = |n: usize, c: usize| VD {
        re: x[n][c],
        d: lane(&|f| f.dx[n][c]),
    };
    let x1 = [coord(a, 0), coord(a, 1)];
    let x2 = [coord(b, 0), coord(b, 1)];
    let ea = VD {
        re: el.section.ea,
        d: lane(&|f| f.dea[k]),
    };
    let ei = VD {
        re: el.section.ei,
        d: lane(&|f| f.dei[k]),
    };
    let gas = VD {
        re: el.section.gas,
        d: lane(&|f| f.dga[k]),
    };
    let dofs = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2];
    let p: [VD<LANES>; 6] = std::array::from_fn(|i| VD::constant(state[dofs[i]]));
    internal_force(x1, x2, ea, ei, gas, el.releases, &p)
}

/// ψᵀ ∂R/∂p at `state` for every field of `fields`, `psi` a global vector (3n; only its free
/// entries count, fixed ones must be 0): the same numbers as the dot products of `psi` with
/// [`residual_design_derivatives`], accumulated element by element in the same VD pass
/// without storing the per-field vectors (the adjoint needs nothing else).
pub fn adjoint_design_products(
    model: &Model,
    state: &[f64],
    fields: &[DesignField],
    psi: &[f64],
) -> Vec<f64> {
    let mut out = vec![0.0; fields.len()];
    for (group, outs) in fields.chunks(LANES).zip(out.chunks_mut(LANES)) {
        for (k, el) in model.elements().iter().enumerate() {
            let [a, b] = el.nodes;
            let dofs = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2];
            if dofs.iter().all(|&g| psi[g] == 0.0) || !group.iter().any(|f| f.touches(k, el.nodes))
            {
                continue;
            }
            let q = element_design_force(model, state, group, k);
            for (i, o) in outs.iter_mut().enumerate() {
                *o += (0..6).map(|j| psi[dofs[j]] * q[j].d[i]).sum::<f64>();
            }
        }
    }
    out
}

/// K(u)·φ (3n) at `state`, `phi` a global direction (zero at fixed dofs).
pub fn tangent_action(model: &Model, state: &[f64], phi: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; model.n_dofs()];
    for k in 0..model.n_elements() {
        let q = element_force(model, k, state, None, None, Some(phi));
        scatter(model, k, &q, |h| h.e2, &mut out);
    }
    out
}

/// (∂K/∂p)·φ (3n) at `state` for the design field `d`.
pub fn tangent_design_action(
    model: &Model,
    state: &[f64],
    d: &DesignField,
    phi: &[f64],
) -> Vec<f64> {
    let mut out = vec![0.0; model.n_dofs()];
    for (k, el) in model.elements().iter().enumerate() {
        if d.touches(k, el.nodes) {
            let q = element_force(model, k, state, Some(d), None, Some(phi));
            scatter(model, k, &q, |h| h.e12, &mut out);
        }
    }
    out
}

/// (∂K/∂u[v])·φ (3n) at `state`: the second derivative of f_int along `v` and `phi`.
pub fn tangent_state_action(model: &Model, state: &[f64], v: &[f64], phi: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; model.n_dofs()];
    for k in 0..model.n_elements() {
        let q = element_force(model, k, state, None, Some(v), Some(phi));
        scatter(model, k, &q, |h| h.e12, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::finray::{Connection, FinRayParams};
    use crate::sensitivity::finray_design::FinRayDesign;

    /// The grouped VD evaluation equals the hyper-dual one field by field (all variables of
    /// a simple-connected finger, more than one group), at a deformed state.
    #[test]
    fn grouped_design_derivatives_equal_the_hyper_dual_ones() {
        let p = FinRayParams {
            n_crossbeams: 4,
            connection: Connection::Simple,
            top_angle: Some(0.5),
            elems_per_segment: 3,
            ..FinRayParams::default()
        };
        let d = FinRayDesign::new(&p).unwrap();
        let v = d.initial_values();
        let model = d.model(&v).unwrap();
        let mut fields = d.fields(&v, &d.all_variables()).unwrap();
        assert!(fields.len() > LANES);
        fields[0]
            .dga
            .iter_mut()
            .enumerate()
            .for_each(|(k, g)| *g = k as f64);
        let state: Vec<f64> = (0..model.n_dofs())
            .map(|g| 1e-3 * ((g as f64 * 0.618).fract() - 0.5))
            .collect();
        let all = residual_design_derivatives(&model, &state, &fields);
        let psi: Vec<f64> = (0..model.n_dofs())
            .map(|g| {
                if model.free_index()[g] == crate::model::NOT_FREE {
                    0.0
                } else {
                    (g as f64 * 0.37).sin()
                }
            })
            .collect();
        let products = adjoint_design_products(&model, &state, &fields, &psi);
        for (rp, got) in all.iter().zip(&products) {
            let want: f64 = rp.iter().zip(&psi).map(|(a, b)| a * b).sum();
            let big = rp.iter().zip(&psi).map(|(a, b)| (a * b).abs()).sum::<f64>();
            assert!(
                (got - want).abs() <= 1e-13 * big.max(1e-300),
                "{got} vs {want}"
            );
        }
        for (f, got) in fields.iter().zip(&all) {
            let want = residual_design_derivative(&model, &state, f);
            let big = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (a, b) in got.iter().zip(&want) {
                assert!(
                    (a - b).abs() <= 1e-13 * big.max(1e-300),
                    "{}: {a} vs {b}",
                    f.name
                );
            }
        }
    }
}
