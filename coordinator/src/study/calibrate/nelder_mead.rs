//! Nelder–Mead on the unit box (Nelder & Mead 1965; the coefficients of Lagarias et al. 1998:
//! reflection 1, expansion 2, contraction ½, shrink ½), every point projected onto [0, 1]^k.
//!
//! Ours, not a crate's: a calibration's objective is a set of sweeps that a stopped study must
//! replay from its journals, so the loop has to stay in our hands (each call is "run or find this
//! evaluation"), and the method is forty lines. With common random numbers the objective is a
//! deterministic function of the inputs, so the same start gives the same steps every time: a
//! resumed calibration walks the same simplex and finds each evaluation already done.

/// Why the search stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The simplex is smaller than the tolerance on every side.
    Converged,
    /// The budget of evaluations is spent.
    Budget,
}

/// The search's result: the best point, its value, why it stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    /// The best point on the unit box.
    pub x: Vec<f64>,
    /// Its value.
    pub f: f64,
    /// Why it stopped.
    pub stop: Stop,
}

fn clamp(x: Vec<f64>) -> Vec<f64> {
    x.into_iter().map(|v| v.clamp(0.0, 1.0)).collect()
}

fn affine(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    clamp(a.iter().zip(b).map(|(a, b)| a + t * (b - a)).collect())
}

