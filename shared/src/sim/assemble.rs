//! The contact LCP of one sub-step (MODEL.md §7) [C: Stewart–Trinkle 1996, Anitescu–Potra 1997].
//!
//! With the bilateral rows eliminated per fibre (`chain`), ν⁺_f = ν_free,f + A_f p_f. A contact
//! between segments of fibres f₁ and f₂ has a normal row and n_d friction rows (a polyhedral cone
//! around the normal, directions at equal angles), each a pair of 6-vectors — one per side. In
//! z = per contact `[p_n, β_1..β_nd, γ]` the LCP is
//!
//! ```text
//! [ W_nn  W_nt  0 ] [p_n]   [J_n ν_free + φ̃/h]
//! [ W_tn  W_tt  E ] [β  ] + [J_t ν_free       ]   ⊥ z ≥ 0,    W = J A Jᵀ (block by fibre)
//! [ μ     −Eᵀ   0 ] [γ  ]   [0                ]
//! ```
//!
//! φ̃ is the gap for a speculative contact (φ ≥ 0: the pair may close it in this step, no more);
//! an overlap within `allowed` is kept, not pushed out (pushing out at φ/h injects momentum that
//! persists); a deeper one is corrected by the fraction `baumgarte` per step [R].

use nalgebra::{DVector, Vector3};

use super::chain::{ChainDynamics, SegmentState};
use crate::lcp::{CscMatrix, Lcp, Matrix};

/// One contact's Jacobian rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactRows {
    /// The two fibres.
    pub fibre: [usize; 2],
    /// The two segments (index along each fibre).
    pub segment: [usize; 2],
    /// Per side, the rows `[t, r × t]` (normal first, then the friction directions); side 0 with
    /// the minus sign, so that the sum is the velocity of side 1 relative to side 0.
    pub rows: [Vec<[f64; 6]>; 2],
    /// Unit normal from side 0 to side 1.
    pub normal: Vector3<f64>,
    /// Gap φ, mm.
    pub gap: f64,
    /// Friction coefficient.
    pub mu: f64,
}

/// Two unit vectors perpendicular to `n` and each other; the first is n × `hint` when that is
/// well defined.
fn tangents(n: Vector3<f64>, hint: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let mut t1 = n.cross(&hint);
    if t1.norm() < 1e-6 {
        let e = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        t1 = n.cross(&e);
    }
    let t1 = t1.normalize();
    (t1, n.cross(&t1))
}

fn row(r: &Vector3<f64>, t: &Vector3<f64>, sign: f64) -> [f64; 6] {
    let rt = r.cross(t);
    [sign * t.x, sign * t.y, sign * t.z, sign * rt.x, sign * rt.y, sign * rt.z]
}

impl ContactRows {
    /// The rows of a contact at surface points `p` (on each capsule) with normal `n` (0 → 1).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        fibre: [usize; 2],
        segment: [usize; 2],
        s: [&SegmentState; 2],
        p: [Vector3<f64>; 2],
        n: Vector3<f64>,
        gap: f64,
        mu: f64,
        directions: usize,
    ) -> Self {
        let (t1, t2) = tangents(n, s[0].axis);
        let (r0, r1) = (p[0] - s[0].centre, p[1] - s[1].centre);
        let mut rows = [Vec::with_capacity(directions + 1), Vec::with_capacity(directions + 1)];
        let mut push = |t: Vector3<f64>| {
            rows[0].push(row(&r0, &t, -1.0));
            rows[1].push(row(&r1, &t, 1.0));
        };
        push(n);
        for k in 0..directions {
            let th = std::f64::consts::TAU * k as f64 / directions as f64;
            push(th.cos() * t1 + th.sin() * t2);
        }
        Self { fibre, segment, rows, normal: n, gap, mu }
    }

    /// Unknowns of this contact's block.
    pub fn block(&self) -> usize {
        self.rows[0].len() + 1
    }

    /// Row k's value on the velocities of the two fibres.
    pub fn row_velocity(&self, k: usize, nu: [&DVector<f64>; 2]) -> f64 {
        (0..2).map(|side| dot6(&self.rows[side][k], nu[side], 6 * self.segment[side])).sum()
    }
}

fn dot6(r: &[f64; 6], v: &DVector<f64>, o: usize) -> f64 {
    (0..6).map(|i| r[i] * v[o + i]).sum()
}

/// The normal row's constant term: relative normal velocity plus the gap term φ̃ / h.
pub fn normal_offset(gap: f64, h: f64, allowed: f64, correction: f64) -> f64 {
    if gap >= 0.0 {
        gap / h
    } else if gap >= -allowed {
        0.0
    } else {
        correction * (gap + allowed) / h
    }
}

