//! Small scenes with known answers: the stages together, without a tuft.

use nalgebra::Vector3;

use super::case::scene_params;
use super::chain::joint_separation;
use super::roles::Role;
use super::scene::Scene;
use super::teeth::Teeth;
use crate::config::CaseConfig;
use crate::model::{FibreProps, TakerIn};

pub(super) fn params() -> (super::scene::SceneParams, TakerIn, FibreProps) {
    let cfg = CaseConfig::default();
    let t = TakerIn::new(&cfg.machine);
    let props = FibreProps::new(&cfg.material.resolve(), 1.0);
    (scene_params(&cfg, &t, &props), t, props)
}

pub(super) fn no_teeth(t: &TakerIn) -> Teeth {
    Teeth::new(10.0, t.tooth_speed, t.tooth_step, 0, (-1.0, 1.0), 1.0, 0.5, 0.026)
}

pub(super) fn straight(from: Vector3<f64>, dir: Vector3<f64>) -> Vec<Vector3<f64>> {
    (0..4).map(|k| from + f64::from(k) * dir.normalize()).collect()
}

fn momentum_x(s: &Scene) -> f64 {
    s.fibres.iter().flatten().map(|g| s.params.inertia.mass * g.v.x).sum()
}

fn kinetic_energy(s: &Scene) -> f64 {
    let (m, i) = (s.params.inertia.mass, s.params.inertia.inertia_perp);
    s.fibres.iter().flatten().map(|g| 0.5 * m * g.v.norm_squared() + 0.5 * i * g.w.norm_squared()).sum()
}

/// A fibre in front of the nip with no tooth moves with the feed and needs no solve.
#[test]
fn a_free_fibre_moves_with_the_feed() {
    let (p, t, _) = params();
    let feed = p.scaled_feed_speed;
    let start = straight(Vector3::new(0.5, 0.0, 0.0), Vector3::new(1.0, 0.2, 0.1));
    let mut s = Scene::new(std::slice::from_ref(&start), no_teeth(&t), p);
    for _ in 0..16 {
        s.step();
    }
    assert_eq!(s.roles[0], Role::Free);
    assert_eq!(s.solver.solves, 0);
    let moved = s.chains()[0][0] - start[0];
    assert!((moved - Vector3::new(feed * s.time, 0.0, 0.0)).norm() < 1e-12, "{moved}");
}

/// A fibre across the gripping line is gripped at its crossing; the grip point moves with the
/// feed even when the fibre is set spinning.
#[test]
fn a_gripped_point_moves_with_the_feed() {
    let (p, t, _) = params();
    let feed = p.scaled_feed_speed;
    let mut s = Scene::new(&[straight(Vector3::new(-1.5, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0))], no_teeth(&t), p);
    for g in &mut s.fibres[0] {
        g.w = Vector3::new(0.0, 0.0, 2.0);
    }
    s.step();
    let Role::Gripped(g) = s.roles[0] else { panic!("{:?}", s.roles[0]) };
    assert_eq!((g.segment, g.along), (1, 0.0));
    for _ in 0..31 {
        s.step();
    }
    let at = s.fibres[0][1].centre;
    assert!((at - (g.origin + Vector3::new(feed * (s.time - g.since), 0.0, 0.0))).norm() < 1e-3, "{at}");
    assert!(s.invariants.grip_position_error < 1e-3, "{:?}", s.invariants);
    assert!(joint_separation(&s.fibres[0], 1.0) < 1e-12);
}

/// A fibre crossing a tooth's path is hooked and its hooking point then travels with the tooth
/// (within 1 µm at the end; within 5 µm, less than half a fibre diameter, at every step).
#[test]
fn a_carded_point_moves_with_its_tooth() {
    let (p, t, _) = params();
    // Column 0 appears at x0 = 2.0; tooth 0 runs along y = 0 (y-range 0.5..0.5).
    let teeth = Teeth::new(2.0, t.tooth_speed, t.tooth_step, 1, (0.5, 0.5), 1.0, 0.5, 0.026);
    assert!(teeth.tooth_y(0, 0).abs() < 1e-15);
    let start = straight(Vector3::new(0.5, -0.5, 0.2), Vector3::new(1.0, 0.2, 0.0));
    // Alone in the scene it would be withdrawn as soon as it is carded.
    let p = super::scene::SceneParams { drop_withdrawn_fibres: false, ..p };
    let mut s = Scene::new(&[start], teeth, p);
    for _ in 0..24 {
        s.step();
    }
    let Role::Carded(h) = s.roles[0] else { panic!("not carded: {:?}", s.roles[0]) };
    let c = s.fibres[0][h.segment].centre + h.along * s.fibres[0][h.segment].axis;
    let tooth = Vector3::new(s.teeth.column_x(0, s.time).unwrap_or(f64::NAN), 0.0, 0.0);
    assert!((c.x - (tooth.x + h.offset.x)).abs() < 1e-3 && (c.y - h.offset.y).abs() < 1e-3, "{c} vs {tooth}");
    // The anchor's compliance lets the point lag by a few µm in the step that jerks it from the
    // feed to the tooth's speed; it is back on the tooth within a step.
    assert!(s.invariants.card_position_error < 5e-3, "{:?}", s.invariants);
    assert!(s.invariants.joint_separation < 1e-3);
}

