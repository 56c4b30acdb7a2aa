//! Uniform-grid broad phase [C]: every segment's bounding box, padded by its radius plus the
//! contact margin, is entered into the grid cells it overlaps; two segments are a candidate pair
//! when their padded boxes overlap. A pair is reported once, from the cell that holds the lower
//! corner of the two boxes' intersection, so no de-duplication set is needed. Segments of one
//! fibre that share a joint (adjacent) are never paired (MODEL.md §7). Output is sorted: the same
//! scene gives the same pairs in the same order.

use std::collections::HashMap;

use nalgebra::Vector3;

/// A segment as the broad phase sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// The fibre it belongs to.
    pub fibre: u32,
    /// Its index along the fibre.
    pub index: u32,
    /// End points, mm.
    pub a: Vector3<f64>,
    /// End points, mm.
    pub b: Vector3<f64>,
}

#[derive(Clone, Copy)]
struct Aabb {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

impl Aabb {
    fn of(s: &Segment, pad: f64) -> Self {
        Self { lo: s.a.inf(&s.b).add_scalar(-pad), hi: s.a.sup(&s.b).add_scalar(pad) }
    }
    fn overlaps(&self, o: &Aabb) -> bool {
        (0..3).all(|k| self.lo[k] <= o.hi[k] && o.lo[k] <= self.hi[k])
    }
}

/// Every box entered into each grid cell it overlaps.
fn grid_of(boxes: &[Aabb], cell: f64) -> HashMap<[i64; 3], Vec<usize>> {
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (i, b) in boxes.iter().enumerate() {
        let (lo, hi) = (cell_of(&b.lo, cell), cell_of(&b.hi, cell));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    grid.entry([x, y, z]).or_default().push(i);
                }
            }
        }
    }
    grid
}

fn cell_of(p: &Vector3<f64>, size: f64) -> [i64; 3] {
    [(p.x / size).floor() as i64, (p.y / size).floor() as i64, (p.z / size).floor() as i64]
}

