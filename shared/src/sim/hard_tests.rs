//! Hard scenes (issue 5), each small and seeded by construction: nearly parallel fibres in
//! contact along their length, many contacts on one segment, very high friction, and a fibre
//! gripped and hooked at once at the CF = EG boundary; whole cases at hard settings (a dense
//! tuft, the fastest taker-in, the smallest scale-up). Each must end with no NaN and no panic,
//! every solve converged, and the scene's invariants held. What they measured is printed with
//! `--nocapture` (docs/notes/2026-12-18-hard-scenes.md, "Hard scenes").

use nalgebra::Vector3;

use super::roles::Role;
use super::scene::{Scene, SceneParams};
use super::teeth::Teeth;
use super::tests::{no_teeth, params, straight, thrown_across};
use crate::config::Machine;
use crate::model::TakerIn;

/// The default machine's tooth tip radius, mm: how far a carded point may be from its tooth.
fn tip_radius() -> f64 {
    Machine::default().tip_radius_mm
}

/// The default scene parameters with friction coefficient `mu`; the taker-in; d_f.
fn setup(mu: f64) -> (SceneParams, TakerIn, f64) {
    let (p, t, props) = params();
    (SceneParams { mu, ..p }, t, props.diameter)
}

/// Runs `steps` sub-steps and asserts what every hard scene must hold; returns the scene.
fn run_and_check(name: &str, mut s: Scene, steps: usize) -> Scene {
    for _ in 0..steps {
        s.step();
    }
    let (v, i) = (&s.solver, &s.invariants);
    println!(
        "{name}: solves {} (largest {} unknowns), PGS sweeps {}, fall-backs {}, not converged {}, worst error {:.1e}; \
         overlap {:.4} d_f, joints {:.1e} l, cone {:.1e}, grip {:.1e} mm, card {:.1e} mm, steps {}",
        v.solves,
        v.largest_lcp,
        v.pgs_sweeps,
        v.fallbacks,
        v.not_converged,
        v.worst_error,
        i.penetration,
        i.joint_separation,
        i.cone_excess,
        i.grip_position_error,
        i.card_position_error,
        s.steps
    );
    assert!(v.solves > 0, "{name}: the fibres never met");
    assert!(!i.non_finite, "{name}: {i:?}");
    assert_eq!(v.not_converged, 0, "{name}: {v:?}");
    let broken = i.describe(i.broken(tip_radius()));
    assert!(broken.is_empty(), "{name}: {broken}");
    s
}

/// Two fibres side by side along their whole length, 1e-7 rad off parallel, one driven into
/// the other: the closest points of nearly parallel segments, a contact along a line.
#[test]
fn nearly_parallel_fibres_in_contact_along_their_length() {
    let (p, t, d) = setup(0.25);
    let a = straight(Vector3::new(0.5, -1.5, 0.0), Vector3::new(0.0, 1.0, 0.0));
    let b = straight(Vector3::new(0.5 + 1.02 * d, -1.5, 0.0), Vector3::new(1e-7, 1.0, 0.0));
    let mut s = Scene::new(&[a, b], no_teeth(&t), p);
    for g in &mut s.fibres[0] {
        g.v.x += 0.5;
    }
    let s = run_and_check("parallel", s, 40);
    assert!(s.fibres[1][1].v.x > s.params.scaled_feed_speed + 0.05, "B was not pushed");
}

/// Two parallel fibres two diameters apart, both across the paths of a column's teeth: the
/// column hooks the first and drags it into the second, which it hooks too, and the two turn
/// about their hooks pressed together along their length (a clump on the teeth, as in a carded
/// tuft). A single contact at the closest points of such a pair let them sink 0.26 d_f into each
/// other here; the contacts at the ends of the facing stretch hold them apart. Which of the
/// column's two teeth (y = 0 and 1) hooks which fibre depends on the step: at 0.0075 rad both hung
/// on the tooth at y = 0, at 0.00375 the first fibre on the one at y = 1.
#[test]
fn parallel_fibres_hooked_by_one_column() {
    let (p, t, d) = setup(0.25);
    let teeth = Teeth::new(2.0, t.tooth_speed, t.tooth_step, 1, (0.5, 0.5), 1.0, 0.5, 0.5 * d + tip_radius());
    let a = straight(Vector3::new(2.3, -1.2, 0.0), Vector3::new(0.0, 1.0, 0.0));
    let b = straight(Vector3::new(2.3 + 2.0 * d, -1.7, 0.0), Vector3::new(0.0, 1.0, 0.0));
    let p = SceneParams { drop_withdrawn_fibres: false, ..p };
    let s = run_and_check("parallel, on one column", Scene::new(&[a, b], teeth, p), 60);
    for r in &s.roles {
        assert!(matches!(r, Role::Carded(h) if h.column == 0), "{r:?}");
    }
    // Pressed together: the two fibres are the only pair, so the deepest overlap is theirs.
    assert!(s.invariants.penetration > 0.0, "the hooked fibres do not touch: {:?}", s.invariants);
}

