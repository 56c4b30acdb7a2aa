//! What a simulation records besides its state: the solver's statistics, the invariants it
//! checked, and the time per stage.

use serde::{Deserialize, Serialize};

use crate::lcp::report::MethodUsed;
use crate::lcp::{SolveReport, Status};

/// The LCP solver over a case.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverStats {
    /// LCP solves (one per island per round).
    pub solves: u64,
    /// Islands whose LCP was skipped because z = 0 solves it (q ≥ 0).
    pub skipped_islands: u64,
    /// FB Newton iterations, summed.
    pub newton_iterations: u64,
    /// PGS sweeps, summed.
    pub pgs_sweeps: u64,
    /// Solves whose answer came from a fall-back (proximal Newton, PGS + polish, Lemke).
    pub fallbacks: u64,
    /// Solves that ended not converged or infeasible.
    pub not_converged: u64,
    /// Worst natural-map error of a returned answer.
    pub worst_error: f64,
    /// Largest LCP (unknowns).
    pub largest_lcp: u64,
    /// Contacts in the LCPs, summed over sub-steps.
    pub contacts: u64,
    /// Contact-set rounds beyond the first (pairs found to close only after a solve).
    pub extra_rounds: u64,
    /// Sub-steps that still had closing pairs outside the contact set after the last round.
    pub unresolved_substeps: u64,
}

impl SolverStats {
    /// Adds one solve.
    pub fn record(&mut self, r: &SolveReport) {
        self.solves += 1;
        self.largest_lcp = self.largest_lcp.max(r.n as u64);
        for s in &r.stages {
            match s.method {
                MethodUsed::Pgs => self.pgs_sweeps += s.iterations as u64,
                MethodUsed::FbNewton | MethodUsed::ProximalNewton => self.newton_iterations += s.iterations as u64,
                _ => {}
            }
        }
        if !matches!(r.method, MethodUsed::FbNewton | MethodUsed::Pgs) {
            self.fallbacks += 1;
        }
        if r.status != Status::Converged {
            self.not_converged += 1;
        }
        self.worst_error = self.worst_error.max(r.error);
    }
}

/// The physical invariants (docs/model.md §8), as worst values over a case.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Invariants {
    /// Largest joint separation of the state, as a fraction of the segment length (must stay
    /// < 1e-3).
    pub joint_separation: f64,
    /// Largest joint separation a step's integration left before the post-stabilisation closed
    /// it, as a fraction of the segment length (a measure of the step's accuracy).
    pub joint_drift: f64,
    /// Deepest contact overlap, as a fraction of the fibre diameter (must stay < 0.1).
    pub penetration: f64,
    /// Largest excess of the friction impulse over the cone, Σβ − μ p_n, relative to the largest
    /// normal impulse of its LCP (≈ the solver tolerance).
    pub cone_excess: f64,
    /// Largest distance of a gripped point from where the feed has carried it, at the end of a
    /// step, mm.
    pub grip_position_error: f64,
    /// Largest distance of a carded point from where its tooth has carried it, at the end of a
    /// step, mm.
    pub card_position_error: f64,
    /// True if any state value was not finite (the case is then failed).
    pub non_finite: bool,
}

impl Invariants {
    /// Which of issue 3's invariants the case broke: joints within 1e-3 l, no overlap of 0.1 d_f
    /// or deeper, friction in its cone to 1e-3, every value finite, a gripped point within 5 µm
    /// of the feed's path and a carded point within `tip_radius` (mm; the tooth's tip radius, the
    /// size of what holds it) of its tooth's.
    pub fn broken(&self, tip_radius: f64) -> Broken {
        let checks = [
            (Broken::JOINT, self.joint_separation >= 1e-3),
            (Broken::OVERLAP, self.penetration >= 0.1),
            (Broken::CONE, self.cone_excess >= 1e-3),
            (Broken::NON_FINITE, self.non_finite),
            (Broken::GRIP, self.grip_position_error >= 5e-3),
            (Broken::CARD, self.card_position_error >= tip_radius),
        ];
        checks.into_iter().filter(|c| c.1).fold(Broken::NONE, |b, c| b.with(c.0))
    }

