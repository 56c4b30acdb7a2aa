//! The plan of a sweep: its distinct parameter points, its series, and every case with its key.

use std::collections::HashMap;

use super::key::{CaseKey, Hasher};
use super::spec::{SweepSpec, GRID};
use super::SweepError;
use crate::config::{CaseConfig, Point};
use crate::sim::MODEL_VERSION;
use crate::tuft::tuft_seed;

/// A distinct parameter point of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PointPlan {
    /// The point.
    pub at: Point,
    /// The series it belongs to, in the sweep file's order ([`GRID`] for the grid's points).
    pub series: Vec<String>,
    /// Its resolved configuration: the sweep's, with this speed and gauge.
    pub config: CaseConfig,
}

/// What a series varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Varies {
    /// The speed (the gauge is fixed).
    Speed,
    /// The gauge (the speed is fixed).
    Gauge,
    /// Both (a grid with several speeds and several gauges).
    Both,
    /// Neither: one point.
    Neither,
}

impl Varies {
    fn of(speeds: usize, gauges: usize) -> Self {
        match (speeds > 1, gauges > 1) {
            (true, true) => Self::Both,
            (true, false) => Self::Speed,
            (false, true) => Self::Gauge,
            (false, false) => Self::Neither,
        }
    }
}

/// A series of the plan (the grid is one, named [`GRID`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesPlan {
    /// Its name.
    pub name: String,
    /// What it varies.
    pub varies: Varies,
    /// Its points (indices into [`SweepPlan::points`]), by speed then gauge.
    pub points: Vec<u32>,
}

/// One case: a layer of a tuft at a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CasePlan {
    /// Its key.
    pub key: CaseKey,
    /// Its point (index into [`SweepPlan::points`]).
    pub point: u32,
    /// The tuft, 0-based.
    pub tuft: u32,
    /// The layer, 1-based (1 = next to the feed plate).
    pub layer: u32,
    /// The tuft's seed, `tuft::tuft_seed(config.tuft.seed, tuft)`.
    pub seed: u64,
}

/// A sweep resolved into points and cases.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPlan {
    /// The sweep it was made from.
    pub spec: SweepSpec,
    /// The distinct points, by speed then gauge.
    pub points: Vec<PointPlan>,
    /// The series in the sweep file's order, then the grid.
    pub series: Vec<SeriesPlan>,
    /// Every case, by key (the aggregation order).
    pub cases: Vec<CasePlan>,
    /// Tufts per point in this plan (after `--tufts`).
    pub tufts: u32,
    /// Layers per tuft in this plan (after `--layers`).
    pub layers: u32,
}

/// The column names of [`SweepPlan::dry_run`]'s lines.
pub const DRY_RUN_HEADER: &str = "key point speed_rpm gauge_thou tuft layer";

fn shrink(asked: Option<u32>, max: u32, flag: &'static str, field: &'static str) -> Result<u32, SweepError> {
    match asked {
        None => Ok(max),
        Some(n) if (1..=max).contains(&n) => Ok(n),
        Some(found) => Err(SweepError::Shrink { flag, field, max, found }),
    }
}

