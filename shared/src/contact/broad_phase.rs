//! Uniform-grid broad phase [C]: every segment's bounding box, padded by its radius plus the
//! contact margin, is entered into the grid cells it overlaps; two segments are a candidate pair
//! when their padded boxes overlap. A pair is reported once: a query marks the boxes it has met. Segments of one
//! fibre that share a joint (adjacent) are never paired (docs/model.md §7). Output is sorted: the same
//! scene gives the same pairs in the same order. [`all_pairs`] is what a scene without a broad
//! phase uses instead: every such pair.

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
    fn finite(&self) -> bool {
        self.lo.iter().chain(self.hi.iter()).all(|x| x.is_finite())
    }
    fn overlaps(&self, o: &Aabb) -> bool {
        (0..3).all(|k| self.lo[k] <= o.hi[k] && o.lo[k] <= self.hi[k])
    }
}

/// The boxes entered into every cell of a dense grid that they overlap, stored by cell (counting
/// sort: `start[c]..start[c + 1]` indexes `items`). The grid spans the boxes' cells; when that
/// would be more than [`MAX_CELLS_PER_BOX`] cells a box, the cell size is doubled until it is not
/// (a coarser grid finds the same pairs, only more slowly). (Cells sized per axis to the boxes'
/// mean extents were measured slower on a carded case: the tuft's boxes are not thin.)
struct Grid {
    cell: Vector3<f64>,
    lo: [i64; 3],
    dims: [i64; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

/// Cells the grid may have per box (and at least 4096): keeps the grid's memory linear in the
/// scene while fibres carded far away spread the boxes over a long stretch.
const MAX_CELLS_PER_BOX: usize = 64;

impl Grid {
    fn new(boxes: &[Aabb], largest: f64) -> Self {
        let mut cell = Vector3::repeat(largest);
        let (lo, dims) = loop {
            let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
            for b in boxes.iter().filter(|b| b.finite()) {
                let (a, c) = (cell_of(&b.lo, &cell), cell_of(&b.hi, &cell));
                for k in 0..3 {
                    lo[k] = lo[k].min(a[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            if lo[0] > hi[0] {
                break ([0; 3], [0; 3]);
            }
            let dims = [0, 1, 2].map(|k| hi[k] - lo[k] + 1);
            let cells = dims.iter().map(|&d| d as f64).product::<f64>();
            if cells <= (MAX_CELLS_PER_BOX * boxes.len()).max(4096) as f64 {
                break (lo, dims);
            }
            cell *= 2.0;
        };
        let mut grid = Self { cell, lo, dims, start: Vec::new(), items: Vec::new() };
        let n = (dims[0] * dims[1] * dims[2]) as usize;
        let mut count = vec![0u32; n + 1];
        for b in boxes {
            grid.for_cells(b, |c| count[c + 1] += 1);
        }
        for c in 0..n {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[n] as usize];
        for (i, b) in boxes.iter().enumerate() {
            grid.for_cells(b, |c| {
                items[fill[c] as usize] = i as u32;
                fill[c] += 1;
            });
        }
        (grid.start, grid.items) = (count, items);
        grid
    }

    /// Calls `f` with the index of every cell that box `b` overlaps, in x, y, z order (none for a
    /// box with a non-finite coordinate: such a segment is in no pair).
    fn for_cells(&self, b: &Aabb, mut f: impl FnMut(usize)) {
        if !b.finite() {
            return;
        }
        let (lo, hi) = (cell_of(&b.lo, &self.cell), cell_of(&b.hi, &self.cell));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    f(self.index([x, y, z]));
                }
            }
        }
    }

    fn index(&self, c: [i64; 3]) -> usize {
        let [x, y, z] = [0, 1, 2].map(|k| c[k] - self.lo[k]);
        ((x * self.dims[1] + y) * self.dims[2] + z) as usize
    }

    fn members(&self, cell: usize) -> &[u32] {
        &self.items[self.start[cell] as usize..self.start[cell + 1] as usize]
    }
}

fn cell_of(p: &Vector3<f64>, size: &Vector3<f64>) -> [i64; 3] {
    [(p.x / size.x).floor() as i64, (p.y / size.y).floor() as i64, (p.z / size.z).floor() as i64]
}

/// Candidate pairs (i < j, indices into `segments`) whose boxes padded by `pad` (radius + margin,
/// mm) overlap, excluding adjacent segments of one fibre. `cell` is the largest grid spacing (mm;
/// about the segment length is a good choice; the grid adapts below it to the boxes' sizes).
pub fn candidate_pairs(segments: &[Segment], pad: f64, cell: f64) -> Vec<(usize, usize)> {
    candidate_pairs_of(segments, &vec![true; segments.len()], pad, cell)
}

/// The candidate pairs of [`candidate_pairs`] that involve at least one segment with
/// `active[i]` true: the same pairs, sorted, found by querying the grid with the active
/// segments only (a scene where few fibres move pays for those few).
pub fn candidate_pairs_of(segments: &[Segment], active: &[bool], pad: f64, cell: f64) -> Vec<(usize, usize)> {
    let boxes: Vec<Aabb> = segments.iter().map(|s| Aabb::of(s, pad)).collect();
    let queries = active.iter().filter(|&&a| a).count();
    let mut pairs = if queries <= DIRECT_QUERIES {
        pairs_direct(segments, &boxes, active)
    } else {
        pairs_by_grid(segments, &boxes, active, cell)
    };
    pairs.sort_unstable();
    pairs
}

/// Up to this many active segments, each is tested against every box rather than through a grid:
/// building the grid costs more than a few dozen direct queries (the near list's refreshes look
/// for a few dozen of a tuft's 600 segments a step). What that saved is in
/// docs/notes/2026-12-23-default-and-cost.md, "A cheaper step"; 64 itself is a round choice
/// above those few dozen, not a tuned value.
const DIRECT_QUERIES: usize = 64;

/// The pairs of `candidate_pairs_of`, unsorted, by testing each active box against every box.
fn pairs_direct(segments: &[Segment], boxes: &[Aabb], active: &[bool]) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    for (i, bi) in boxes.iter().enumerate().filter(|&(i, b)| active[i] && b.finite()) {
        for (j, bj) in boxes.iter().enumerate() {
            // A pair of two active segments is found from both; keep it from the lower.
            if j == i || (active[j] && j < i) || !bj.finite() {
                continue;
            }
            if bi.overlaps(bj) && !adjacent(&segments[i], &segments[j]) {
                pairs.push((i.min(j), i.max(j)));
            }
        }
    }
    pairs
}

/// The pairs of `candidate_pairs_of`, unsorted, through a uniform grid of boxes.
fn pairs_by_grid(segments: &[Segment], boxes: &[Aabb], active: &[bool], cell: f64) -> Vec<(usize, usize)> {
    let grid = Grid::new(boxes, cell);
    let mut pairs = Vec::new();
    // `seen[j] == i + 1`: j already met while querying i (a pair shares several cells).
    let mut seen = vec![0u32; boxes.len()];
    for (i, bi) in boxes.iter().enumerate().filter(|&(i, _)| active[i]) {
        let stamp = i as u32 + 1;
        grid.for_cells(bi, |at| {
            for &j in grid.members(at) {
                let j = j as usize;
                // A pair of two active segments is found from both; keep it from the lower.
                if seen[j] == stamp || j == i || (active[j] && j < i) {
                    continue;
                }
                seen[j] = stamp;
                if bi.overlaps(&boxes[j]) && !adjacent(&segments[i], &segments[j]) {
                    pairs.push((i.min(j), i.max(j)));
                }
            }
        });
    }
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

/// Every pair (i < j) of finite segments not adjacent on a fibre with `active[i] || active[j]`,
/// sorted, into `out`: what a scene without the broad phase hands its narrow phase. (The grid
/// leaves non-finite segments out too.)
pub fn all_pairs(segments: &[Segment], active: &[bool], out: &mut Vec<(usize, usize)>) {
    out.clear();
    let finite: Vec<bool> = segments.iter().map(|s| Aabb::of(s, 0.0).finite()).collect();
    for i in (0..segments.len()).filter(|&i| finite[i]) {
        for j in (i + 1..segments.len()).filter(|&j| finite[j]) {
            if (active[i] || active[j]) && !adjacent(&segments[i], &segments[j]) {
                out.push((i, j));
            }
        }
    }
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

    /// The direct queries and the grid find the same pairs, for any subset of queries (the
    /// public function picks one by the subset's size), with far and non-finite segments present.
    #[test]
    fn direct_queries_find_the_grids_pairs() {
        for seed in 0..5 {
            let mut scene = random_scene(seed, 60);
            let far = Vector3::new(1e7, -3e6, 5e5);
            scene.push(Segment { fibre: 999, index: 0, a: far, b: far + Vector3::x() });
            scene.push(Segment {
                fibre: 1000,
                index: 0,
                a: Vector3::repeat(f64::NAN),
                b: Vector3::repeat(f64::INFINITY),
            });
            let boxes: Vec<Aabb> = scene.iter().map(|s| Aabb::of(s, 0.05)).collect();
            let mut r = Rng::new(seed + 200);
            for share in [0.02, 0.2, 1.0] {
                let active: Vec<bool> = scene.iter().map(|_| r.uniform() < share).collect();
                let (mut direct, mut grid) =
                    (pairs_direct(&scene, &boxes, &active), pairs_by_grid(&scene, &boxes, &active, 1.0));
                direct.sort_unstable();
                grid.sort_unstable();
                assert!(share < 0.1 || !grid.is_empty());
                assert_eq!(direct, grid, "seed {seed}, share {share}");
            }
        }
    }

    /// A segment far away coarsens the grid (same pairs); a non-finite one is in no pair and
    /// does not stop the others being found.
    #[test]
    fn far_and_non_finite_segments() {
        let mut scene = random_scene(7, 60);
        let expect = brute_force(&scene, 0.016);
        let far = Vector3::new(1e7, -3e6, 5e5);
        scene.push(Segment { fibre: 999, index: 0, a: far, b: far + Vector3::x() });
        assert_eq!(candidate_pairs(&scene, 0.016, 1.0), expect);
        scene.push(Segment { fibre: 1000, index: 0, a: Vector3::repeat(f64::NAN), b: Vector3::repeat(f64::INFINITY) });
        assert_eq!(candidate_pairs(&scene, 0.016, 1.0), expect);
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