/// A carded fibre is withdrawn once it is clear ahead of every fibre that is not carded: it then
/// moves rigidly with its tooth; a fibre still within reach of the tuft stays carded.
#[test]
fn a_carded_fibre_clear_of_the_tuft_is_withdrawn_and_moves_with_its_tooth() {
    let (p, t, _) = params();
    let teeth = Teeth::new(2.0, t.tooth_speed, t.tooth_step, 1, (0.5, 0.5), 1.0, 0.5, 0.026);
    let carded = straight(Vector3::new(0.5, -0.5, 0.2), Vector3::new(1.0, 0.2, 0.0));
    // Behind the carded fibre, out of the teeth's reach (z far away does not matter: teeth act
    // through the thickness, so keep it at x < x0 - 1, where no column passes in the test).
    let behind = straight(Vector3::new(-0.5, 3.0, 0.0), Vector3::new(0.0, 1.0, 0.0));
    let mut s = Scene::new(&[carded, behind], teeth, p);
    let mut was_carded_first = false;
    for _ in 0..40 {
        s.step();
        was_carded_first |= matches!(s.roles[0], Role::Carded(_));
        if matches!(s.roles[0], Role::Withdrawn(_)) {
            break;
        }
    }
    assert!(was_carded_first, "{:?}", s.roles[0]);
    let Role::Withdrawn(_) = s.roles[0] else { panic!("not withdrawn: {:?}", s.roles[0]) };
    let before = s.fibres[0][0].centre;
    let t0 = s.time;
    s.step();
    let moved = s.fibres[0][0].centre - before;
    assert!((moved - Vector3::new(t.tooth_speed * (s.time - t0), 0.0, 0.0)).norm() < 1e-12, "{moved}");
    assert!(s.fibres[0].iter().all(|g| g.w == Vector3::zeros()));
    assert!(!matches!(s.roles[1], Role::Withdrawn(_) | Role::Carded(_)));
}

/// A free fibre A thrown across the path of another, B, with friction coefficient `mu`.
pub(super) fn thrown_across(mu: f64) -> Scene {
    let (p, t, props) = params();
    let d = props.diameter;
    let a = straight(Vector3::new(0.5, -1.5, 0.0), Vector3::new(0.0, 1.0, 0.0));
    // B lies across A's path a little ahead in x, tilted so the contact has friction work to do.
    let b = straight(Vector3::new(0.5 + d + 0.01, -1.0, -1.0), Vector3::new(0.0, 1.0, 1.0));
    let mut s = Scene::new(&[a, b], no_teeth(&t), super::scene::SceneParams { mu, ..p });
    for g in &mut s.fibres[0] {
        g.v += Vector3::new(2.0, 0.3, 0.0);
    }
    s
}

/// A free fibre thrown across another's path: the contact stops the overlap, momentum along x is
/// conserved (no external impulse), kinetic energy does not grow, friction stays in its cone.
#[test]
fn a_collision_conserves_momentum_and_does_not_penetrate() {
    let mut s = thrown_across(params().0.mu);
    let (p0, e0) = (momentum_x(&s), kinetic_energy(&s));
    for _ in 0..40 {
        s.step();
    }
    assert!(s.solver.solves > 0, "the fibres never met");
    assert_eq!(s.solver.not_converged, 0);
    let (p1, e1) = (momentum_x(&s), kinetic_energy(&s));
    assert!((p1 - p0).abs() < 1e-3 * p0.abs(), "momentum {p0} → {p1}");
    assert!(e1 <= e0 * (1.0 + 1e-6), "energy {e0} → {e1}");
    let moved_b = s.fibres[1][0].v.x - s.params.scaled_feed_speed;
    assert!(moved_b > 0.1, "B was not pushed: {moved_b}");
    assert!(s.invariants.penetration < 0.1, "{:?}", s.invariants);
    assert!(s.invariants.cone_excess < 1e-3, "{:?}", s.invariants);
}

