//! Block projected Gauss–Seidel on the contact LCP without assembling it [C: the velocity-based
//! NSGS of Moreau/Jean and of Bullet/ODE, on `assemble`'s Stewart–Trinkle blocks].
//!
//! The assembled LCP has W = J A Jᵀ with A block-diagonal by fibre. PGS needs of W only each
//! contact's own block W_cc and the products W z, and W z = J ν with ν = ν_free + A Jᵀ z, the
//! fibres' velocities. So each fibre's ν is kept up to date as a contact's impulse changes
//! (Δν_f = A_f J_c,fᵀ Δz_c, precomputed per contact row as G = A_f rᵀ), and a contact's w is read
//! off ν when its turn comes. A sweep then costs O(contacts × rows × fibre dofs), and the
//! sparse matrix (tens of thousands of entries per island) is only built when PGS fails and the
//! general solver takes over. This is a [`BlockOperator`]: `lcp::pgs` runs its sweeps (the same
//! iteration as on the assembled LCP: same order, same local solves by Lemke, same skip rule;
//! only rounding differs) and `lcp::policy` decides what follows.

// Rows k, sides s and blocks are indexed together in this kernel: index loops read clearer
// than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use super::assemble::{ContactRows, FibreTerms};
use crate::lcp::pgs::{self, BlockOperator};
use crate::lcp::problem::norm2;
use crate::lcp::{DenseMatrix, Matrix};

/// One contact's precomputed terms.
#[derive(Clone, Debug)]
struct Block {
    /// Offset of the block in z.
    at: usize,
    /// Friction directions n_d.
    nd: usize,
    /// Local fibre index per side, None for a kinematic fibre.
    side: [Option<usize>; 2],
    /// Per side, where its G starts in [`Workspace::g`]: rows k one after another, G = A_f[:, seg]
    /// r_kᵀ (the fibre's velocity change per unit impulse, 6 N_s values a row).
    g: [usize; 2],
}

/// What an island's operator keeps from island to island: its buffers only, so that once they
/// have grown to the largest island a sub-step's solves allocate nothing but their answers. No
/// value carries over.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    /// Per scene fibre, its local index (`usize::MAX` when not in the island).
    local: Vec<usize>,
    /// Per local fibre, the scene fibre.
    fibres: Vec<usize>,
    /// Per local fibre, where its velocities start in `nu`.
    nu_at: Vec<usize>,
    /// The local fibres' velocities, one after another.
    nu: Vec<f64>,
    blocks: Vec<Block>,
    /// Every block's G, per side, one after another.
    g: Vec<f64>,
    /// Per block, its own matrix `[W_cc E; μ −Eᵀ 0]`, dense.
    m: Vec<Matrix>,
    /// z = 0 and w there, for the error's scale.
    zeros: Vec<f64>,
    w0: Vec<f64>,
    /// The PGS run's buffers.
    pub scratch: pgs::Scratch,
}

/// The contacts `island` of a sub-step as a [`BlockOperator`]: one block `[p_n, β, γ]` per
/// contact, the fibres' velocities ν as the state.
pub struct ContactOperator<'a> {
    contacts: &'a [ContactRows],
    island: &'a [usize],
    f: &'a FibreTerms<'a>,
    offsets: &'a [f64],
    fibres: &'a [usize],
    nu_at: &'a [usize],
    nu: &'a mut Vec<f64>,
    blocks: &'a [Block],
    g: &'a [f64],
    m: &'a [Matrix],
    n: usize,
    scale: f64,
}

