//! Random placement [R]: a fibre's shape is drawn first (first direction von Mises–Fisher around
//! ±x, each next segment bent by |N(0, σ)| about a random perpendicular axis: crimp), then it is
//! placed so that its **x-range lies inside the box's x-range** (its x offset uniform over the
//! offsets that keep it there) and its **centre of mass's (y, z) is uniform in the box's y–z
//! cross-section**. A fibre that overlaps itself or one already placed is drawn again.
//!
//! Why this box rule: the tuft's x-extent L sets how many tooth columns card it (docs/model.md §3), so
//! L must be the box's length; a fibre is ~2.3 mm long in x and fits. Confining y and z as well
//! would reject almost every draw (a 3 mm fibre at κ = 3 spans ~1 mm in y and z against a
//! 0.35 mm-thick box), so there only the fibre's centre is confined, and its ends form the tuft's
//! fringe. Measured on tufts 0–2, start points uniform in the box instead leave the x-extent at
//! 8–9 mm, and confining only x but keeping start points (not centres) in y–z halves the number
//! of pairs within 2 d_f of each other (≈ 250 against ≈ 530): the gaps that compaction must
//! close are twice as wide.

use nalgebra::{Unit, UnitQuaternion, Vector3};

use super::close::centre_of_mass;
use super::{compact, CompactParams, Tuft, TuftError};
use crate::budget::{Budget, OverBudget};
use crate::config::TuftParams;
use crate::geometry::capsule_gap;
use crate::rng::Rng;

/// Attempts at placing one fibre before giving up.
const ATTEMPTS: usize = 1000;

/// The seed of tuft `index` from the base seed: stable, distinct per index.
pub fn tuft_seed(base: u64, index: u32) -> u64 {
    let mut r = Rng::new(base ^ (u64::from(index) + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    r.next_u64()
}

/// A unit vector from the von Mises–Fisher distribution on S² around `mu` with concentration κ
/// (Wood 1994, exact for 3-D).
fn von_mises_fisher(rng: &mut Rng, mu: Vector3<f64>, kappa: f64) -> Vector3<f64> {
    let w = if kappa < 1e-9 {
        rng.range(-1.0, 1.0)
    } else {
        let u = rng.uniform();
        1.0 + (u + (1.0 - u) * (-2.0 * kappa).exp()).ln() / kappa
    };
    let w = w.clamp(-1.0, 1.0);
    let (e1, e2) = perpendiculars(mu);
    let phi = rng.range(0.0, std::f64::consts::TAU);
    (w * mu + (1.0 - w * w).sqrt() * (phi.cos() * e1 + phi.sin() * e2)).normalize()
}

/// Two unit vectors perpendicular to `v` and to each other.
fn perpendiculars(v: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if v.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = v.cross(&a).normalize();
    (e1, v.cross(&e1).normalize())
}

/// A fibre's shape: its chain of joint points from the origin.
fn draw_shape(rng: &mut Rng, p: &TuftParams) -> Vec<Vector3<f64>> {
    let sign = if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
    let mut dir = von_mises_fisher(rng, sign * Vector3::x(), p.kappa);
    let mut at = Vector3::zeros();
    let mut points = Vec::with_capacity(p.segments as usize + 1);
    points.push(at);
    for s in 0..p.segments {
        if s > 0 {
            let (e1, e2) = perpendiculars(dir);
            let phi = rng.range(0.0, std::f64::consts::TAU);
            let axis = Unit::new_normalize(phi.cos() * e1 + phi.sin() * e2);
            let angle = (rng.normal() * p.bend_sd_deg.to_radians()).abs();
            dir = (UnitQuaternion::from_axis_angle(&axis, angle) * dir).normalize();
        }
        at += p.segment_length_mm * dir;
        points.push(at);
    }
    points
}

/// A drawn fibre placed by the box rule of the module docs, or `None` when its x-extent exceeds
/// the box's length (then it is drawn again).
fn draw_fibre(rng: &mut Rng, p: &TuftParams) -> Option<Vec<Vector3<f64>>> {
    let mut points = draw_shape(rng, p);
    let b = p.box_mm;
    let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), q| (a.min(q.x), c.max(q.x)));
    if hi - lo > b[0] {
        return None;
    }
    let c = centre_of_mass(&points);
    let shift = Vector3::new(rng.range(-lo, b[0] - hi), rng.range(0.0, b[1]) - c.y, rng.range(0.0, b[2]) - c.z);
    points.iter_mut().for_each(|q| *q += shift);
    Some(points)
}

/// The fibre's bounding box.
fn bounds(fibre: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    fibre.iter().fold((fibre[0], fibre[0]), |(lo, hi), q| (lo.inf(q), hi.sup(q)))
}