/// Without the broad phase a collision steps the same to the bit, and the near list is not used.
#[test]
fn a_collision_without_the_broad_phase_is_the_same_to_the_bit() {
    let (mut on, mut off) = (thrown_across(0.25), thrown_across(0.25));
    off.params.broad_phase = false;
    for _ in 0..40 {
        on.step();
        off.step();
    }
    assert!(on.solver.solves > 0, "the fibres never met");
    assert!(on.near.rebuilds > 0 && off.near.rebuilds + off.near.refreshed == 0, "{:?} {:?}", on.near, off.near);
    assert!(on.fibres == off.fibres && on.solver == off.solver && on.invariants == off.invariants);
}

/// A sub-step allocates per step, not per fibre, once its buffers have grown: 40 moving fibres
/// cost fewer than 30 allocations a step more than 10 do (the scene keeps every fibre's
/// dynamics, velocities and retry state; docs/notes/2026-12-23-default-and-cost.md,
/// "Allocations in the step").
#[test]
fn a_step_allocates_nothing_per_fibre() {
    let allocations_of_a_step = |n: usize| {
        let (p, t, _) = params();
        let dir = Vector3::new(1.0, 0.2, 0.1);
        let fibres: Vec<_> =
            (0..n).map(|k| straight(Vector3::new(0.5, 2.0 * (k % 8) as f64, 2.0 * (k / 8) as f64), dir)).collect();
        let mut s = Scene::new(&fibres, no_teeth(&t), p);
        for g in s.fibres.iter_mut().flatten() {
            g.v.z += 0.3;
        }
        for _ in 0..3 {
            s.step();
        }
        let before = crate::alloc_count::allocations();
        s.step();
        let made = crate::alloc_count::allocations() - before;
        assert!(s.roles.iter().all(|r| *r == Role::Free), "{:?}", s.roles);
        made
    };
    let (few, many) = (allocations_of_a_step(10), allocations_of_a_step(40));
    eprintln!("a step: {few} allocations with 10 fibres, {many} with 40");
    assert!(many < few + 30, "10 fibres: {few} allocations a step, 40 fibres: {many}");
}

/// With the elimination reused while a fibre has turned at most one rotation limit
/// (`fidelity.elimination_reuse_rad`; both fibres here turn about a limit a step, so half of one
/// reuses almost nothing), the collision still conserves momentum, gains no energy, does not
/// penetrate and stays in the cone, and the fibres end within 0.05 d_f of where the paper's
/// scheme (every elimination made anew) puts them. Measured: 0.029 d_f at one limit, 0.064 at
/// two, 0.14 at four, against 0.003 for the paper's scheme at twice the rotation limit: a stale
/// A errs at first order in the turn since it was made, where a longer step errs at higher order
/// (docs/notes/2026-12-24-what-sets-the-step.md).
#[test]
fn a_collision_with_reused_eliminations_keeps_the_invariants_and_the_path() {
    let (mut paper, mut reused) = (thrown_across(0.25), thrown_across(0.25));
    reused.params.elimination_reuse = reused.params.max_rotation;
    let (p0, e0) = (momentum_x(&reused), kinetic_energy(&reused));
    for _ in 0..40 {
        paper.step();
        reused.step();
    }
    assert_eq!(paper.eliminations[1], 0, "the paper's scheme reuses nothing");
    let [made, kept] = reused.eliminations;
    assert!(kept > 0, "{made} made, {kept} reused");
    assert!(reused.solver.solves > 0 && reused.solver.not_converged == 0);
    let (p1, e1) = (momentum_x(&reused), kinetic_energy(&reused));
    assert!((p1 - p0).abs() < 1e-3 * p0.abs(), "momentum {p0} → {p1}");
    assert!(e1 <= e0 * (1.0 + 1e-6), "energy {e0} → {e1}");
    assert!(reused.invariants.penetration < 0.1 && reused.invariants.cone_excess < 1e-3, "{:?}", reused.invariants);
    let d = 2.0 * reused.params.radius;
    let off =
        paper.fibres.iter().flatten().zip(reused.fibres.iter().flatten()).map(|(a, b)| (a.centre - b.centre).norm());
    let off = off.fold(0.0, f64::max) / d;
    eprintln!("reused eliminations: {made} made, {kept} reused; centres {off:.2e} d_f off the paper's scheme");
    assert!(off > 0.0 && off < 0.05, "centres {off} d_f off the paper's scheme");
}