/// Minimises `f` from `start` with an initial simplex of side `step`, until the simplex's
/// largest side is below `tol` or `f` returns `Ok(None)` (the budget is spent). `f`'s errors
/// stop the search.
pub fn minimise<E>(
    start: &[f64],
    step: f64,
    tol: f64,
    mut f: impl FnMut(&[f64]) -> Result<Option<f64>, E>,
) -> Result<Found, E> {
    let k = start.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(k + 1);
    let mut eval = |x: Vec<f64>| -> Result<Option<(Vec<f64>, f64)>, E> { Ok(f(&x)?.map(|v| (x, v))) };
    // A move that the box projects onto a vertex of the simplex would collapse it there (at an
    // end of a range, where the search then stopped with a simplex of side 0): it counts as a
    // move that failed, so the simplex contracts into the box instead.
    let onto_vertex = |x: &[f64], s: &[(Vec<f64>, f64)]| s.iter().any(|(v, _)| v.as_slice() == x);
    let best = |s: &[(Vec<f64>, f64)], stop: Stop| {
        let b = s.iter().min_by(|a, b| a.1.total_cmp(&b.1)).cloned().unwrap_or_default();
        Found { x: b.0, f: b.1, stop }
    };
    let x0 = clamp(start.to_vec());
    let Some(v) = eval(x0.clone())? else { return Ok(Found { x: x0, f: f64::NAN, stop: Stop::Budget }) };
    simplex.push(v);
    for i in 0..k {
        let mut x = x0.clone();
        x[i] = if x[i] + step <= 1.0 { x[i] + step } else { x[i] - step };
        match eval(x)? {
            Some(v) => simplex.push(v),
            None => return Ok(best(&simplex, Stop::Budget)),
        }
    }
    // Calls found in a cache cost `f` no budget: a hard cap on the iterations keeps a flat or
    // ragged objective from cycling for ever.
    for _ in 0..MAX_ITERATIONS {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if simplex[0].1 == simplex[k].1 && simplex[0].1.is_finite() {
            // Flat: no vertex is better than another, so no step can choose.
            return Ok(best(&simplex, Stop::Converged));
        }
        let size = simplex[1..]
            .iter()
            .map(|(x, _)| x.iter().zip(&simplex[0].0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        if size < tol {
            return Ok(best(&simplex, Stop::Converged));
        }
        let worst = simplex[k].clone();
        let centroid: Vec<f64> =
            (0..k).map(|j| simplex[..k].iter().map(|(x, _)| x[j]).sum::<f64>() / k as f64).collect();
        let xr = affine(&centroid, &worst.0, -1.0);
        let r = if onto_vertex(&xr, &simplex) {
            (xr, f64::INFINITY)
        } else {
            let Some(r) = eval(xr)? else { return Ok(best(&simplex, Stop::Budget)) };
            r
        };
        if r.1 < simplex[0].1 {
            let Some(e) = eval(affine(&centroid, &worst.0, -2.0))? else {
                simplex[k] = r;
                return Ok(best(&simplex, Stop::Budget));
            };
            simplex[k] = if e.1 < r.1 { e } else { r };
            continue;
        }
        if r.1 < simplex[k - 1].1 {
            simplex[k] = r;
            continue;
        }
        // Contract: outside when the reflection beat the worst, inside otherwise.
        let (t, against) = if r.1 < worst.1 { (-0.5, r.1) } else { (0.5, worst.1) };
        let xc = affine(&centroid, &worst.0, t);
        let c = if onto_vertex(&xc, &simplex) {
            (xc, f64::INFINITY)
        } else {
            let Some(c) = eval(xc)? else {
                if r.1 < worst.1 {
                    simplex[k] = r;
                }
                return Ok(best(&simplex, Stop::Budget));
            };
            c
        };
        // Lagarias et al.: the outside contraction is kept when no worse than the reflection,
        // the inside one only when better than the worst (a tie would contract for ever).
        if c.1 < against || (t < 0.0 && c.1 <= against) {
            simplex[k] = c;
            continue;
        }
        // Shrink towards the best.
        for i in 1..=k {
            let x = affine(&simplex[0].0, &simplex[i].0, 0.5);
            match eval(x)? {
                Some(v) => simplex[i] = v,
                None => return Ok(best(&simplex, Stop::Budget)),
            }
        }
    }
    Ok(best(&simplex, Stop::Budget))
}

/// The most iterations of the search, whatever the budget.
const MAX_ITERATIONS: usize = 10_000;

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn run(f: impl Fn(&[f64]) -> f64, start: &[f64], budget: usize) -> (Found, usize) {
        let mut n = 0;
        let found = minimise::<()>(start, 0.25, 1e-6, |x| {
            n += 1;
            Ok((n <= budget).then(|| f(x)))
        })
        .unwrap();
        (found, n.min(budget))
    }

    #[test]
    fn it_finds_a_quadratic_bowl_inside_the_box_and_a_minimum_on_its_edge() {
        let bowl = |x: &[f64]| (x[0] - 0.3).powi(2) + 4.0 * (x[1] - 0.7).powi(2);
        let (f, n) = run(bowl, &[0.5, 0.5], 500);
        assert_eq!(f.stop, Stop::Converged);
        assert!((f.x[0] - 0.3).abs() < 1e-4 && (f.x[1] - 0.7).abs() < 1e-4, "{f:?} after {n}");
        // The minimum of the unconstrained function lies outside: the box's edge.
        let (f, _) = run(|x: &[f64]| (x[0] - 1.5).powi(2) + x[1].powi(2), &[0.5, 0.5], 500);
        assert!((f.x[0] - 1.0).abs() < 1e-4 && f.x[1].abs() < 1e-4, "{f:?}");
    }

    #[test]
    fn a_flat_objective_stops_at_once_and_a_cached_one_cannot_cycle() {
        let mut calls = 0;
        let f = minimise::<()>(&[0.5, 0.5], 0.25, 1e-6, |_| {
            calls += 1;
            Ok(Some(7.0))
        })
        .unwrap();
        assert_eq!((f.stop, calls), (Stop::Converged, 3));
        // Two levels only (a ragged objective): the search ends without a budget.
        let f = minimise::<()>(&[0.5, 0.5], 0.25, 1e-9, |x| Ok(Some(if x[0] > 0.6 { 1.0 } else { 2.0 }))).unwrap();
        assert!(f.f == 1.0, "{f:?}");
    }

    #[test]
    fn the_budget_stops_it_with_the_best_so_far_and_it_is_deterministic() {
        let rosen = |x: &[f64]| (1.0 - 2.0 * x[0]).powi(2) + 100.0 * (2.0 * x[1] - (2.0 * x[0]).powi(2)).powi(2);
        let (a, n) = run(rosen, &[0.1, 0.9], 12);
        assert_eq!((a.stop, n), (Stop::Budget, 12));
        assert!(a.f < rosen(&[0.1, 0.9]));
        assert_eq!(run(rosen, &[0.1, 0.9], 12).0, a);
        // A minimum near an end, where a reflection is projected onto a vertex: the simplex
        // contracts into the box instead of collapsing on its end.
        let (f, _) = run(|x: &[f64]| (x[0] - 0.9).powi(2), &[0.5], 200);
        assert!((f.x[0] - 0.9).abs() < 1e-3, "{f:?}");
        // One dimension.
        let (f, _) = run(|x: &[f64]| (x[0] - 0.42).abs(), &[0.9], 200);
        assert!((f.x[0] - 0.42).abs() < 1e-4, "{f:?}");
    }
}