/// Eight fibres lying across one segment of a ninth, which is driven up into them: many
/// contacts on one segment, coupled through one fibre's dynamics.
#[test]
fn many_contacts_on_one_segment() {
    let (p, t, d) = setup(0.25);
    let mut fibres = vec![straight(Vector3::new(0.5, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0))];
    for k in 0..8 {
        let x = 1.55 + 0.12 * f64::from(k);
        fibres.push(straight(Vector3::new(x, -1.5, 1.02 * d), Vector3::new(0.0, 1.0, 0.0)));
    }
    let mut s = Scene::new(&fibres, no_teeth(&t), p);
    for g in &mut s.fibres[0] {
        g.v.z += 0.5;
    }
    let s = run_and_check("many contacts", s, 40);
    // All eight were in one LCP at once (6 unknowns a contact with 4 friction directions).
    assert!(s.solver.largest_lcp >= 8 * 6, "{:?}", s.solver);
}

/// A free fibre thrown across another (the unit test's collision) at μ = 1 and 2, the cone
/// wider than the normal: sticking contacts that PGS's friction blocks find hard.
#[test]
fn very_high_friction() {
    for mu in [1.0, 2.0] {
        run_and_check(&format!("mu {mu}"), thrown_across(mu), 40);
    }
}

/// A fibre across the gripping line (gripped at arc length 1 of 3, EG = 1) whose far joint
/// (arc length 2, CF = 1) lies on a tooth's path: hooked at the CF = EG boundary, where the
/// rule says carded; the scene must stay sound through the switch from grip to card.
#[test]
fn gripped_and_hooked_at_the_cf_eg_boundary() {
    let (p, t, d_f) = setup(0.25);
    // Joint points at x = -1, 0, 1, 2 (y = 0): gripped at the second; tooth 0 of column 0 runs
    // along y = 0 and appears at x0 = 0.999, just behind the third.
    let teeth = Teeth::new(0.999, t.tooth_speed, t.tooth_step, 1, (0.5, 0.5), 1.0, 0.5, 0.5 * d_f + tip_radius());
    let fibre = straight(Vector3::new(-1.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0));
    let other = straight(Vector3::new(0.5, 0.02, -1.0), Vector3::new(0.0, 0.0, 1.0));
    let p = SceneParams { drop_withdrawn_fibres: false, ..p };
    let mut s = Scene::new(&[fibre, other], teeth, p);
    let mut seen = Vec::new();
    for _ in 0..24 {
        s.step();
        let name = s.roles[0].name();
        if seen.last() != Some(&name) {
            seen.push(name);
        }
    }
    println!("boundary: roles of the fibre over time {seen:?}");
    // CF ≥ EG: at the boundary the card wins (hooked in the step it is first gripped).
    assert!(matches!(s.roles[0], Role::Carded(_)), "{:?}", s.roles[0]);
    assert!(!s.invariants.non_finite && s.solver.not_converged == 0);
    let broken = s.invariants.describe(s.invariants.broken(tip_radius()));
    assert!(broken.is_empty(), "{broken}");
}

/// A whole case (200-fibre tuft, layer `layer`) at a hard setting, or its first `limit` tooth
/// columns: it must card, with no NaN, every solve converged and every invariant held.
fn whole_case(name: &str, cfg: &crate::config::CaseConfig, layer: u32, limit: Option<u32>) -> super::CaseResult {
    let tuft = crate::tuft::for_case(cfg, 0).expect("the tuft is made");
    let r = super::case::run_first_columns(cfg, &tuft, layer, false, limit, crate::budget::Budget::UNLIMITED)
        .expect("no budget");
    let (v, i) = (&r.solver, &r.invariants);
    println!(
        "{name}: W {:.1} %, at most {} of {} columns, {} steps, {:.2} s; solves {} (largest {}), fall-backs {}, not converged {}, \
         worst error {:.1e}; overlap {:.4} d_f, joints {:.1e} l, cone {:.1e}; {} steps taken again ({} for an overlap); \
         {} fibres carded, {} withdrawn; ended: {:?}",
        r.w_percent,
        limit.map_or(r.tooth_columns, |n| n.min(r.tooth_columns)),
        r.tooth_columns,
        r.substeps,
        r.seconds,
        v.solves,
        v.largest_lcp,
        v.fallbacks,
        v.not_converged,
        v.worst_error,
        i.penetration,
        i.joint_separation,
        i.cone_excess,
        r.retried_steps,
        r.overlap_retries,
        r.fibres_carded,
        r.fibres_withdrawn,
        r.reason
    );
    assert!(r.carded && r.fibres_carded > 0, "{name}: nothing was carded");
    assert!(!i.non_finite && r.w_percent.is_finite(), "{name}: {i:?}");
    assert_eq!(v.not_converged, 0, "{name}: {v:?}");
    let broken = i.describe(i.broken(cfg.machine.tip_radius_mm));
    assert!(broken.is_empty(), "{name}: {broken}");
    r
}