/// Candidate pairs (i < j, indices into `segments`) whose boxes padded by `pad` (radius + margin,
/// mm) overlap, excluding adjacent segments of one fibre. `cell` is the grid spacing (mm; about
/// the segment length is a good choice).
pub fn candidate_pairs(segments: &[Segment], pad: f64, cell: f64) -> Vec<(usize, usize)> {
    let boxes: Vec<Aabb> = segments.iter().map(|s| Aabb::of(s, pad)).collect();
    let grid = grid_of(&boxes, cell);
    let mut pairs = Vec::new();
    for (key, members) in &grid {
        for (k, &i) in members.iter().enumerate() {
            for &j in &members[k + 1..] {
                let (bi, bj) = (&boxes[i], &boxes[j]);
                if !bi.overlaps(bj) || adjacent(&segments[i], &segments[j]) {
                    continue;
                }
                // Report from the cell holding the lower corner of the intersection only.
                if cell_of(&bi.lo.sup(&bj.lo), cell) == *key {
                    pairs.push((i.min(j), i.max(j)));
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// The candidate pairs of [`candidate_pairs`] that involve at least one segment with
/// `active[i]` true: the same pairs, sorted, found by querying the grid with the active
/// segments only (a scene where few fibres move pays for those few).
pub fn candidate_pairs_of(segments: &[Segment], active: &[bool], pad: f64, cell: f64) -> Vec<(usize, usize)> {
    let boxes: Vec<Aabb> = segments.iter().map(|s| Aabb::of(s, pad)).collect();
    let grid = grid_of(&boxes, cell);
    let mut pairs = Vec::new();
    for (i, bi) in boxes.iter().enumerate().filter(|&(i, _)| active[i]) {
        let (lo, hi) = (cell_of(&bi.lo, cell), cell_of(&bi.hi, cell));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    let Some(members) = grid.get(&[x, y, z]) else { continue };
                    for &j in members {
                        // A pair of two active segments is found from both; keep it from the lower.
                        if j == i || (active[j] && j < i) {
                            continue;
                        }
                        let bj = &boxes[j];
                        if !bi.overlaps(bj) || adjacent(&segments[i], &segments[j]) {
                            continue;
                        }
                        if cell_of(&bi.lo.sup(&bj.lo), cell) == [x, y, z] {
                            pairs.push((i.min(j), i.max(j)));
                        }
                    }
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// The segments of fibre chains (fibre f's segment k joins points k and k + 1 of chain f).
pub fn segments_of(fibres: &[Vec<Vector3<f64>>]) -> Vec<Segment> {
    fibres
        .iter()
        .enumerate()
        .flat_map(|(f, chain)| {
            chain.windows(2).enumerate().map(move |(k, w)| Segment {
                fibre: f as u32,
                index: k as u32,
                a: w[0],
                b: w[1],
            })
        })
        .collect()
}

fn adjacent(a: &Segment, b: &Segment) -> bool {
    a.fibre == b.fibre && a.index.abs_diff(b.index) <= 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_scene(seed: u64, fibres: u32) -> Vec<Segment> {
        let mut r = Rng::new(seed);
        let mut out = Vec::new();
        for f in 0..fibres {
            let mut at = Vector3::new(r.range(0.0, 4.0), r.range(0.0, 1.2), r.range(0.0, 0.4));
            for k in 0..3 {
                let u = r.unit_vector();
                let next = at + Vector3::new(u[0], u[1], u[2]);
                out.push(Segment { fibre: f, index: k, a: at, b: next });
                at = next;
            }
        }
        out
    }

    fn brute_force(segments: &[Segment], pad: f64) -> Vec<(usize, usize)> {
        let mut pairs = Vec::new();
        for i in 0..segments.len() {
            for j in i + 1..segments.len() {
                if Aabb::of(&segments[i], pad).overlaps(&Aabb::of(&segments[j], pad))
                    && !adjacent(&segments[i], &segments[j])
                {
                    pairs.push((i, j));
                }
            }
        }
        pairs
    }

    /// The grid finds exactly the brute-force pairs, each once, whatever the cell size.
    #[test]
    fn grid_equals_brute_force() {
        for seed in 0..5 {
            let scene = random_scene(seed, 60);
            let expect = brute_force(&scene, 0.016);
            assert!(!expect.is_empty());
            for cell in [0.1, 0.5, 1.0, 3.0, 100.0] {
                assert_eq!(candidate_pairs(&scene, 0.016, cell), expect, "seed {seed}, cell {cell}");
            }
        }
    }

    /// Querying with a subset gives exactly the full set's pairs that touch the subset.
    #[test]
    fn subset_query_equals_filtered_full_set() {
        for seed in 0..5 {
            let scene = random_scene(seed, 60);
            let mut r = Rng::new(seed + 100);
            let active: Vec<bool> = scene.iter().map(|_| r.uniform() < 0.2).collect();
            let all = candidate_pairs(&scene, 0.05, 1.0);
            let expect: Vec<_> = all.into_iter().filter(|&(i, j)| active[i] || active[j]).collect();
            assert!(!expect.is_empty());
            for cell in [0.3, 1.0, 5.0] {
                assert_eq!(candidate_pairs_of(&scene, &active, 0.05, cell), expect, "seed {seed}, cell {cell}");
            }
        }
    }

    #[test]
    fn adjacent_segments_of_a_fibre_are_skipped_but_not_others() {
        let p = |x: f64, y: f64| Vector3::new(x, y, 0.0);
        // A fibre folded back on itself: segments 0 and 2 touch, 0–1 and 1–2 are adjacent.
        let s = vec![
            Segment { fibre: 0, index: 0, a: p(0.0, 0.0), b: p(1.0, 0.0) },
            Segment { fibre: 0, index: 1, a: p(1.0, 0.0), b: p(1.0, 0.01) },
            Segment { fibre: 0, index: 2, a: p(1.0, 0.01), b: p(0.0, 0.01) },
        ];
        assert_eq!(candidate_pairs(&s, 0.006, 1.0), vec![(0, 2)]);
    }
}
