//! The classify stage: each fibre's role at the start of a step (held, gripped, free, carded by a
//! tooth whose path crosses it, or withdrawn), and the anchor that a grip or a card puts on it.
//! Hooking tests a tooth's path over the step against the segment at its start pose, or (swept)
//! against the segment moving with its velocity then (`fidelity.hooking`).

use nalgebra::Vector3;

use super::Scene;
use crate::config::Hooking;
use crate::sim::chain::{joint_points, Anchor};
use crate::sim::projection::Looked;
use crate::sim::roles::{arc_length, card_wins, first_crossing, Grip, Hook, Role};

/// A grip closes its error at up to this many tooth speeds, a card at one [R]: at one, carded
/// neighbours swinging about a gripped fibre dragged its compliant grip faster than it closed, and
/// the error grew step after step (12.3 µm at 600 rpm, 8 thou, tuft 6, layer 46; 5 µm allowed).
/// Still a limit, so that an error is not closed at error / h in a finely split step.
const GRIP_CORRECTION_SPEEDS: f64 = 4.0;

impl Scene {
    /// Roles at the start of the sub-step, then hooking by the teeth's paths over it.
    pub(super) fn classify(&mut self) {
        let (t0, t1, l) = (self.time, self.time + self.h, self.params.inertia.length);
        if self.params.drop_withdrawn_fibres {
            self.withdraw();
        }
        for f in 0..self.fibres.len() {
            if matches!(self.roles[f], Role::Carded(_) | Role::Withdrawn(_)) {
                continue;
            }
            let points = joint_points(&self.fibres[f], l);
            let max_x = points.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
            self.roles[f] = if max_x < 0.0 {
                Role::Held
            } else if let Some((segment, along)) = first_crossing(&points, l) {
                match self.roles[f] {
                    Role::Gripped(g) => Role::Gripped(g),
                    _ => {
                        let s = &self.fibres[f][segment];
                        Role::Gripped(Grip { segment, along, origin: s.centre + along * s.axis, since: t0 })
                    }
                }
            } else {
                Role::Free
            };
            if matches!(self.roles[f], Role::Held) {
                continue;
            }
            let hook = self.fibres[f].iter().enumerate().find_map(|(k, s)| {
                let (a, b) = s.ends(l);
                let shift = match self.params.hooking {
                    Hooking::Start => Vector3::zeros(),
                    Hooking::Swept => s.v * (t1 - t0),
                };
                self.teeth.hook(a, b, shift, t0, t1).map(|c| (k, c))
            });
            let Some((segment, c)) = hook else { continue };
            let along = (c.s - 0.5) * l;
            if let Role::Gripped(g) = self.roles[f] {
                let total = l * self.fibres[f].len() as f64;
                if !card_wins(arc_length(g.segment, g.along, l), arc_length(segment, along, l), total) {
                    continue;
                }
            }
            let s = &self.fibres[f][segment];
            let p = s.centre + along * s.axis;
            let offset = Vector3::new(p.x - c.tooth_at.x, p.y - c.tooth_at.y, p.z);
            self.roles[f] = Role::Carded(Hook { segment, along, column: c.column, tooth: c.tooth, offset });
            self.ever_carded[f] = true;
        }
    }

    /// A carded fibre that the last step found near nothing and whose every point is ahead in x
    /// of every fibre not carded (by more than the step's margin and a diameter) becomes
    /// [`Role::Withdrawn`]; a withdrawn fibre the last step found near a fibre that is not
    /// kinematic is carded again, so two fibres never meet as kinematic and dynamic by accident
    /// of this reduction alone.
    fn withdraw(&mut self) {
        let l = self.params.inertia.length;
        let mut near = vec![false; self.fibres.len()];
        for Looked { key: k, .. } in &self.pairs {
            let (a, b) = (k[0], k[2]);
            near[a] |= !self.roles[b].kinematic() || matches!(self.roles[b], Role::Withdrawn(_));
            near[b] |= !self.roles[a].kinematic() || matches!(self.roles[a], Role::Withdrawn(_));
        }
        let front = self
            .fibres
            .iter()
            .zip(&self.roles)
            .filter(|(_, r)| !matches!(r, Role::Carded(_) | Role::Withdrawn(_)))
            .flat_map(|(c, _)| joint_points(c, l))
            .map(|p| p.x)
            .fold(f64::NEG_INFINITY, f64::max);
        let clearance = self.margin.max(self.params.margin) + 2.0 * self.params.radius;
        for ((role, chain), &near) in self.roles.iter_mut().zip(&self.fibres).zip(&near) {
            *role = match *role {
                Role::Carded(h) if !near => {
                    let back = joint_points(chain, l).iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
                    if back > front + clearance {
                        Role::Withdrawn(h)
                    } else {
                        Role::Carded(h)
                    }
                }
                Role::Withdrawn(h) if near => Role::Carded(h),
                r => r,
            };
        }
    }

    /// Where a hooked point must be at time t.
    fn card_target(&self, h: &Hook, t: f64) -> Vector3<f64> {
        let x = self.teeth.column_x(h.column, t).unwrap_or(self.teeth.x0);
        Vector3::new(x + h.offset.x, self.teeth.tooth_y(h.column, h.tooth) + h.offset.y, h.offset.z)
    }

    /// The anchor of fibre f, if any, with its target at time t.
    pub(super) fn anchor(&self, f: usize, t: f64) -> Option<Anchor> {
        match self.roles[f] {
            Role::Gripped(g) => Some(Anchor {
                segment: g.segment,
                along: g.along,
                target: g.target(t, self.params.scaled_feed_speed),
                velocity: Vector3::new(self.params.scaled_feed_speed, 0.0, 0.0),
                max_correction: GRIP_CORRECTION_SPEEDS * self.teeth.speed,
            }),
            Role::Carded(h) => Some(Anchor {
                segment: h.segment,
                along: h.along,
                target: self.card_target(&h, t),
                velocity: Vector3::new(self.teeth.speed, 0.0, 0.0),
                max_correction: self.teeth.speed,
            }),
            Role::Held | Role::Free | Role::Withdrawn(_) => None,
        }
    }
}
