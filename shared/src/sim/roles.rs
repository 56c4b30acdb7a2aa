//! What acts on each fibre (docs/model.md §6): gripped, carded, both (the CF ≥ EG rule), free — and,
//! our addition, held.
//!
//! - **Held** [R]: a fibre wholly behind the gripping line (every point at x < 0) is under the
//!   feed roller; it moves with the feed as a rigid body and is kinematic in the contact problem
//!   (docs/model.md §2 leaves fibres behind the nip unspecified; they cannot move relative to the lap).
//! - **Gripped** [P]: the fibre crosses x = 0. The grip point G is the material point where the
//!   chain first crosses x = 0 (in chain order) when the fibre is first gripped; it then moves
//!   with the feed, (v_f,eff, 0, 0), its y and z kept (eq. 5 [R]). The grip ends once the fibre
//!   no longer crosses x = 0.
//! - **Carded** [P]: hooked by a tooth, not gripped; the hooking point C follows the tooth
//!   (eq. 7 [R]). A carded fibre stays carded.
//! - **Both** [P]: with E the end on G's side and F the end on C's side (arc lengths along the
//!   chain [R]), the fibre is carded if CF ≥ EG, else it stays gripped and the tooth does not
//!   hook it ([`card_wins`]).
//! - **Withdrawn** [R, docs/model.md §8's reduction]: a carded fibre that has moved clear ahead
//!   (in x) of every fibre still in the scene touches nothing and cannot be caught up with (the
//!   teeth all move at v_t); it then moves rigidly with its tooth and is kinematic, so its own
//!   whipping no longer sets the scene's step.

use nalgebra::Vector3;

/// A grip: a material point held by the feed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grip {
    /// Segment index.
    pub segment: usize,
    /// Position along the segment's axis from its centre, mm.
    pub along: f64,
    /// Where G was when gripped, mm.
    pub origin: Vector3<f64>,
    /// When, ms.
    pub since: f64,
}

impl Grip {
    /// Where G must be at time `t` with feed speed `v_feed`.
    pub fn target(&self, t: f64, v_feed: f64) -> Vector3<f64> {
        self.origin + Vector3::new(v_feed * (t - self.since), 0.0, 0.0)
    }
}

/// A hook: a material point carried by a tooth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hook {
    /// Segment index.
    pub segment: usize,
    /// Position along the segment's axis from its centre, mm.
    pub along: f64,
    /// Tooth column.
    pub column: u32,
    /// Tooth index within the column.
    pub tooth: u32,
    /// C minus the tooth's x–y position when hooked (z: C's height), mm.
    pub offset: Vector3<f64>,
}

/// A fibre's role in a sub-step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Role {
    /// Wholly behind the gripping line: moves with the feed, kinematic.
    Held,
    /// Crosses the gripping line.
    Gripped(Grip),
    /// Hooked by a tooth.
    Carded(Hook),
    /// Neither: only contacts act.
    Free,
    /// Carded and clear of the rest: moves rigidly with its tooth, kinematic.
    Withdrawn(Hook),
}

impl Role {
    /// A short name (for reports and snapshots).
    pub fn name(&self) -> &'static str {
        match self {
            Role::Held => "held",
            Role::Gripped(_) => "gripped",
            Role::Carded(_) => "carded",
            Role::Free => "free",
            Role::Withdrawn(_) => "withdrawn",
        }
    }

    /// Kinematic in the contact problem (held or withdrawn): its velocity is prescribed.
    pub fn kinematic(&self) -> bool {
        matches!(self, Role::Held | Role::Withdrawn(_))
    }
}

/// Arc length from the chain's first end of the point `along` on segment `segment`, mm.
pub fn arc_length(segment: usize, along: f64, l: f64) -> f64 {
    segment as f64 * l + along + 0.5 * l
}

/// The CF ≥ EG rule for a fibre gripped at arc length `s_grip` and hooked at `s_card` (both from
/// the chain's first end) of a chain of total length `length`: true when the card wins.
pub fn card_wins(s_grip: f64, s_card: f64, length: f64) -> bool {
    let (eg, cf) = if s_grip <= s_card { (s_grip, length - s_card) } else { (length - s_grip, s_card) };
    cf >= eg
}

/// Where the chain (joint points) first crosses the plane x = 0: (segment, along), or `None`.
pub fn first_crossing(points: &[Vector3<f64>], l: f64) -> Option<(usize, f64)> {
    points.windows(2).enumerate().find_map(|(k, w)| {
        let (a, b) = (w[0].x, w[1].x);
        ((a < 0.0) != (b < 0.0)).then(|| {
            let t = (a / (a - b)).clamp(0.0, 1.0);
            (k, (t - 0.5) * l)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/model.md §6: the card wins when the part beyond the tooth is at least the part held behind
    /// the grip, whichever end the grip is nearer.
    #[test]
    fn cf_ge_eg_rule() {
        // G at 0.5 from the first end (EG = 0.5); C at 2.0 (CF = 1.0): carded.
        assert!(card_wins(0.5, 2.0, 3.0));
        // G at 1.5 (EG = 1.5); C at 2.0 (CF = 1.0): stays gripped.
        assert!(!card_wins(1.5, 2.0, 3.0));
        // The boundary CF = EG is carded.
        assert!(card_wins(1.0, 2.0, 3.0));
        // Mirrored: G near the last end.
        assert!(card_wins(2.5, 1.0, 3.0));
        assert!(!card_wins(1.5, 1.0, 3.0));
    }

    #[test]
    fn crossing_point() {
        let pts = [Vector3::new(-0.5, 0.0, 0.0), Vector3::new(0.5, 0.0, 0.0), Vector3::new(1.5, 0.0, 0.0)];
        assert_eq!(first_crossing(&pts, 1.0), Some((0, 0.0)));
        let ahead = [Vector3::new(0.5, 0.0, 0.0), Vector3::new(1.5, 0.0, 0.0)];
        assert_eq!(first_crossing(&ahead, 1.0), None);
        assert!((arc_length(1, 0.25, 1.0) - 1.75).abs() < 1e-15);
    }
}
