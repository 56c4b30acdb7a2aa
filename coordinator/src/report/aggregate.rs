//! Per-point aggregation of the cases: counts, the W summary over finished cases, and the
//! per-layer mean W curve. Every reduction runs over the cases in the order given (case-key
//! order), so the result does not depend on who ran which case when.

use std::collections::BTreeMap;

use shared::stats::Summary;

use super::{PointInfo, RunResults};

/// The mean W of one layer at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerMean {
    /// Layer index.
    pub layer: u32,
    /// Mean W over the layer's finished cases, %.
    pub mean_w: f64,
    /// Finished cases of the layer.
    pub n: usize,
}

/// One parameter point's results.
#[derive(Clone, Debug, PartialEq)]
pub struct PointSummary {
    /// The point.
    pub point: PointInfo,
    /// Cases of the point (finished and failed).
    pub cases: usize,
    /// Failed cases (excluded from the W statistics).
    pub failed: usize,
    /// Finished cases that needed dynamics.
    pub carded: usize,
    /// Finished cases that broke an invariant (counted in W, listed in the report).
    pub broken: usize,
    /// W over the finished cases, %.
    pub w: Summary,
    /// Tufts with a finished case.
    pub tufts: usize,
    /// The SE of mean W with each tuft a cluster (`shared::stats::cluster_se`; `None` below two
    /// tufts): a tuft's layers share its fibres, so `w.se`, which treats the cases as
    /// independent, can be too small.
    pub se_tufts: Option<f64>,
    /// Mean W per layer, ascending by layer (layers with no finished case are left out).
    pub layers: Vec<LayerMean>,
}

/// Aggregates `run.cases` per point, in the order of `run.points`. Fails when a case names a
/// point that does not exist.
pub fn summarise(run: &RunResults) -> anyhow::Result<Vec<PointSummary>> {
    struct Acc {
        cases: usize,
        failed: usize,
        carded: usize,
        broken: usize,
        w: Vec<f64>,
        tuft: Vec<u32>,
        layers: BTreeMap<u32, Vec<f64>>,
    }
    let mut acc: Vec<Acc> = run
        .points
        .iter()
        .map(|_| Acc {
            cases: 0,
            failed: 0,
            carded: 0,
            broken: 0,
            w: Vec::new(),
            tuft: Vec::new(),
            layers: BTreeMap::new(),
        })
        .collect();
    for case in &run.cases {
        let Some(a) = acc.get_mut(case.point as usize) else {
            anyhow::bail!(
                "case {} names point {}, but the sweep has {} points",
                case.key(),
                case.point,
                run.points.len()
            );
        };
        a.cases += 1;
        let s = &case.summary;
        if !s.is_done() {
            a.failed += 1;
            continue;
        }
        a.carded += usize::from(s.carded);
        a.broken += usize::from(s.is_broken());
        a.w.push(s.w_percent);
        a.tuft.push(case.tuft);
        a.layers.entry(case.layer).or_default().push(s.w_percent);
    }
    Ok(run
        .points
        .iter()
        .zip(acc)
        .map(|(point, a)| PointSummary {
            point: point.clone(),
            cases: a.cases,
            failed: a.failed,
            carded: a.carded,
            broken: a.broken,
            w: Summary::of(&a.w),
            tufts: shared::stats::cluster_count(&a.tuft),
            se_tufts: shared::stats::cluster_se(&a.w, &a.tuft).map(|c| c.1),
            layers: a
                .layers
                .iter()
                .filter_map(|(&layer, w)| Summary::of(w).mean.map(|mean_w| LayerMean { layer, mean_w, n: w.len() }))
                .collect(),
        })
        .collect())
}
