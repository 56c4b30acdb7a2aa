//! One case end to end (docs/model.md §3, §8): a parameter point, a virtual tuft and a layer → the
//! carded tuftlet's weight percentage W.
//!
//! Placement [R]: the tuft is translated so that its largest x is x₀ = L_x and it is centred in
//! y. Cases that need no dynamics — the layer is below the gauge [P], or L_c ≤ 0 — are answered
//! from the tuft as generated, and the result says why. Otherwise n tooth steps of N_sub
//! sub-steps run (earlier end once no fibre is in the nip [P]), then the assemblies are found.

use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;

use super::chain::SegmentInertia;
use super::dump::LcpDump;
use super::roles::Role;
use super::scene::{Scene, SceneParams};
use super::stats::{Invariants, SolverStats, StageTimes};
use super::teeth::Teeth;
use crate::budget::Budget;
use crate::config::CaseConfig;
use crate::evaluate::{largest_assembly, touching_pairs};
use crate::model::{FibreProps, Layer, TakerIn};
use crate::tuft::Tuft;

/// Why a case ended as it did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// The layer is below the gauge: the teeth cannot reach it; no dynamics.
    BelowGauge,
    /// L_c ≤ 0: the tuft does not reach the teeth; no dynamics.
    NoCardingLength,
    /// All n tooth columns acted (or, in a hard scene's run of the first columns, all of those).
    AllColumns,
    /// No fibre was left in the nip before the last column.
    NoFibreGripped,
}

/// One frame for a snapshot: the fibres (x–y joint points) and their roles, and the teeth.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Frame {
    /// Tooth steps done.
    pub tooth_step: u32,
    /// Time, ms.
    pub time_ms: f64,
    /// Per fibre, its joint points in the x–y plane, mm.
    pub fibres: Vec<Vec<[f64; 2]>>,
    /// Per fibre, its role (`held`, `gripped`, `carded`, `free`).
    pub roles: Vec<&'static str>,
    /// The teeth in the x–y plane, mm.
    pub teeth: Vec<[f64; 2]>,
}

/// The result of a case.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CaseResult {
    /// Weight percentage of the carded tuftlet (the largest assembly), %.
    pub w_percent: f64,
    /// False when no dynamics was needed.
    pub carded: bool,
    /// Why the case ended.
    pub reason: Reason,
    /// L, the tuft's x-extent, mm.
    pub tuft_length_mm: f64,
    /// L_x, mm (when above the gauge).
    pub gripping_distance_mm: Option<f64>,
    /// Tooth columns n of the case (0 without dynamics).
    pub tooth_columns: u32,
    /// Steps run (sub-steps, and the parts of those split because the scene moved fast).
    pub substeps: u32,
    /// Of those, steps taken again, split finer: a segment turned too far, or the step left too
    /// deep a new overlap ([`super::scene::NEW_OVERLAP_RETRY`]).
    pub retried_steps: u32,
    /// Of those, the steps taken again for a new overlap.
    pub overlap_retries: u32,
    /// Fibres outside the largest assembly at the end.
    pub fibres_withdrawn: u32,
    /// Fibres hooked by a tooth.
    pub fibres_carded: u32,
    /// The solver over the case.
    pub solver: SolverStats,
    /// Fibre eliminations made anew and reused (`fidelity.elimination_reuse_rad`).
    #[serde(default)]
    pub eliminations: [u64; 2],
    /// The invariants over the case.
    pub invariants: Invariants,
    /// Seconds per stage.
    pub stages: StageTimes,
    /// Wall time of the case (tuft generation excluded), seconds.
    pub seconds: f64,
    /// Frames, when asked for.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub frames: Vec<Frame>,
}

/// The scene parameters a configuration means at a parameter point.
pub fn scene_params(cfg: &CaseConfig, t: &TakerIn, props: &FibreProps) -> SceneParams {
    let f = &cfg.fidelity;
    let r = &f.reductions;
    let tooth_step = t.tooth_step;
    SceneParams {
        inertia: SegmentInertia {
            mass: props.segment_mass,
            inertia_perp: props.inertia_perp,
            length: props.segment_length,
        },
        radius: props.radius(),
        mu: props.friction,
        h: tooth_step / f64::from(f.substeps),
        directions: f.friction_directions as usize,
        margin: f.contact_margin_mm,
        baumgarte: f.baumgarte,
        allowed_overlap: f.allowed_overlap * props.diameter,
        contact_correction: f.overlap_correction,
        scaled_feed_speed: t.column_advance / tooth_step,
        solver: cfg.solver,
        split_islands: r.split_islands,
        skip_static_islands: r.skip_static_islands,
        broad_phase: r.broad_phase,
        drop_withdrawn_fibres: r.drop_withdrawn_fibres,
        max_rounds: f.contact_rounds as usize,
        max_rotation: f.max_rotation_rad,
        max_splits: f.max_splits,
        anchor_compliance: f.anchor_compliance,
        split_card_correction: f.split_card_correction,
        hooking: f.hooking,
        elimination_reuse: f.elimination_reuse_rad,
    }
}

