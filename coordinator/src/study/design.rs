//! Which configurations a study evaluates: one at a time (the base and each input at its low and
//! high value), or Morris's elementary-effects trajectories (Morris 1991, with Campolongo et al.
//! 2007's μ*) on a grid of `LEVELS` levels over each input's range, seeded.

use shared::rng::Rng;

use super::inputs::Ranged;

/// Levels of Morris's grid over each input's range: 0, ⅓, ⅔, 1.
pub const LEVELS: u32 = 4;

/// Morris's step on the unit range, p / (2 (p − 1)) = ⅔ for four levels: every step is a jump
/// of two levels.
pub fn morris_delta() -> f64 {
    f64::from(LEVELS) / (2.0 * f64::from(LEVELS - 1))
}

/// One configuration a study runs: a value for some of its inputs, the base for the rest.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Its name, also its folder's (`base`, `mu-low`, `t03-s05`).
    pub name: String,
    /// (index into the study's inputs, value) for each input set away from its base.
    pub values: Vec<(usize, f64)>,
}

/// The one-at-a-time design: `base`, then `NAME-low` and `NAME-high` for each input.
pub fn one_at_a_time(inputs: &[Ranged]) -> Vec<Evaluation> {
    let mut out = vec![Evaluation { name: "base".into(), values: Vec::new() }];
    for (i, r) in inputs.iter().enumerate() {
        out.push(Evaluation { name: format!("{}-low", r.input.name), values: vec![(i, r.low)] });
        out.push(Evaluation { name: format!("{}-high", r.input.name), values: vec![(i, r.high)] });
    }
    out
}

/// One Morris trajectory: k + 1 points of the unit cube, each after the first one input away
/// from the one before by ±Δ; `order[j]` is the input step j + 1 moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Its points, on the unit cube's grid.
    pub points: Vec<Vec<f64>>,
    /// The input each step moves.
    pub order: Vec<usize>,
}

/// `r` Morris trajectories over `k` inputs, from `seed`: each starts at a random grid point, and
/// moves the inputs once each in a random order, up by Δ from the two lower levels and down from
/// the two upper ones (so every point stays on the grid).
pub fn morris(k: usize, r: u32, seed: u64) -> Vec<Trajectory> {
    let mut rng = Rng::new(seed);
    let level = |l: u64| l as f64 / f64::from(LEVELS - 1);
    let delta = morris_delta();
    (0..r)
        .map(|_| {
            let mut x: Vec<f64> = (0..k).map(|_| level(rng.next_u64() % u64::from(LEVELS))).collect();
            let mut order: Vec<usize> = (0..k).collect();
            // Fisher–Yates.
            for i in (1..k).rev() {
                order.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
            }
            let mut points = vec![x.clone()];
            for &i in &order {
                x[i] = if x[i] + delta <= 1.0 + 1e-12 { x[i] + delta } else { x[i] - delta };
                // Exactly on the grid again.
                x[i] = (x[i] * f64::from(LEVELS - 1)).round() / f64::from(LEVELS - 1);
                points.push(x.clone());
            }
            Trajectory { points, order }
        })
        .collect()
}

/// The evaluations of Morris trajectories: `tTT-sSS`, each input at low + u (high − low).
pub fn morris_evaluations(inputs: &[Ranged], trajectories: &[Trajectory]) -> Vec<Evaluation> {
    let mut out = Vec::new();
    for (t, traj) in trajectories.iter().enumerate() {
        for (s, u) in traj.points.iter().enumerate() {
            let values = inputs
                .iter()
                .zip(u)
                .enumerate()
                .map(|(i, (r, &u))| (i, r.input.round(r.low + u * (r.high - r.low))))
                .collect();
            out.push(Evaluation { name: format!("t{t:02}-s{s:02}"), values });
        }
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_trajectory_moves_each_input_once_by_delta_on_the_grid() {
        let (k, delta) = (11, morris_delta());
        for t in morris(k, 20, 7) {
            assert_eq!(t.points.len(), k + 1);
            let mut moved = t.order.clone();
            moved.sort_unstable();
            assert_eq!(moved, (0..k).collect::<Vec<_>>());
            for (j, &i) in t.order.iter().enumerate() {
                let (a, b) = (&t.points[j], &t.points[j + 1]);
                assert!(((b[i] - a[i]).abs() - delta).abs() < 1e-12);
                assert!((0..k).filter(|&o| o != i).all(|o| a[o] == b[o]));
                assert!(b.iter().all(|&u| (0.0..=1.0).contains(&u) && (u * 3.0 - (u * 3.0).round()).abs() < 1e-12));
            }
        }
    }

    #[test]
    fn trajectories_are_seeded() {
        assert_eq!(morris(5, 4, 1), morris(5, 4, 1));
        assert_ne!(morris(5, 4, 1), morris(5, 4, 2));
    }
}
