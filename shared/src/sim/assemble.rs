//! The contact LCP of one sub-step (docs/model.md §7) [C: Stewart–Trinkle 1996, Anitescu–Potra 1997].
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
//! persists); a deeper one is corrected by the fraction `contact_correction` per step [R].

use nalgebra::{DMatrix, DVector, Vector3};
use smallvec::SmallVec;

use super::chain::{ChainDynamics, SegmentState};
use crate::lcp::{CscMatrix, Lcp, Matrix};

/// One side's rows of a contact: inline up to the default's normal and 4 friction directions, so
/// that a sub-step's hundreds of contacts allocate nothing; more directions spill to the heap.
pub type Rows = SmallVec<[[f64; 6]; 5]>;

/// One contact's block of unknowns `[p_n, β, γ]`, inline up to the default's 6.
pub type Impulse = SmallVec<[f64; 6]>;

/// One contact's Jacobian rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactRows {
    /// The two fibres.
    pub fibre: [usize; 2],
    /// The two segments (index along each fibre).
    pub segment: [usize; 2],
    /// Which contact of the segment pair: 0 at its closest points; 1 and 2 at the ends of the
    /// stretch where nearly parallel segments face each other (`geometry::facing_ends`).
    pub point: usize,
    /// Per side, the rows `[t, r × t]` (normal first, then the friction directions); side 0 with
    /// the minus sign, so that the sum is the velocity of side 1 relative to side 0.
    pub rows: [Rows; 2],
    /// Unit normal from side 0 to side 1.
    pub normal: Vector3<f64>,
    /// Gap φ, mm.
    pub gap: f64,
    /// Friction coefficient.
    pub mu: f64,
    /// ½ n·(ω₁×(ω₁×r₁) − ω₀×(ω₀×r₀)), mm/ms²: the normal gap's second-order change per step², so
    /// that h × this, added to the normal row, accounts for the contact points' curved paths.
    pub curvature: f64,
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
        let mut rows = [Rows::with_capacity(directions + 1), Rows::with_capacity(directions + 1)];
        let mut push = |t: Vector3<f64>| {
            rows[0].push(row(&r0, &t, -1.0));
            rows[1].push(row(&r1, &t, 1.0));
        };
        push(n);
        let centripetal = |st: &SegmentState, r: &Vector3<f64>| st.w.cross(&st.w.cross(r));
        let curvature = 0.5 * n.dot(&(centripetal(s[1], &r1) - centripetal(s[0], &r0)));
        for k in 0..directions {
            let th = std::f64::consts::TAU * k as f64 / directions as f64;
            push(th.cos() * t1 + th.sin() * t2);
        }
        Self { fibre, segment, point: 0, rows, normal: n, gap, mu, curvature }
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
///
/// Per fibre, W_f = R_f A_f R_fᵀ over the rows of the contact sides on it (one dense product);
/// then column by column: the column of row k of contact c holds the entries of its (at most two)
/// fibres' W_f, and the cone's E, μ and −1 entries.
pub fn assemble(contacts: &[ContactRows], set: &[usize], f: &FibreTerms<'_>, offsets: &[f64]) -> Lcp {
    let bs: Vec<usize> = set.iter().map(|&c| contacts[c].block()).collect();
    let mut start = Vec::with_capacity(set.len());
    let mut n = 0;
    for b in &bs {
        start.push(n);
        n += b;
    }
    // Per fibre, the (local contact, side) pairs on it, in contact order.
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
    let mut group_of: std::collections::BTreeMap<usize, (usize, usize)> = std::collections::BTreeMap::new();
    let mut i = 0;
    while i < sides.len() {
        let mut j = i;
        while j < sides.len() && sides[j].0 == sides[i].0 {
            j += 1;
        }
        group_of.insert(sides[i].0, (i, j));
        i = j;
    }
    // Per fibre, W_f = R_f A_f R_fᵀ over the rows of its contact sides (one dense product per
    // fibre), and where each side sits in it.
    let mut blocks: Vec<(usize, usize, DMatrix<f64>)> = Vec::with_capacity(group_of.len());
    let mut place: Vec<[Option<(usize, usize)>; 2]> = vec![[None, None]; set.len()];
    for (&fib, &(g0, g1)) in &group_of {
        let a = &f.dynamics[fib].a;
        let rows_per: Vec<usize> = sides[g0..g1].iter().map(|&(_, lc, _)| contacts[set[lc]].rows[0].len()).collect();
        let total: usize = rows_per.iter().sum();
        let mut r = DMatrix::<f64>::zeros(total, a.nrows());
        let mut at = 0;
        for (q, &(_, lc, side)) in sides[g0..g1].iter().enumerate() {
            let ct = &contacts[set[lc]];
            let o = 6 * ct.segment[side];
            for (k, row) in ct.rows[side].iter().enumerate() {
                for (x, v) in row.iter().enumerate() {
                    r[(at + k, o + x)] = *v;
                }
            }
            place[lc][side] = Some((blocks.len(), at));
            at += rows_per[q];
        }
        let w = &r * (a * r.transpose());
        blocks.push((g0, g1, w));
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0);
    let nnz: usize = blocks.iter().map(|(_, _, w)| w.len()).sum::<usize>() + 2 * n;
    let mut row_idx: Vec<usize> = Vec::with_capacity(nnz);
    let mut values: Vec<f64> = Vec::with_capacity(nnz);
    // Each fibre's side gives its column's entries in increasing row order (its contacts are in
    // set order), so a column is the merge of at most two sorted runs and the cone's entry.
    let (mut run0, mut run1) = (Vec::new(), Vec::new());
    for (lb, &c) in set.iter().enumerate() {
        let cb = &contacts[c];
        let nd = cb.rows[0].len() - 1;
        let (o, g) = (start[lb], start[lb] + nd + 1);
        for kb in 0..=nd + 1 {
            if kb <= nd {
                for (slot, run) in place[lb].iter().zip([&mut run0, &mut run1]) {
                    run.clear();
                    let Some((bi, at)) = *slot else { continue };
                    let (g0, g1, w) = &blocks[bi];
                    let wc = w.column(at + kb);
                    // A contact of a fibre with itself has both sides here, one after the
                    // other: their entries share rows and are summed.
                    let group = &sides[*g0..*g1];
                    let (mut i, mut q) = (0, 0);
                    while q < group.len() {
                        let la = group[q].1;
                        let len = contacts[set[la]].rows[0].len();
                        let twice = group.get(q + 1).is_some_and(|e| e.1 == la);
                        for ka in 0..len {
                            let v = wc[i + ka] + if twice { wc[i + len + ka] } else { 0.0 };
                            if v != 0.0 {
                                run.push((start[la] + ka, v));
                            }
                        }
                        let sides_here = if twice { 2 } else { 1 };
                        i += sides_here * len;
                        q += sides_here;
                    }
                }
                // The cone: μ in row γ of the normal column, −1 in row γ of each friction column.
                let cone = [(g, if kb == 0 { cb.mu } else { -1.0 })];
                merge_into(&run0, &run1, &cone, &mut row_idx, &mut values);
            } else {
                // γ's column: E, a 1 in each friction row.
                for k in 1..=nd {
                    row_idx.push(o + k);
                    values.push(1.0);
                }
            }
            col_ptr.push(row_idx.len());
        }
    }
    let mut q = vec![0.0; n];
    for (lc, &c) in set.iter().enumerate() {
        let ct = &contacts[c];
        let nu = [&f.dynamics[ct.fibre[0]].v_free, &f.dynamics[ct.fibre[1]].v_free];
        let o = start[lc];
        for (k, qk) in q[o..o + ct.rows[0].len()].iter_mut().enumerate() {
            *qk = ct.row_velocity(k, nu);
        }
        q[o] += offsets[c];
    }
    // Rows are sorted and in range by construction; entries finite (checked at the stage boundary).
    let m = CscMatrix::from_parts(n, n, col_ptr, row_idx, values)
        .unwrap_or_else(|| unreachable!("contact LCP columns are malformed"));
    Lcp::new(Matrix::Sparse(m), q)
        .and_then(|l| l.with_blocks(bs))
        .unwrap_or_else(|e| unreachable!("contact LCP is malformed: {e}"))
}