impl SweepSpec {
    /// Resolves the sweep into its distinct points (repeats across series run once, exact f64
    /// equality) and its cases, sorted by key.
    ///
    /// `tufts` and `layers` shrink the sweep for a quick look: `Some(n)` takes tufts `0..n`
    /// (`n` ≤ `config.tuft.tufts`) and layers `1..=n` (`n` ≤ `config.machine.layers`), as
    /// `tuftsweep trends --layers` does — the lowest layers, next to the feed plate; the layer
    /// rule still divides the lap into `config.machine.layers` layers, so a case's key and
    /// result do not depend on the shrink. `None` takes all of them.
    pub fn plan(&self, tufts: Option<u32>, layers: Option<u32>) -> Result<SweepPlan, SweepError> {
        // Already done by `from_toml_str`; again for a sweep built in code.
        self.validate(std::path::Path::new("(sweep)"))?;
        let tufts = shrink(tufts, self.config.tuft.tufts, "--tufts", "tuft.tufts")?;
        let layers = shrink(layers, self.config.machine.layers, "--layers", "machine.layers")?;

        let file = std::path::Path::new("(sweep)");
        let mut points: Vec<PointPlan> = Vec::new();
        // Exact equality: speeds and gauges are finite and > 0 (validated), so equal bits.
        let mut index: HashMap<(u64, u64), usize> = HashMap::new();
        for (at, name) in self.named_points() {
            let i = match index.entry((at.speed_rpm.to_bits(), at.gauge_thou.to_bits())) {
                std::collections::hash_map::Entry::Occupied(e) => *e.get(),
                std::collections::hash_map::Entry::Vacant(e) => {
                    points.push(PointPlan { at, series: Vec::new(), config: self.point_config(at, file)? });
                    *e.insert(points.len() - 1)
                }
            };
            if !points[i].series.iter().any(|s| s == name) {
                points[i].series.push(name.to_string());
            }
        }
        points.sort_by(|a, b| {
            a.at.speed_rpm.total_cmp(&b.at.speed_rpm).then(a.at.gauge_thou.total_cmp(&b.at.gauge_thou))
        });

        let members = |name: &str| -> Vec<u32> {
            (0..points.len() as u32).filter(|&i| points[i as usize].series.iter().any(|s| s == name)).collect()
        };
        let mut series: Vec<SeriesPlan> = self
            .series
            .iter()
            .map(|s| SeriesPlan {
                name: s.name.clone(),
                varies: Varies::of(s.speed_rpm.len(), s.gauge_thou.len()),
                points: members(&s.name),
            })
            .collect();
        if let Some(g) = &self.grid {
            let varies = Varies::of(g.speed_rpm.len(), g.gauge_thou.len());
            series.push(SeriesPlan { name: GRID.to_string(), varies, points: members(GRID) });
        }

        let seeds: Vec<u64> = (0..tufts).map(|t| tuft_seed(self.config.tuft.seed, t)).collect();
        let mut cases = Vec::with_capacity(points.len() * (tufts * layers) as usize);
        for (p, point) in points.iter().enumerate() {
            let h = CaseKey::point_hasher(MODEL_VERSION, &point.config);
            for (tuft, &seed) in (0..).zip(&seeds) {
                for layer in 1..=layers {
                    let key = CaseKey::of_point(&h, seed, layer);
                    cases.push(CasePlan { key, point: p as u32, tuft, layer, seed });
                }
            }
        }
        cases.sort_by_key(|c| c.key);
        if let Some(w) = cases.windows(2).find(|w| w[0].key == w[1].key) {
            let name = |c: &CasePlan| format!("(point {}, tuft {}, layer {})", c.point, c.tuft, c.layer);
            return Err(SweepError::KeyCollision {
                key: w[0].key.to_string(),
                first: name(&w[0]),
                second: name(&w[1]),
            });
        }
        Ok(SweepPlan { spec: self.clone(), points, series, cases, tufts, layers })
    }
}

impl SweepPlan {
    /// A hash of the whole resolved sweep: the model version, the configuration (the
    /// `[config]` with defaults filled in, `tuft.tufts` and `machine.layers` included) and every
    /// point with its series. Not the `--tufts`/`--layers` shrink: a run folder can be resumed
    /// with another shrink, since keys identify cases. Neither the file's formatting nor its
    /// comments nor the order of values in a list enter it.
    pub fn config_hash(&self) -> u64 {
        let mut h = Hasher::new("tuftsweep sweep");
        h.write_u32(MODEL_VERSION);
        h.write_config(&self.spec.config);
        h.write_u64(self.points.len() as u64);
        for p in &self.points {
            h.write_f64(p.at.speed_rpm);
            h.write_f64(p.at.gauge_thou);
            h.write_u64(p.series.len() as u64);
            p.series.iter().for_each(|s| h.write_str(s));
        }
        h.finish()
    }

    /// The point of a case.
    pub fn point(&self, case: &CasePlan) -> &PointPlan {
        &self.points[case.point as usize]
    }

    /// One line per case, in key order: `key point speed_rpm gauge_thou tuft layer`
    /// ([`DRY_RUN_HEADER`]), space-separated.
    pub fn dry_run(&self) -> impl Iterator<Item = String> + '_ {
        self.cases.iter().map(|c| {
            let p = self.point(c);
            format!("{} {} {} {} {} {}", c.key, c.point, p.at.speed_rpm, p.at.gauge_thou, c.tuft, c.layer)
        })
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;
    use std::path::Path;

    use super::*;

    fn parse(text: &str) -> SweepSpec {
        SweepSpec::from_toml_str(text, Path::new("t.toml")).unwrap()
    }

    #[test]
    fn the_default_sweep_has_nine_points_and_all_its_cases() {
        let plan = SweepSpec::default_sweep().plan(None, None).unwrap();
        let at: Vec<(f64, f64)> = plan.points.iter().map(|p| (p.at.speed_rpm, p.at.gauge_thou)).collect();
        assert_eq!(
            at,
            [
                (500., 8.),
                (600., 8.),
                (700., 8.),
                (700., 10.),
                (700., 12.),
                (700., 14.),
                (700., 16.),
                (800., 8.),
                (900., 8.)
            ]
        );
        assert_eq!(plan.points[2].series, ["speed", "gauge"]);
        assert_eq!(plan.points[3].series, ["gauge"]);
        assert_eq!(plan.points[0].series, ["speed"]);
        assert_eq!(plan.points[3].config.machine.gauge_thou, 10.0);
        assert_eq!(plan.points[3].config.machine.taker_in_speed_rpm, 700.0);
        assert_eq!((plan.tufts, plan.layers, plan.cases.len()), (10, 50, 9 * 10 * 50));
        assert_eq!(
            plan.series[0],
            SeriesPlan { name: "speed".into(), varies: Varies::Speed, points: vec![0, 1, 2, 7, 8] }
        );
        assert_eq!(
            plan.series[1],
            SeriesPlan { name: "gauge".into(), varies: Varies::Gauge, points: vec![2, 3, 4, 5, 6] }
        );
        let keys: BTreeSet<CaseKey> = plan.cases.iter().map(|c| c.key).collect();
        assert_eq!(keys.len(), plan.cases.len(), "keys are distinct");
        assert!(plan.cases.windows(2).all(|w| w[0].key < w[1].key), "sorted by key");
        let triples: BTreeSet<(u32, u32, u32)> = plan.cases.iter().map(|c| (c.point, c.tuft, c.layer)).collect();
        assert_eq!(triples.len(), plan.cases.len());
        assert!(plan.cases.iter().all(|c| c.tuft < 10 && (1..=50).contains(&c.layer)));
        assert!(plan.cases.iter().all(|c| c.seed == tuft_seed(1, c.tuft)));
    }

