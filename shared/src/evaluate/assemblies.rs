//! Assemblies: connected components of the "touches" graph, by union–find [P: the carded tuftlet
//! is the largest assembly; W = its fibres / N_f × 100].

use nalgebra::Vector3;

use crate::contact::{candidate_pairs, segments_of};
use crate::geometry::capsule_gap;

/// Disjoint sets with path halving and union by size.
#[derive(Clone, Debug)]
pub struct UnionFind {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl UnionFind {
    /// `n` singletons.
    pub fn new(n: usize) -> Self {
        Self { parent: (0..n).collect(), size: vec![1; n] }
    }

    /// The representative of `i`'s set.
    pub fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    /// Joins the sets of `a` and `b`.
    pub fn union(&mut self, a: usize, b: usize) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra] < self.size[rb] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb] = ra;
        self.size[ra] += self.size[rb];
    }

    /// The size of `i`'s set.
    pub fn set_size(&mut self, i: usize) -> usize {
        let r = self.find(i);
        self.size[r]
    }

    /// Number of sets.
    pub fn sets(&mut self) -> usize {
        (0..self.parent.len()).filter(|&i| self.find(i) == i).count()
    }
}

/// Pairs of fibres (i < j), sorted, that touch: some pair of their segments has capsule gap ≤
/// `tolerance` (mm). Fibres are chains of points; `radius` is the fibre radius. Candidate segment
/// pairs come from the contact broad phase.
pub fn touching_pairs(fibres: &[Vec<Vector3<f64>>], radius: f64, tolerance: f64) -> Vec<(usize, usize)> {
    let segments = segments_of(fibres);
    // Boxes padded so that two capsules with gap ≤ tolerance always have overlapping boxes.
    let pad = radius + 0.5 * tolerance.max(0.0);
    let mut pairs: Vec<(usize, usize)> = candidate_pairs(&segments, pad, 1.0)
        .into_iter()
        .filter_map(|(i, j)| {
            let (a, b) = (&segments[i], &segments[j]);
            let other_fibre = a.fibre != b.fibre;
            let touch = other_fibre && capsule_gap(a.a, a.b, b.a, b.b, radius, radius).1 <= tolerance;
            touch.then(|| {
                let (fa, fb) = (a.fibre as usize, b.fibre as usize);
                (fa.min(fb), fa.max(fb))
            })
        })
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// The fibres of the largest assembly (ties: the one containing the lowest fibre index), sorted.
pub fn largest_assembly(n: usize, pairs: &[(usize, usize)]) -> Vec<usize> {
    let mut uf = UnionFind::new(n);
    for &(i, j) in pairs {
        uf.union(i, j);
    }
    let best = (0..n).max_by_key(|&i| (uf.set_size(i), std::cmp::Reverse(i)));
    match best {
        None => Vec::new(),
        Some(b) => {
            let root = uf.find(b);
            (0..n).filter(|&i| uf.find(i) == root).collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_find_components() {
        let mut uf = UnionFind::new(6);
        uf.union(0, 1);
        uf.union(2, 3);
        uf.union(3, 4);
        assert_eq!(uf.sets(), 3);
        assert_eq!(uf.set_size(4), 3);
        assert_eq!(largest_assembly(6, &[(0, 1), (2, 3), (3, 4)]), vec![2, 3, 4]);
        // Ties go to the assembly with the lowest fibre.
        assert_eq!(largest_assembly(4, &[(2, 3), (0, 1)]), vec![0, 1]);
        assert_eq!(largest_assembly(3, &[]), vec![0]);
        assert!(largest_assembly(0, &[]).is_empty());
    }

    /// The broad-phase path finds exactly the pairs an all-pairs search finds.
    #[test]
    fn touching_pairs_equal_an_all_pairs_search() {
        let mut r = crate::rng::Rng::new(12);
        let fibres: Vec<Vec<Vector3<f64>>> = (0..80)
            .map(|_| {
                let mut at = Vector3::new(r.range(0.0, 2.0), r.range(0.0, 0.3), r.range(0.0, 0.1));
                let mut chain = vec![at];
                for _ in 0..3 {
                    let u = r.unit_vector();
                    at += Vector3::new(u[0], u[1], u[2]);
                    chain.push(at);
                }
                chain
            })
            .collect();
        let (radius, tol) = (0.006, 0.02);
        let mut expect = Vec::new();
        for i in 0..fibres.len() {
            for j in i + 1..fibres.len() {
                let touch = fibres[i].windows(2).any(|a| {
                    fibres[j].windows(2).any(|b| capsule_gap(a[0], a[1], b[0], b[1], radius, radius).1 <= tol)
                });
                if touch {
                    expect.push((i, j));
                }
            }
        }
        assert!(expect.len() > 5, "{}", expect.len());
        assert_eq!(touching_pairs(&fibres, radius, tol), expect);
    }

    #[test]
    fn touching_uses_the_capsule_gap_and_the_tolerance() {
        let r = 0.006;
        let line = |y: f64, z: f64| vec![Vector3::new(0.0, y, z), Vector3::new(1.0, y, z), Vector3::new(2.0, y, z)];
        // Parallel fibres with centre distance 2r + 0.0005 (gap 0.5 µm) and 2r + 0.01 (gap 10 µm).
        let fibres = vec![line(0.0, 0.0), line(0.0, 2.0 * r + 0.0005), line(0.0, 4.0 * r + 0.0105)];
        let tol = 0.05 * 2.0 * r; // 0.6 µm
        assert_eq!(touching_pairs(&fibres, r, tol), vec![(0, 1)]);
        assert_eq!(largest_assembly(3, &touching_pairs(&fibres, r, tol)), vec![0, 1]);
    }
}