/// A dense tuft: the default 200 fibres in a box of 4.3 × 0.3 × 0.3 mm, a volume fraction
/// above 15 % (the default box's is 3.3 %), carded at 700 rpm, 8 thou.
#[test]
fn a_dense_tuft() {
    let mut cfg = crate::config::CaseConfig::default();
    cfg.tuft.box_mm = [4.3, 0.3, 0.3];
    let props = crate::model::FibreProps::of_case(&cfg);
    let t = &cfg.tuft;
    let fibre_volume =
        f64::from(t.fibres * t.segments) * t.segment_length_mm * 0.25 * std::f64::consts::PI * props.diameter.powi(2);
    let fraction = fibre_volume / (t.box_mm[0] * t.box_mm[1] * t.box_mm[2]);
    assert!(fraction >= 0.15, "volume fraction {fraction:.3}");
    println!("dense tuft: volume fraction {fraction:.3}");
    whole_case("dense tuft", &cfg, 50, None);
}

/// The fastest taker-in, 1200 rpm, at the smallest gauge, 8 thou: the teeth move 1.7 times as
/// fast as at 700 rpm and the feed advance between columns is 1.7 times shorter.
#[test]
fn the_fastest_taker_in_at_the_smallest_gauge() {
    let mut cfg = crate::config::CaseConfig::default();
    (cfg.machine.taker_in_speed_rpm, cfg.machine.gauge_thou) = (1200.0, 8.0);
    whole_case("1200 rpm, 8 thou", &cfg, 50, None);
}

/// The smallest scale-up the code accepts, K = 1: the real machine's interval between teeth,
/// 500 times shorter than the paper's, so a column's feed advance and its sub-steps are 500 times
/// shorter and a case has thousands of columns. The test runs the first `COLUMNS` of layer 50,
/// where the first columns comb the lap's free end, and asserts they card it soundly.
#[test]
fn the_smallest_scale_up() {
    const COLUMNS: u32 = 30;
    let mut cfg = crate::config::CaseConfig::default();
    cfg.machine.scale_up = 1.0;
    let r = whole_case("K = 1", &cfg, 50, Some(COLUMNS));
    assert!(r.tooth_columns > 1000, "K = 1 has only {} columns a case", r.tooth_columns);
}

/// A fibre hooked beside two others it crosses (800 rpm, 8 thou, tuft 0, layer 15): the rows
/// predicted every gap of the step to stay 0, but the closest points slid across segments that
/// turned, and the step left fibres 31 and 84 0.19 d_f deep (0.108 d_f after the projection, which
/// translates whole fibres and could not undo a three-fibre weave). That step must be taken again,
/// split finer, and the case end within the 0.1 d_f overlap invariant. The scene was found at
/// the earlier rotation limit, 0.03 rad (64 splits), which the test keeps so that the step it
/// guards against still happens.
#[test]
fn a_step_that_leaves_a_deep_new_overlap_is_taken_again_finer() {
    let mut cfg = crate::config::CaseConfig::default();
    (cfg.machine.taker_in_speed_rpm, cfg.machine.gauge_thou) = (800.0, 8.0);
    (cfg.fidelity.max_rotation_rad, cfg.fidelity.max_splits) = (0.03, 64);
    let r = whole_case("800 rpm, 8 thou, layer 15", &cfg, 15, None);
    assert!(r.overlap_retries > 0, "no step was taken again for a new overlap");
    assert!(r.invariants.penetration < 0.05, "overlap {} d_f", r.invariants.penetration);
}

/// Fibres with their physical axial inertia (I∥/I⊥ ≈ 2e-4, docs/model.md §10, where MuJoCo blew up
/// within 15 steps): the spin about a segment's own axis is not a degree of freedom (a capsule
/// does not change with it), so the tiny I∥ never enters. Friction at a capsule's surface
/// pushes off its axis, which is what would spin it; a collision at μ = 1 must leave every
/// segment's angular velocity perpendicular to its axis, and the scene finite and sound.
#[test]
fn physical_axial_inertia_cannot_spin_a_segment_up() {
    let (_, _, props) = params();
    let ratio = props.inertia_axial / props.inertia_perp;
    assert!(ratio < 1e-3, "the physical ratio I∥/I⊥ = {ratio:.1e}");
    let s = run_and_check("axial inertia, mu 1", thrown_across(1.0), 40);
    let mut turning = 0.0_f64;
    for g in s.fibres.iter().flatten() {
        let spin = g.w.dot(&g.axis);
        assert!(spin.abs() <= 1e-9 * (1.0 + g.w.norm()), "axial spin {spin:e} of ω = {}", g.w);
        turning = turning.max(g.w.norm());
    }
    assert!(turning > 0.0, "the collision turned no segment");
    println!("axial inertia: I∥/I⊥ = {ratio:.1e}; largest |ω| {turning:.3e} rad/ms, axial spin 0 to 1e-9");
}