impl<'a> ContactOperator<'a> {
    /// The operator of the contacts `island` (indices into `contacts`) with the fibres' terms `f`
    /// and the contacts' normal offsets (gap / h), in the buffers of `ws` (all but its
    /// `scratch`, which is returned beside it for the PGS run).
    pub fn new(
        ws: &'a mut Workspace,
        contacts: &'a [ContactRows],
        island: &'a [usize],
        f: &'a FibreTerms<'a>,
        offsets: &'a [f64],
    ) -> (Self, &'a mut pgs::Scratch) {
        let Workspace { local, fibres, nu_at, nu, blocks, g, m: ms, zeros, w0, scratch } = ws;
        // Local fibres, their velocity offsets (6 per segment) and free velocities.
        local.clear();
        local.resize(f.dynamics.len(), usize::MAX);
        fibres.clear();
        nu_at.clear();
        let mut dofs = 0;
        for &c in island {
            for &fib in &contacts[c].fibre {
                if f.dynamic[fib] && local[fib] == usize::MAX {
                    local[fib] = fibres.len();
                    fibres.push(fib);
                    nu_at.push(dofs);
                    dofs += f.dynamics[fib].v_free.len();
                }
            }
        }
        blocks.clear();
        g.clear();
        let mut at = 0;
        for (bi, &c) in island.iter().enumerate() {
            let ct = &contacts[c];
            let nd = ct.rows[0].len() - 1;
            let side = [0, 1].map(|s| (f.dynamic[ct.fibre[s]]).then(|| local[ct.fibre[s]]));
            let mut g_at = [0; 2];
            for s in 0..2 {
                g_at[s] = g.len();
                if side[s].is_some() {
                    let a = &f.dynamics[ct.fibre[s]].a;
                    g.resize(g_at[s] + a.nrows() * ct.rows[s].len(), 0.0);
                    for (r, out) in ct.rows[s].iter().zip(g[g_at[s]..].chunks_exact_mut(a.nrows())) {
                        columns_times(a, 6 * ct.segment[s], r, out);
                    }
                }
            }
            let b = nd + 2;
            if bi == ms.len() {
                ms.push(Matrix::Dense(DenseMatrix::zeros(b, b)));
            }
            let Matrix::Dense(m) = &mut ms[bi] else { unreachable!("the blocks' matrices are dense") };
            m.reset(b, b);
            for k in 0..=nd {
                for l in 0..=nd {
                    // Σ over side pairs on one fibre of r_a[k] · G_b[l] at side a's segment.
                    let mut v = 0.0;
                    for sa in 0..2 {
                        for sb in 0..2 {
                            if side[sa].is_none() || ct.fibre[sa] != ct.fibre[sb] {
                                continue;
                            }
                            let dof = f.dynamics[ct.fibre[sb]].a.nrows();
                            let (r, x, o) = (&ct.rows[sa][k], &g[g_at[sb] + l * dof..], 6 * ct.segment[sa]);
                            v += (0..6).map(|i| r[i] * x[o + i]).sum::<f64>();
                        }
                    }
                    m.set(k, l, v);
                }
            }
            for k in 1..=nd {
                m.set(k, nd + 1, 1.0);
                m.set(nd + 1, k, -1.0);
            }
            m.set(nd + 1, 0, ct.mu);
            blocks.push(Block { at, nd, side, g: g_at });
            at += b;
        }
        let mut op = Self {
            contacts,
            island,
            f,
            offsets,
            fibres,
            nu_at,
            nu,
            blocks,
            g,
            m: &ms[..island.len()],
            n: at,
            scale: 1.0,
        };
        // q = w at z = 0, for the error's scale.
        zeros.clear();
        zeros.resize(at, 0.0);
        w0.clear();
        w0.resize(at, 0.0);
        op.refresh(zeros);
        op.w(zeros, w0);
        op.scale = norm2(w0).max(1.0);
        (op, scratch)
    }
}