/// What the assembly needs of each fibre: its eliminated dynamics and whether it moves under
/// impulses (a held fibre is kinematic).
pub struct FibreTerms<'a> {
    /// Per fibre.
    pub dynamics: &'a [ChainDynamics],
    /// Per fibre: false for kinematic fibres.
    pub dynamic: &'a [bool],
}

/// The LCP of the contacts `set` (indices into `contacts`); `offsets[c]` is contact c's φ̃ / h.
pub fn assemble(contacts: &[ContactRows], set: &[usize], f: &FibreTerms<'_>, offsets: &[f64]) -> Lcp {
    let bs: Vec<usize> = set.iter().map(|&c| contacts[c].block()).collect();
    let mut start = Vec::with_capacity(set.len());
    let mut n = 0;
    for b in &bs {
        start.push(n);
        n += b;
    }
    // (fibre, local contact, side) for every dynamic side, grouped by fibre.
    let mut sides: Vec<(usize, usize, usize)> = Vec::with_capacity(2 * set.len());
    for (lc, &c) in set.iter().enumerate() {
        for side in 0..2 {
            let fib = contacts[c].fibre[side];
            if f.dynamic[fib] {
                sides.push((fib, lc, side));
            }
        }
    }
    sides.sort_unstable();
    let mut trip: Vec<(usize, usize, f64)> = Vec::new();
    let mut y: Vec<f64> = Vec::new();
    let mut i = 0;
    while i < sides.len() {
        let fib = sides[i].0;
        let mut j = i;
        while j < sides.len() && sides[j].0 == fib {
            j += 1;
        }
        let a = &f.dynamics[fib].a;
        let group = &sides[i..j];
        for &(_, lb, sb) in group {
            let cb = &contacts[set[lb]];
            let ob = 6 * cb.segment[sb];
            for (kb, rb) in cb.rows[sb].iter().enumerate() {
                // y = A · row_b (the row lives in segment block ob).
                y.clear();
                y.resize(a.nrows(), 0.0);
                for (x, v) in rb.iter().enumerate() {
                    for (yi, ai) in y.iter_mut().zip(a.column(ob + x).iter()) {
                        *yi += v * ai;
                    }
                }
                for &(_, la, sa) in group {
                    let ca = &contacts[set[la]];
                    let oa = 6 * ca.segment[sa];
                    for (ka, ra) in ca.rows[sa].iter().enumerate() {
                        let v: f64 = (0..6).map(|i| ra[i] * y[oa + i]).sum();
                        if v != 0.0 {
                            trip.push((start[la] + ka, start[lb] + kb, v));
                        }
                    }
                }
            }
        }
        i = j;
    }
    let mut q = vec![0.0; n];
    for (lc, &c) in set.iter().enumerate() {
        let ct = &contacts[c];
        let nu = [&f.dynamics[ct.fibre[0]].v_free, &f.dynamics[ct.fibre[1]].v_free];
        let o = start[lc];
        let nd = ct.rows[0].len() - 1;
        for k in 0..=nd {
            q[o + k] = ct.row_velocity(k, nu);
        }
        q[o] += offsets[c];
        let g = o + nd + 1;
        trip.push((g, o, ct.mu));
        for k in 1..=nd {
            trip.push((o + k, g, 1.0));
            trip.push((g, o + k, -1.0));
        }
    }
    // Indices are in range by construction and entries finite (checked at the stage boundary).
    let m = CscMatrix::from_triplets(n, n, &trip).unwrap_or_else(|| unreachable!("contact LCP indices out of range"));
    Lcp::new(Matrix::Sparse(m), q)
        .and_then(|l| l.with_blocks(bs))
        .unwrap_or_else(|e| unreachable!("contact LCP is malformed: {e}"))
}

/// Adds the impulses `z` of the contacts `set` to the per-fibre generalised impulses `p`.
pub fn accumulate(contacts: &[ContactRows], set: &[usize], z: &[f64], p: &mut [DVector<f64>]) {
    let mut o = 0;
    for &c in set {
        let ct = &contacts[c];
        for side in 0..2 {
            let (fib, seg) = (ct.fibre[side], 6 * ct.segment[side]);
            for (k, r) in ct.rows[side].iter().enumerate() {
                let zk = z[o + k];
                if zk != 0.0 {
                    for x in 0..6 {
                        p[fib][seg + x] += r[x] * zk;
                    }
                }
            }
        }
        o += ct.block();
    }
}