    /// What `broken` names, one line each with its value, `; `-separated (empty for none): what
    /// `cases.csv` and the report show.
    pub fn describe(&self, broken: Broken) -> String {
        let lines = [
            (Broken::JOINT, format!("joint separation {:.2e} l", self.joint_separation)),
            (Broken::OVERLAP, format!("overlap {:.3} d_f", self.penetration)),
            (Broken::CONE, format!("cone excess {:.2e}", self.cone_excess)),
            (Broken::NON_FINITE, "a value is not finite".to_owned()),
            (Broken::GRIP, format!("gripped point {:.4} mm off", self.grip_position_error)),
            (Broken::CARD, format!("carded point {:.4} mm off", self.card_position_error)),
        ];
        lines.into_iter().filter(|l| broken.contains(l.0)).map(|l| l.1).collect::<Vec<_>>().join("; ")
    }
}

/// A set of the invariants of [`Invariants::broken`], one bit each.
#[repr(transparent)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Broken(u32);

impl Broken {
    /// None broke.
    pub const NONE: Broken = Broken(0);
    /// A joint separated by 1e-3 l or more.
    pub const JOINT: Broken = Broken(1);
    /// An overlap of 0.1 d_f or deeper.
    pub const OVERLAP: Broken = Broken(1 << 1);
    /// Friction outside its cone by 1e-3 or more.
    pub const CONE: Broken = Broken(1 << 2);
    /// A value was not finite.
    pub const NON_FINITE: Broken = Broken(1 << 3);
    /// A gripped point 5 µm or more off the feed's path.
    pub const GRIP: Broken = Broken(1 << 4);
    /// A carded point a tip radius or more off its tooth's path.
    pub const CARD: Broken = Broken(1 << 5);
    const NAMES: [(Broken, &'static str); 6] = [
        (Self::JOINT, "joint"),
        (Self::OVERLAP, "overlap"),
        (Self::CONE, "cone"),
        (Self::NON_FINITE, "non_finite"),
        (Self::GRIP, "grip"),
        (Self::CARD, "card"),
    ];

    /// True when nothing broke.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// True when every flag of `other` is set here.
    pub fn contains(self, other: Broken) -> bool {
        self.0 & other.0 == other.0
    }

    /// This set with `other`'s flags added.
    pub fn with(self, other: Broken) -> Broken {
        Broken(self.0 | other.0)
    }

    /// The flags' names (`joint`, `overlap`, `cone`, `non_finite`, `grip`, `card`), in that order.
    pub fn names(self) -> Vec<&'static str> {
        Self::NAMES.iter().filter(|(f, _)| self.contains(*f)).map(|(_, n)| *n).collect()
    }
}

/// Seconds spent in each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Roles and hooking.
    pub classify: f64,
    /// Eliminating joints and anchors per fibre.
    pub dynamics: f64,
    /// Broad and narrow phase.
    pub detect: f64,
    /// Building the LCPs.
    pub assemble: f64,
    /// Solving them.
    pub solve: f64,
    /// Velocities and positions.
    pub integrate: f64,
    /// The contact graph, union–find, W.
    pub evaluate: f64,
}

#[cfg(test)]
mod tests {
    use super::{Broken, Invariants};

    #[test]
    fn broken_invariants_are_flagged_named_and_described() {
        let ok = Invariants { penetration: 0.05, card_position_error: 0.01, ..Default::default() };
        assert!(ok.broken(0.02).is_empty() && ok.describe(ok.broken(0.02)).is_empty());
        let bad = Invariants { penetration: 0.2, non_finite: true, card_position_error: 0.03, ..ok };
        let b = bad.broken(0.02);
        assert_eq!(b, Broken::OVERLAP.with(Broken::NON_FINITE).with(Broken::CARD));
        assert_eq!(b.names(), ["overlap", "non_finite", "card"]);
        assert_eq!(bad.describe(b), "overlap 0.200 d_f; a value is not finite; carded point 0.0300 mm off");
        assert!(b.contains(Broken::CARD) && !b.contains(Broken::GRIP));
    }
}