/// Whether `fibre` overlaps itself (non-adjacent segments) or a fibre already placed (whose
/// bounding boxes are `boxes`).
fn overlaps(
    fibre: &[Vector3<f64>],
    placed: &[Vec<Vector3<f64>>],
    boxes: &[(Vector3<f64>, Vector3<f64>)],
    radius: f64,
) -> bool {
    let gap = |a: &[Vector3<f64>], b: &[Vector3<f64>]| capsule_gap(a[0], a[1], b[0], b[1], radius, radius).1;
    let segs: Vec<&[Vector3<f64>]> = fibre.windows(2).collect();
    let self_overlap = (0..segs.len()).any(|i| (i + 2..segs.len()).any(|j| gap(segs[i], segs[j]) < 0.0));
    let (lo, hi) = bounds(fibre);
    let (lo, hi) = (lo.add_scalar(-2.0 * radius), hi.add_scalar(2.0 * radius));
    self_overlap
        || placed.iter().zip(boxes).any(|(other, (olo, ohi))| {
            (0..3).all(|k| lo[k] <= ohi[k] && olo[k] <= hi[k])
                && segs.iter().any(|a| other.windows(2).any(|b| gap(a, b) < 0.0))
        })
}

/// Generates tuft `index` (0-based) of the parameter set: placement, then compaction (gap
/// closing, then outsiders pulled in) until the tuft is one touching assembly. `radius` is the
/// fibre radius and `touching` the touching tolerance (mm, docs/model.md §8). Bit-for-bit
/// reproducible.
pub fn generate(p: &TuftParams, index: u32, radius: f64, touching: f64) -> Result<Tuft, TuftError> {
    generate_within(p, index, radius, touching, Budget::UNLIMITED)
}

/// [`generate`] within a time budget: once it runs out, generation stops with
/// [`TuftError::OverBudget`]; within it, the tuft is the same to the bit.
pub fn generate_within(
    p: &TuftParams,
    index: u32,
    radius: f64,
    touching: f64,
    budget: Budget,
) -> Result<Tuft, TuftError> {
    let seed = tuft_seed(p.seed, index);
    let mut rng = Rng::new(seed);
    let mut fibres: Vec<Vec<Vector3<f64>>> = Vec::with_capacity(p.fibres as usize);
    let mut boxes = Vec::with_capacity(p.fibres as usize);
    let over = |stage: &'static str, limit: OverBudget| TuftError::OverBudget { seed, stage, limit_s: limit.limit_s };
    for f in 0..p.fibres as usize {
        budget.check().map_err(|e| over("placing the fibres", e))?;
        let fibre = (0..ATTEMPTS)
            .filter_map(|_| draw_fibre(&mut rng, p))
            .find(|fib| !overlaps(fib, &fibres, &boxes, radius))
            .ok_or(TuftError::Placement { seed, fibre: f, attempts: ATTEMPTS })?;
        boxes.push(bounds(&fibre));
        fibres.push(fibre);
    }
    let closing_gap = p.closing_gap_diameters * 2.0 * radius;
    let params = CompactParams { radius, touching, closing_gap, budget, ..CompactParams::default() };
    let compaction = compact(&mut fibres, &params);
    budget.check().map_err(|e| over("compacting", e))?;
    if compaction.assemblies != 1 || compaction.isolated > 0 {
        return Err(TuftError::NotConnected {
            seed,
            assemblies: compaction.assemblies,
            isolated: compaction.isolated,
            iterations: compaction.iterations,
        });
    }
    Ok(Tuft { fibres, radius, seed, compaction, connected_at: touching })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn von_mises_fisher_concentrates_around_its_mean() {
        let mut r = Rng::new(3);
        let mean_cos =
            |k: f64, r: &mut Rng| (0..4000).map(|_| von_mises_fisher(r, Vector3::x(), k).x).sum::<f64>() / 4000.0;
        // E[cos θ] = coth κ − 1/κ: 0.672 at κ = 3, 0.9 at κ = 10; sd of the mean ≈ 0.005.
        assert!((mean_cos(3.0, &mut r) - 0.672).abs() < 0.02);
        assert!((mean_cos(10.0, &mut r) - 0.9).abs() < 0.02);
        assert!(mean_cos(0.0, &mut r).abs() < 0.05);
    }

    #[test]
    fn fibres_are_chains_of_the_right_length() {
        let p = TuftParams::default();
        let mut r = Rng::new(9);
        for _ in 0..50 {
            let Some(f) = draw_fibre(&mut r, &p) else { continue };
            assert_eq!(f.len(), 4);
            let (lo, hi) = bounds(&f);
            assert!(lo.x >= -1e-12 && hi.x <= p.box_mm[0] + 1e-12, "x-range {lo} … {hi} leaves the box");
            let c = centre_of_mass(&f);
            assert!((0.0..p.box_mm[1]).contains(&c.y) && (-1e-12..p.box_mm[2] + 1e-12).contains(&c.z));
            for w in f.windows(2) {
                assert!(((w[1] - w[0]).norm() - 1.0).abs() < 1e-12);
            }
        }
        assert_ne!(tuft_seed(1, 0), tuft_seed(1, 1));
        assert_eq!(tuft_seed(1, 3), tuft_seed(1, 3));
    }
}