fn w_of(fibres: &[Vec<Vector3<f64>>], radius: f64, touching: f64) -> (f64, u32) {
    let pairs = touching_pairs(fibres, radius, touching);
    let big = largest_assembly(fibres.len(), &pairs).len();
    (100.0 * big as f64 / fibres.len().max(1) as f64, (fibres.len() - big) as u32)
}

/// W of the tuft as generated: all of it when generation found it one assembly at this
/// tolerance (no contact graph to build: a case below the gauge costs microseconds), else its
/// largest assembly.
fn as_generated(tuft: &Tuft, touching: f64) -> (f64, u32) {
    if tuft.connected_at == touching {
        (100.0, 0)
    } else {
        w_of(&tuft.fibres, tuft.radius, touching)
    }
}

/// Joint-point chains projected on the x–y plane.
fn xy(chains: &[Vec<Vector3<f64>>]) -> Vec<Vec<[f64; 2]>> {
    chains.iter().map(|c| c.iter().map(|p| [p.x, p.y]).collect()).collect()
}

fn frame(scene: &Scene, step: u32) -> Frame {
    Frame {
        tooth_step: step,
        time_ms: scene.time,
        fibres: xy(&scene.chains()),
        roles: scene.roles.iter().map(Role::name).collect(),
        teeth: scene.teeth.positions(scene.time),
    }
}

/// True if case `layer` of this configuration needs no dynamics whatever its tuft: the layer is
/// below the gauge and that reduction is on. Such a case costs microseconds (`run_case` answers
/// it from the tuft as generated), so a sweep may batch it.
pub fn below_gauge(cfg: &CaseConfig, layer: u32) -> bool {
    cfg.fidelity.reductions.skip_unreachable_layers
        && matches!(TakerIn::new(&cfg.machine).layer(layer, 0.0), Layer::BelowGauge)
}

/// A case stopped because its time budget ran out.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("exceeded its time limit of {limit_s} s in tooth step {tooth_step} of {tooth_columns} (after {steps} steps)")]
pub struct CaseOverBudget {
    /// The limit, seconds.
    pub limit_s: f64,
    /// The tooth step it was in (1-based).
    pub tooth_step: u32,
    /// The case's tooth columns.
    pub tooth_columns: u32,
    /// Steps taken.
    pub steps: u32,
}

/// Runs layer `layer` (1-based) of `tuft` at the configuration's parameter point.
pub fn run_case(cfg: &CaseConfig, tuft: &Tuft, layer: u32, record_frames: bool) -> CaseResult {
    run_first_columns(cfg, tuft, layer, record_frames, None, Budget::UNLIMITED)
        .unwrap_or_else(|e| unreachable!("a case without a budget cannot exceed it: {e}"))
}

/// [`run_case`] within a time budget: the same result when it finishes in time, else the error.
pub fn run_case_within(
    cfg: &CaseConfig,
    tuft: &Tuft,
    layer: u32,
    record_frames: bool,
    budget: Budget,
) -> Result<CaseResult, CaseOverBudget> {
    run_first_columns(cfg, tuft, layer, record_frames, None, budget)
}

/// [`run_case_within`] writing the case's LCPs as `dump` says (`tuftsweep case --dump-lcp`); the
/// result is the same as without it.
pub fn run_case_dumping(
    cfg: &CaseConfig,
    tuft: &Tuft,
    layer: u32,
    record_frames: bool,
    budget: Budget,
    dump: LcpDump,
) -> Result<CaseResult, CaseOverBudget> {
    run_columns(cfg, tuft, layer, record_frames, None, budget, Some(dump))
}

/// [`run_case_within`], stopped after the first `limit` tooth columns when there is one (a hard
/// scene's test of a case too long to run whole; `tooth_columns` is still the whole case's).
pub(super) fn run_first_columns(
    cfg: &CaseConfig,
    tuft: &Tuft,
    layer: u32,
    record_frames: bool,
    limit: Option<u32>,
    budget: Budget,
) -> Result<CaseResult, CaseOverBudget> {
    run_columns(cfg, tuft, layer, record_frames, limit, budget, None)
}