/// Appends the merge of three runs sorted by row, summing the values of equal rows.
fn merge_into(a: &[(usize, f64)], b: &[(usize, f64)], c: &[(usize, f64)], rows: &mut Vec<usize>, vals: &mut Vec<f64>) {
    let (mut i, mut j, mut k) = (0, 0, 0);
    loop {
        let next = [a.get(i), b.get(j), c.get(k)].into_iter().flatten().map(|e| e.0).min();
        let Some(r) = next else { break };
        let mut v = 0.0;
        for (run, at) in [(a, &mut i), (b, &mut j), (c, &mut k)] {
            while let Some(&(rr, x)) = run.get(*at) {
                if rr != r {
                    break;
                }
                v += x;
                *at += 1;
            }
        }
        rows.push(r);
        vals.push(v);
    }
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

/// Three fibres and five contacts for tests: contacts sharing fibres, one between the same two
/// fibres twice, one of a fibre with itself; fibre 1 kinematic. `vy`: each fibre's y velocity.
#[cfg(test)]
pub(crate) struct TestScene {
    pub dynamics: Vec<ChainDynamics>,
    pub dynamic: [bool; 3],
    pub contacts: Vec<ContactRows>,
}

#[cfg(test)]
pub(crate) fn test_scene(vy: [f64; 3]) -> TestScene {
    use super::chain::{chain_dynamics, segments_from_points, SegmentInertia};
    let m = SegmentInertia { mass: 0.156, inertia_perp: 0.013, length: 1.0 };
    let chain = |y: f64, z: f64, vy: f64| {
        let pts: Vec<Vector3<f64>> = (0..4).map(|k| Vector3::new(f64::from(k), y + 0.1 * f64::from(k), z)).collect();
        segments_from_points(&pts, Vector3::new(1.0, vy, 0.0))
    };
    let fibres = [chain(0.0, 0.0, vy[0]), chain(0.012, 0.0, vy[1]), chain(-0.012, 0.01, vy[2])];
    let dynamics: Vec<ChainDynamics> = fibres.iter().map(|f| chain_dynamics(f, &m, None, 0.02, 0.2, 0.0)).collect();
    let mk = |fa: usize, sa: usize, fb: usize, sb: usize, n: Vector3<f64>| {
        let (a, b) = (&fibres[fa][sa], &fibres[fb][sb]);
        ContactRows::new([fa, fb], [sa, sb], [a, b], [a.centre, b.centre], n.normalize(), 0.001, 0.3, 4)
    };
    let contacts = vec![
        mk(0, 0, 1, 0, Vector3::new(0.0, 1.0, 0.0)),
        mk(0, 2, 2, 1, Vector3::new(0.0, -1.0, 0.5)),
        mk(2, 0, 1, 2, Vector3::new(0.0, 1.0, 1.0)),
        mk(0, 1, 2, 2, Vector3::new(0.2, -1.0, 0.0)),
        // A fibre touching itself (segments 0 and 2): both sides on one fibre.
        mk(2, 0, 2, 2, Vector3::new(0.0, 0.3, 1.0)),
    ];
    TestScene { dynamics, dynamic: [true, false, true], contacts }
}

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;

    use super::*;

    /// The column-by-column assembly equals W = J A Jᵀ formed densely, with the cone's entries,
    /// for contacts sharing fibres (and one contact between the same two fibres twice).
    #[test]
    fn assembly_equals_dense_delassus() {
        let TestScene { dynamics, dynamic, contacts } = test_scene([0.0; 3]);
        let set = [0, 1, 2, 3, 4];
        let offsets = [0.1, 0.2, 0.3, 0.4, 0.5];
        let terms = FibreTerms { dynamics: &dynamics, dynamic: &dynamic };
        let lcp = assemble(&contacts, &set, &terms, &offsets);
        let n = 30;
        assert_eq!(lcp.n(), n);
        // Dense J (rows × 3 fibres × 18) and block-diagonal A.
        let mut j = DMatrix::<f64>::zeros(25, 54);
        for (c, ct) in contacts.iter().enumerate() {
            for side in 0..2 {
                for (k, r) in ct.rows[side].iter().enumerate() {
                    for x in 0..6 {
                        j[(5 * c + k, 18 * ct.fibre[side] + 6 * ct.segment[side] + x)] += r[x];
                    }
                }
            }
        }
        let mut a = DMatrix::<f64>::zeros(54, 54);
        for f in 0..3 {
            if dynamic[f] {
                a.view_mut((18 * f, 18 * f), (18, 18)).copy_from(&dynamics[f].a);
            }
        }
        let w = &j * a * j.transpose();
        for c in 0..5 {
            for d in 0..5 {
                for k in 0..5 {
                    for l in 0..5 {
                        let (got, want) = (lcp.m.get(6 * c + k, 6 * d + l), w[(5 * c + k, 5 * d + l)]);
                        assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "{c}{k} {d}{l}: {got} vs {want}");
                    }
                }
            }
            let (o, g) = (6 * c, 6 * c + 5);
            assert_eq!(lcp.m.get(g, o), 0.3);
            for k in 1..5 {
                assert_eq!((lcp.m.get(o + k, g), lcp.m.get(g, o + k)), (1.0, -1.0));
            }
            assert_eq!(lcp.m.get(g, g), 0.0);
        }
        assert!(
            (lcp.q[6] - (contacts[1].row_velocity(0, [&dynamics[0].v_free, &dynamics[2].v_free]) + 0.2)).abs() < 1e-12
        );
    }
}
