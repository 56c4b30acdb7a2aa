//! The contact islands of a step's LCP, and two checks on an island's contacts: whether it needs
//! solving at all, and how far a solved contact left its friction cone.

use std::collections::BTreeMap;

use super::assemble::{ContactRows, FibreTerms};
use crate::evaluate::UnionFind;

/// True when z = 0 solves the island's LCP (q ≥ 0: every contact separating or sliding apart
/// without any impulse), read off the free velocities without assembling it.
pub fn island_is_static(cands: &[ContactRows], island: &[usize], terms: &FibreTerms<'_>, offsets: &[f64]) -> bool {
    island.iter().all(|&c| {
        let ct = &cands[c];
        let nu = [&terms.dynamics[ct.fibre[0]].v_free, &terms.dynamics[ct.fibre[1]].v_free];
        (0..ct.rows[0].len()).all(|k| ct.row_velocity(k, nu) + if k == 0 { offsets[c] } else { 0.0 } >= 0.0)
    })
}

/// Σβ − μ p_n of a contact's block, relative to `pn_max`, the largest impulse of its LCP (floored
/// at the smallest positive number).
pub fn cone_excess(c: &ContactRows, block: &[f64], pn_max: f64) -> f64 {
    let nd = c.rows[0].len() - 1;
    let sum: f64 = block[1..=nd].iter().sum();
    ((sum - c.mu * block[0]) / pn_max).max(0.0)
}

/// The contact islands of `set`: connected through shared dynamic fibres (kinematic fibres do
/// not connect). Deterministic order: by the lowest contact index of each island.
pub fn islands(cands: &[ContactRows], set: &[usize], dynamic: &[bool], fibres: usize, split: bool) -> Vec<Vec<usize>> {
    if set.is_empty() {
        return Vec::new();
    }
    if !split {
        return vec![set.to_vec()];
    }
    let mut uf = UnionFind::new(fibres);
    for &c in set {
        let [a, b] = cands[c].fibre;
        if dynamic[a] && dynamic[b] {
            uf.union(a, b);
        }
    }
    let mut by_root: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    let mut order: Vec<(usize, usize)> = Vec::new();
    for &c in set {
        let [a, b] = cands[c].fibre;
        let f = if dynamic[a] { a } else { b };
        let root = uf.find(f);
        let entry = by_root.entry(root).or_default();
        if entry.is_empty() {
            order.push((c, root));
        }
        entry.push(c);
    }
    order.into_iter().filter_map(|(_, root)| by_root.remove(&root)).collect()
}