/// [`run_first_columns`] with the case's LCPs written to `dump`, if any.
fn run_columns(
    cfg: &CaseConfig,
    tuft: &Tuft,
    layer: u32,
    record_frames: bool,
    limit: Option<u32>,
    budget: Budget,
    dump: Option<LcpDump>,
) -> Result<CaseResult, CaseOverBudget> {
    let start = Instant::now();
    let t = TakerIn::new(&cfg.machine);
    let props = FibreProps::of_case(cfg);
    let touching = props.touching_mm(cfg);
    let length = tuft.length();
    let no_dynamics = |reason, lx| {
        let (w, withdrawn) = as_generated(tuft, touching);
        CaseResult {
            w_percent: w,
            carded: false,
            reason,
            tuft_length_mm: length,
            gripping_distance_mm: lx,
            tooth_columns: 0,
            substeps: 0,
            retried_steps: 0,
            overlap_retries: 0,
            fibres_withdrawn: withdrawn,
            fibres_carded: 0,
            solver: SolverStats::default(),
            eliminations: [0; 2],
            invariants: Invariants::default(),
            stages: StageTimes::default(),
            seconds: start.elapsed().as_secs_f64(),
            // The tuft as generated, when a picture was asked for.
            frames: if record_frames {
                vec![Frame {
                    tooth_step: 0,
                    time_ms: 0.0,
                    fibres: xy(&tuft.fibres),
                    roles: vec!["free"; tuft.fibres.len()],
                    teeth: Vec::new(),
                }]
            } else {
                Vec::new()
            },
        }
    };
    let (lx, columns) = match t.layer(layer, length) {
        Layer::BelowGauge if cfg.fidelity.reductions.skip_unreachable_layers => {
            return Ok(no_dynamics(Reason::BelowGauge, None))
        }
        // With the reduction off, an unreachable layer runs with zero columns: nothing hooks it.
        Layer::BelowGauge => (t.gripping_distance_at(t.gauge), 0),
        Layer::NoCardingLength { gripping_distance } => {
            return Ok(no_dynamics(Reason::NoCardingLength, Some(gripping_distance)))
        }
        Layer::Carded { gripping_distance, columns, .. } => (gripping_distance, columns),
    };
    // Placement: max x = x₀ = L_x, centred in y.
    let (max_x, y_lo, y_hi) =
        tuft.fibres.iter().flatten().fold((f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.max(p.x), a.1.min(p.y), a.2.max(p.y))
        });
    let shift = Vector3::new(lx - max_x, -0.5 * (y_lo + y_hi), 0.0);
    let placed: Vec<Vec<Vector3<f64>>> = tuft.fibres.iter().map(|f| f.iter().map(|p| p + shift).collect()).collect();
    let half = 0.5 * (y_hi - y_lo);
    let m = &cfg.machine;
    let capture = props.radius() + m.tip_radius_mm;
    let teeth = Teeth::new(
        lx,
        t.tooth_speed,
        t.tooth_step,
        columns,
        (-half, half),
        m.tooth_spacing_mm,
        m.column_offset_mm,
        capture,
    );
    let mut scene = Scene::new(&placed, teeth, scene_params(cfg, &t, &props));
    scene.budget = budget;
    scene.dump = dump;
    let mut frames = Vec::new();
    if record_frames {
        frames.push(frame(&scene, 0));
    }
    let substeps = cfg.fidelity.substeps;
    let mut reason = Reason::AllColumns;
    let run = limit.map_or(columns, |n| n.min(columns));
    'steps: for j in 0..run.max(1) {
        for _ in 0..substeps {
            scene.step();
            budget.check().map_err(|e| CaseOverBudget {
                limit_s: e.limit_s,
                tooth_step: j + 1,
                tooth_columns: columns,
                steps: scene.steps,
            })?;
            if scene.invariants.non_finite {
                break 'steps;
            }
        }
        if record_frames {
            frames.push(frame(&scene, j + 1));
        }
        if !scene.any_gripped() && j + 1 < columns {
            reason = Reason::NoFibreGripped;
            break;
        }
    }
    let clock = Instant::now();
    let (w, withdrawn) = w_of(&scene.chains(), tuft.radius, touching);
    let mut stages = scene.times;
    stages.evaluate = clock.elapsed().as_secs_f64();
    Ok(CaseResult {
        w_percent: w,
        carded: true,
        reason,
        tuft_length_mm: length,
        gripping_distance_mm: Some(lx),
        tooth_columns: columns,
        substeps: scene.steps,
        retried_steps: scene.retried,
        overlap_retries: scene.overlap_retries,
        fibres_withdrawn: withdrawn,
        fibres_carded: scene.ever_carded.iter().filter(|&&c| c).count() as u32,
        solver: scene.solver,
        eliminations: scene.eliminations,
        invariants: scene.invariants,
        stages,
        seconds: start.elapsed().as_secs_f64(),
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A layer the sweep treats as light (`below_gauge`) is one `run_case` answers without
    /// dynamics, and its W read off the tuft's `connected_at` is what the contact graph gives.
    #[test]
    fn below_gauge_layers_need_no_dynamics_and_their_shortcut_w_is_the_contact_graphs() {
        let mut cfg = CaseConfig::default();
        cfg.tuft.fibres = 40;
        let touching = FibreProps::of_case(&cfg).touching_mm(&cfg);
        let tuft = crate::tuft::for_case(&cfg, 0).expect("a tuft");
        assert_eq!(w_of(&tuft.fibres, tuft.radius, touching), (100.0, 0), "the contact graph");
        assert_eq!(as_generated(&tuft, touching), (100.0, 0), "the shortcut");
        // At another tolerance the graph is built (a tighter one may split the tuft).
        assert_eq!(as_generated(&tuft, 0.5 * touching), w_of(&tuft.fibres, tuft.radius, 0.5 * touching));
        let light: Vec<u32> = (1..=50).filter(|&k| below_gauge(&cfg, k)).collect();
        assert_eq!(light, (1..=light.len() as u32).collect::<Vec<_>>(), "the lowest layers");
        assert!((5..45).contains(&light.len()), "{} layers below 8 thou", light.len());
        for &k in &light {
            let r = run_case(&cfg, &tuft, k, false);
            assert_eq!((r.carded, r.reason, r.w_percent, r.substeps), (false, Reason::BelowGauge, 100.0, 0));
        }
        cfg.fidelity.reductions.skip_unreachable_layers = false;
        assert!((1..=50).all(|k| !below_gauge(&cfg, k)), "with the reduction off every layer runs");
    }

    /// A budget changes no result within it; once it has run out the case stops with the limit
    /// and where it was, and a tuft's generation stops likewise.
    #[test]
    fn a_case_within_its_budget_is_unchanged_and_one_past_it_stops() {
        let mut cfg = CaseConfig::default();
        cfg.tuft.fibres = 40;
        let tuft = crate::tuft::for_case(&cfg, 0).expect("a tuft");
        let timeless = |r: CaseResult| CaseResult { stages: StageTimes::default(), seconds: 0.0, ..r };
        let long = Budget::starting_now(Some(std::time::Duration::from_secs(3600)));
        let within = run_first_columns(&cfg, &tuft, 50, false, Some(2), long).expect("within an hour");
        let free = run_first_columns(&cfg, &tuft, 50, false, Some(2), Budget::UNLIMITED).expect("no budget");
        assert!(timeless(within) == timeless(free));
        let none = Budget::starting_now(Some(std::time::Duration::ZERO));
        let e = run_first_columns(&cfg, &tuft, 50, false, None, none).unwrap_err();
        assert_eq!((e.limit_s, e.tooth_step, e.steps), (0.0, 1, 0), "{e}");
        assert!(e.to_string().starts_with("exceeded its time limit of 0 s in tooth step 1 of "), "{e}");
        let e = crate::tuft::for_case_within(&cfg, 0, none).unwrap_err();
        assert!(!e.reason.is_input_fault() && e.to_string().contains("exceeded the time limit of 0 s"), "{e}");
    }

    /// The broad phase only saves work: without it, the first columns of a carded case take the
    /// same steps to the bit, frame by frame.
    #[test]
    fn the_broad_phase_changes_no_result() {
        let mut cfg = CaseConfig::default();
        cfg.tuft.fibres = 40;
        let tuft = crate::tuft::for_case(&cfg, 0).expect("a tuft");
        let with = run_first_columns(&cfg, &tuft, 50, true, Some(3), Budget::UNLIMITED).unwrap();
        cfg.fidelity.reductions.broad_phase = false;
        let t = TakerIn::new(&cfg.machine);
        assert!(!scene_params(&cfg, &t, &FibreProps::of_case(&cfg)).broad_phase, "the switch reaches the scene");
        let without = run_first_columns(&cfg, &tuft, 50, true, Some(3), Budget::UNLIMITED).unwrap();
        assert!(with.solver.solves > 0 && with.fibres_carded > 0, "{:?}", with.solver);
        let timeless = |r: &CaseResult| CaseResult { stages: StageTimes::default(), seconds: 0.0, ..r.clone() };
        assert!(timeless(&with) == timeless(&without), "{:?}\n{:?}", with.solver, without.solver);
    }
}