impl BlockOperator for ContactOperator<'_> {
    fn n(&self) -> usize {
        self.n
    }
    fn blocks(&self) -> usize {
        self.blocks.len()
    }
    fn block(&self, i: usize) -> (usize, usize) {
        (self.blocks[i].at, self.blocks[i].nd + 2)
    }
    fn block_matrix(&self, i: usize) -> &Matrix {
        &self.m[i]
    }
    fn diagonal(&self, i: usize) -> f64 {
        self.m[i].get(0, 0)
    }
    /// w of block `bi` from the velocities ν and the block's own z (γ's and E's terms).
    fn block_w(&self, bi: usize, z: &[f64], w: &mut [f64]) {
        let (bl, ct) = (&self.blocks[bi], &self.contacts[self.island[bi]]);
        for k in 0..=bl.nd {
            let mut v = 0.0;
            for s in 0..2 {
                let vel = match bl.side[s] {
                    Some(lf) => &self.nu[self.nu_at[lf]..],
                    None => self.f.dynamics[ct.fibre[s]].v_free.as_slice(),
                };
                let (r, o) = (&ct.rows[s][k], 6 * ct.segment[s]);
                v += r.iter().zip(&vel[o..o + 6]).map(|(a, b)| a * b).sum::<f64>();
            }
            w[k] = v + if k == 0 { self.offsets[self.island[bi]] } else { z[bl.at + bl.nd + 1] };
        }
        w[bl.nd + 1] = ct.mu * z[bl.at] - (1..=bl.nd).map(|k| z[bl.at + k]).sum::<f64>();
    }
    fn set_block(&mut self, i: usize, z: &mut [f64], new: &[f64]) {
        let bl = &self.blocks[i];
        let dof = |lf: usize| self.f.dynamics[self.fibres[lf]].v_free.len();
        add_g(bl, self.g, self.nu_at, &dof, &|k| new[k] - z[bl.at + k], self.nu);
        z[bl.at..bl.at + bl.nd + 2].copy_from_slice(new);
    }
    /// ν from scratch: ν_free + Σ G z.
    fn refresh(&mut self, z: &[f64]) {
        self.nu.clear();
        for &fib in self.fibres {
            self.nu.extend_from_slice(self.f.dynamics[fib].v_free.as_slice());
        }
        let dof = |lf: usize| self.f.dynamics[self.fibres[lf]].v_free.len();
        for bl in self.blocks {
            add_g(bl, self.g, self.nu_at, &dof, &|k| z[bl.at + k], self.nu);
        }
    }
    fn w(&self, z: &[f64], w: &mut [f64]) {
        for (bi, bl) in self.blocks.iter().enumerate() {
            self.block_w(bi, z, &mut w[bl.at..bl.at + bl.nd + 2]);
        }
    }
    fn scale(&self) -> f64 {
        self.scale
    }
}

/// Solves the LCP of the contacts `island` from `z0` by block PGS to `tol`, at most
/// `max_sweeps` sweeps, in the buffers of `ws` (the tests' form of `lcp::pgs::solve_operator` on a
/// [`ContactOperator`]).
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
fn solve_in(
    ws: &mut Workspace,
    contacts: &[ContactRows],
    island: &[usize],
    f: &FibreTerms<'_>,
    offsets: &[f64],
    z0: &[f64],
    tol: f64,
    max_sweeps: usize,
) -> pgs::PgsOutcome {
    let (mut op, scratch) = ContactOperator::new(ws, contacts, island, f, offsets);
    pgs::solve_operator(&mut op, scratch, z0, &pgs::PgsParams { tol, max_sweeps, ..pgs::PgsParams::default() })
}

/// `nu += Σ_k G_k dz(k)` over the rows k of block `bl`'s sides, in row order (the fibres'
/// velocity change of a change dz of its unknowns).
fn add_g(
    bl: &Block,
    g: &[f64],
    nu_at: &[usize],
    dof: &dyn Fn(usize) -> usize,
    dz: &dyn Fn(usize) -> f64,
    nu: &mut [f64],
) {
    for s in 0..2 {
        let Some(lf) = bl.side[s] else { continue };
        let (o, dof) = (nu_at[lf], dof(lf));
        for (k, gk) in g[bl.g[s]..bl.g[s] + dof * (bl.nd + 1)].chunks_exact(dof).enumerate() {
            let d = dz(k);
            if d != 0.0 {
                axpy(d, gk, &mut nu[o..o + dof]);
            }
        }
    }
}