    #[test]
    fn a_shrink_takes_the_first_tufts_and_lowest_layers_with_the_same_keys() {
        let spec = SweepSpec::default_sweep();
        let full = spec.plan(None, None).unwrap();
        let small = spec.plan(Some(2), Some(3)).unwrap();
        assert_eq!((small.tufts, small.layers, small.cases.len()), (2, 3, 9 * 2 * 3));
        assert!(small.cases.iter().all(|c| c.tuft < 2 && (1..=3).contains(&c.layer)));
        assert!(small.cases.iter().all(|c| full.cases.contains(c)), "a case's key does not depend on the shrink");
        assert_eq!(small.config_hash(), full.config_hash());
        for (t, l) in [(Some(0), None), (Some(11), None), (None, Some(0)), (None, Some(51))] {
            let e = spec.plan(t, l).unwrap_err().to_string();
            assert!(
                e.starts_with(if t.is_some() { "--tufts must be 1..=10" } else { "--layers must be 1..=50" }),
                "{e}"
            );
        }
    }

    #[test]
    fn a_grid_with_series_shares_its_points() {
        let plan = parse(
            "[[series]]\nname = \"s\"\nspeed_rpm = [900, 500]\ngauge_thou = [8]\n[grid]\nspeed_rpm = [500, 900]\ngauge_thou = [8, 16]\n[config.tuft]\ntufts = 2\n[config.machine]\nlayers = 4\n",
        )
        .plan(None, None)
        .unwrap();
        assert_eq!(plan.points.len(), 4);
        assert_eq!(plan.points[0].series, ["s", "grid"]);
        assert_eq!(plan.points[1].series, ["grid"]);
        assert_eq!(plan.series[0].points, [0, 2]);
        assert_eq!(plan.series[1], SeriesPlan { name: "grid".into(), varies: Varies::Both, points: vec![0, 1, 2, 3] });
        assert_eq!(plan.cases.len(), 4 * 2 * 4);
    }

    #[test]
    fn the_config_hash_follows_the_resolved_sweep_not_the_text() {
        let base =
            parse("[[series]]\nname = \"s\"\nspeed_rpm = [500, 900]\ngauge_thou = [8]\n").plan(None, None).unwrap();
        let same = parse("# a comment\n[[series]]\nname = \"s\"\ngauge_thou = [8.0]\nspeed_rpm = [900, 500.0]\n[config.fidelity]\nsubsteps = 8\n")
            .plan(None, None)
            .unwrap();
        assert_eq!(same.config_hash(), base.config_hash());
        let others = [
            "[[series]]\nname = \"t\"\nspeed_rpm = [500, 900]\ngauge_thou = [8]\n",
            "[[series]]\nname = \"s\"\nspeed_rpm = [500, 901]\ngauge_thou = [8]\n",
            "[[series]]\nname = \"s\"\nspeed_rpm = [500, 900]\ngauge_thou = [8]\n[config.fidelity]\nsubsteps = 4\n",
            "[[series]]\nname = \"s\"\nspeed_rpm = [500, 900]\ngauge_thou = [8]\n[config.tuft]\ntufts = 4\n",
            "[grid]\nspeed_rpm = [500, 900]\ngauge_thou = [8]\n",
        ];
        for text in others {
            assert_ne!(parse(text).plan(None, None).unwrap().config_hash(), base.config_hash(), "{text}");
        }
    }

    #[test]
    fn dry_run_lists_every_case_in_key_order() {
        let plan = SweepSpec::default_sweep().plan(Some(1), Some(2)).unwrap();
        let lines: Vec<String> = plan.dry_run().collect();
        assert_eq!(lines.len(), 18);
        let c = plan.cases[0];
        let p = plan.point(&c);
        assert_eq!(lines[0], format!("{} {} {} {} 0 {}", c.key, c.point, p.at.speed_rpm, p.at.gauge_thou, c.layer));
        assert!(lines.iter().all(|l| l.split(' ').count() == DRY_RUN_HEADER.split(' ').count()));
        assert!(lines.iter().any(|l| l.ends_with(" 700 16 0 2")), "{lines:?}");
    }
}