/// `out = a[:, o..o + 6] r`, column by column in nalgebra's order (`gemv`), so that the values
/// are those of the matrix product to the last bit, without its two allocations.
fn columns_times(a: &DMatrix<f64>, o: usize, r: &[f64; 6], out: &mut [f64]) {
    let n = a.nrows();
    let col = |j: usize| &a.as_slice()[(o + j) * n..(o + j + 1) * n];
    for (y, &x) in out.iter_mut().zip(col(0)) {
        *y = x * r[0];
    }
    for (j, &rj) in r.iter().enumerate().skip(1) {
        for (y, &x) in out.iter_mut().zip(col(j)) {
            *y += x * rj;
        }
    }
}

/// `y += a x`, as nalgebra's `axpy(a, x, 1)` rounds it.
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcp::policy::solve_warm;
    use crate::lcp::SolveOptions;
    use crate::sim::assemble::{assemble, test_scene, TestScene};
    use nalgebra::DVector;

    /// On a scene of three fibres with five contacts (one of a fibre with itself, one fibre
    /// kinematic, closing and separating contacts), the matrix-free answer is a certified
    /// solution of the assembled LCP, and agrees with assembled PGS's.
    #[test]
    fn matrix_free_pgs_solves_the_assembled_lcp() {
        let TestScene { dynamics, dynamic, contacts } = test_scene([0.5, -0.5, 1.0]);
        let set = [0, 1, 2, 3, 4];
        let offsets = [-0.5, 0.2, -0.3, 0.4, -0.1];
        let terms = FibreTerms { dynamics: &dynamics, dynamic: &dynamic };
        let lcp = assemble(&contacts, &set, &terms, &offsets);
        assert!(lcp.q.iter().any(|&q| q < -0.1), "the test needs closing contacts");
        let tol = 1e-9;
        let out = solve_in(&mut Workspace::default(), &contacts, &set, &terms, &offsets, &[], tol, 10_000);
        assert!(out.error <= tol, "{out:?}");
        assert!(out.sweeps > 1);
        // The error it reports is the assembled LCP's error of its z.
        let e = lcp.error(&out.z);
        assert!(e <= tol && (e - out.error).abs() <= 1e-12, "{e} vs {}", out.error);
        // Assembled block PGS reaches the same point (the iteration is the same).
        let opts = SolveOptions { method: crate::lcp::Method::Pgs, tol, ..SolveOptions::default() };
        let r = solve_warm(&lcp, &vec![0.0; lcp.n()], &opts);
        assert!(r.error <= tol);
        for (a, b) in out.z.iter().zip(&r.z) {
            assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{a} vs {b}");
        }
    }

    /// A workspace that held a bigger island (and another scene's fibres) gives the answer a
    /// fresh one gives, to the bit: nothing of an earlier solve carries over.
    #[test]
    fn a_used_workspace_answers_as_a_fresh_one() {
        let offsets = [-0.5, 0.2, -0.3, 0.4, -0.1];
        let mut ws = Workspace::default();
        let mut islands: Vec<(TestScene, Vec<usize>)> = Vec::new();
        for (vy, set) in
            [([0.5, -0.5, 1.0], vec![0, 1, 2, 3, 4]), ([0.2, 0.1, -0.7], vec![3, 1]), ([0.5, -0.5, 1.0], vec![4])]
        {
            islands.push((test_scene(vy), set));
        }
        for (scene, set) in &islands {
            let terms = FibreTerms { dynamics: &scene.dynamics, dynamic: &scene.dynamic };
            let z0 = vec![0.01; 6 * set.len() - 1];
            let used = solve_in(&mut ws, &scene.contacts, set, &terms, &offsets, &z0, 1e-10, 500);
            let fresh = solve_in(&mut Workspace::default(), &scene.contacts, set, &terms, &offsets, &z0, 1e-10, 500);
            assert!(used.sweeps > 0 && used.z.iter().any(|&z| z > 0.0), "{used:?}");
            assert_eq!(used, fresh, "island {set:?}");
        }
    }

    /// Once a solve has grown the workspace, another solve of the island (from another start,
    /// so the sweeps take other paths) allocates only its answer: the sweeps, the block
    /// matrices and the blocks' Lemke solves run in the kept buffers.
    #[test]
    fn a_grown_workspace_solves_allocating_only_the_answer() {
        let TestScene { dynamics, dynamic, contacts } = test_scene([0.5, -0.5, 1.0]);
        let (set, offsets) = ([0, 1, 2, 3, 4], [-0.5, 0.2, -0.3, 0.4, -0.1]);
        let terms = FibreTerms { dynamics: &dynamics, dynamic: &dynamic };
        let mut ws = Workspace::default();
        let first = solve_in(&mut ws, &contacts, &set, &terms, &offsets, &[], 1e-10, 500);
        let z0 = vec![0.02; first.z.len()];
        let before = crate::alloc_count::allocations();
        let again = solve_in(&mut ws, &contacts, &set, &terms, &offsets, &z0, 1e-10, 500);
        let made = crate::alloc_count::allocations() - before;
        assert!(again.sweeps > 1 && again.error <= 1e-10, "{again:?}");
        assert_eq!(made, 1, "the answer's z only");
    }

    /// The hand-written product rounds as nalgebra's does, to the bit, so that the precomputed
    /// G (and every case's result) is what the matrix product gave; the same for `axpy`.
    #[test]
    fn the_column_product_and_axpy_are_nalgebras_to_the_bit() {
        let mut rng = crate::rng::Rng::new(7);
        let a = DMatrix::from_fn(18, 18, |_, _| rng.range(-3.0, 3.0) * 10f64.powi((rng.uniform() * 12.0) as i32 - 6));
        for o in [0, 6, 12] {
            let r: [f64; 6] = std::array::from_fn(|_| rng.range(-1.0, 1.0));
            let mut out = vec![0.0; 18];
            columns_times(&a, o, &r, &mut out);
            let expect = a.columns(o, 6) * DVector::from_column_slice(&r);
            assert_eq!(out.as_slice(), expect.as_slice(), "columns {o}..{}", o + 6);
            let (mut y, mut e) = (out.clone(), expect.clone());
            let x = a.column(o).into_owned();
            axpy(0.37, x.as_slice(), &mut y);
            e.axpy(0.37, &x, 1.0);
            assert_eq!(y.as_slice(), e.as_slice());
        }
    }

    /// LCP(M, αq) is solved by α z: a scene whose velocities and gaps are 1e-10 of the
    /// test scene's is solved to the same relative accuracy (with Lemke's tie floor absolute, as
    /// it was, every ratio of a block is a tie here, and PGS ended at z = 0 with an error of
    /// 2e-10, 1e12 times the tolerance).
    #[test]
    fn a_scene_1e10_times_smaller_is_solved_as_accurately() {
        let set = [0, 1, 2, 3, 4];
        let offsets = [-0.5, 0.2, -0.3, 0.4, -0.1];
        let big = test_scene([0.5, -0.5, 1.0]);
        let terms = FibreTerms { dynamics: &big.dynamics, dynamic: &big.dynamic };
        let reference = solve_in(&mut Workspace::default(), &big.contacts, &set, &terms, &offsets, &[], 1e-12, 10_000);
        assert!(reference.error <= 1e-12, "{reference:?}");
        let a = 1e-10;
        let mut small = big.dynamics.clone();
        small.iter_mut().for_each(|d| d.v_free *= a);
        let terms = FibreTerms { dynamics: &small, dynamic: &big.dynamic };
        let offsets_small = offsets.map(|o| o * a);
        // The error's scale is max(‖q‖, 1) = 1 here, so 1e-22 is 1e-12 of this problem's size.
        let out = solve_in(&mut Workspace::default(), &big.contacts, &set, &terms, &offsets_small, &[], 1e-22, 10_000);
        assert!(out.error <= 1e-22, "{out:?}");
        let zmax = reference.z.iter().copied().fold(0.0, f64::max);
        for (s, r) in out.z.iter().zip(&reference.z) {
            assert!((s / a - r).abs() <= 1e-9 * zmax, "{} vs {r}", s / a);
        }
    }
}
