//! The taker-in's teeth (docs/model.md §4) [P + R]: points in the x–y plane acting through the tuft's
//! whole thickness. Column j appears at x₀ at the start of tooth step j and moves +x at v_t;
//! tooth m of column j sits at y = y₀ + m p_y + (j mod 2) Δy, the teeth of a column covering
//! the tuft's y-extent plus one spacing. A segment is hooked when a tooth's path during a
//! sub-step comes within r_f + r_tip of the segment's x–y projection; the hooking point is the
//! closest material point.

use nalgebra::Vector3;

use crate::geometry::closest_points;

/// The teeth of one case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Teeth {
    /// Where each column appears, x₀, mm.
    pub x0: f64,
    /// Tooth speed v_t, mm/ms.
    pub speed: f64,
    /// Tooth step h, ms.
    pub step: f64,
    /// Columns n that act in the case.
    pub columns: u32,
    /// y of tooth 0 of even columns, mm.
    pub y0: f64,
    /// Spacing p_y within a column, mm.
    pub spacing: f64,
    /// Offset Δy of odd columns, mm.
    pub offset: f64,
    /// Teeth per column.
    pub per_column: u32,
    /// Capture distance r_f + r_tip, mm.
    pub capture: f64,
}

/// A tooth meeting a segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Column.
    pub column: u32,
    /// Tooth within the column.
    pub tooth: u32,
    /// Parameter of the closest point along the segment, 0..1.
    pub s: f64,
    /// The tooth's x–y position at that moment (z = 0), mm.
    pub tooth_at: Vector3<f64>,
    /// Distance in the x–y plane, mm.
    pub distance: f64,
}

impl Teeth {
    /// Teeth for a tuft spanning `y_range` in y.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        x0: f64,
        speed: f64,
        step: f64,
        columns: u32,
        y_range: (f64, f64),
        spacing: f64,
        offset: f64,
        capture: f64,
    ) -> Self {
        let y0 = y_range.0 - 0.5 * spacing;
        let per_column = ((y_range.1 - y_range.0 + spacing) / spacing).ceil() as u32 + 1;
        Self { x0, speed, step, columns, y0, spacing, offset, per_column, capture }
    }

    /// x of column j at time t, if it exists then.
    pub fn column_x(&self, j: u32, t: f64) -> Option<f64> {
        let born = f64::from(j) * self.step;
        (j < self.columns && t >= born - 1e-12 * self.step).then(|| self.x0 + self.speed * (t - born).max(0.0))
    }

    /// y of tooth m of column j.
    pub fn tooth_y(&self, j: u32, m: u32) -> f64 {
        self.y0 + f64::from(m) * self.spacing + if j % 2 == 1 { self.offset } else { 0.0 }
    }

    /// Every tooth at time t, as x–y points.
    pub fn positions(&self, t: f64) -> Vec<[f64; 2]> {
        (0..self.columns)
            .filter_map(|j| self.column_x(j, t).map(|x| (j, x)))
            .flat_map(|(j, x)| (0..self.per_column).map(move |m| [x, self.tooth_y(j, m)]))
            .collect()
    }

    /// The first tooth (in column, tooth order) whose path over [t0, t1] comes within the capture
    /// distance of segment a–b's x–y projection; the closest one of that column. The segment
    /// moves by `shift` over [t0, t1] (zero: it stands at its start pose, the paper's test): the
    /// tooth's path is taken relative to the segment, so a segment carried along with a tooth is
    /// not hooked by the distance the tooth covered in the step.
    pub fn hook(&self, a: Vector3<f64>, b: Vector3<f64>, shift: Vector3<f64>, t0: f64, t1: f64) -> Option<Contact> {
        let (pa, pb) = (Vector3::new(a.x, a.y, 0.0), Vector3::new(b.x, b.y, 0.0));
        let (sx, sy) = (shift.x.abs(), shift.y.abs());
        let (lo_x, hi_x) = (a.x.min(b.x) - self.capture - sx, a.x.max(b.x) + self.capture + sx);
        let (lo_y, hi_y) = (a.y.min(b.y) - self.capture - sy, a.y.max(b.y) + self.capture + sy);
        for j in 0..self.columns {
            let Some(x1) = self.column_x(j, t1) else { continue };
            let x0 = self.column_x(j, t0).unwrap_or(self.x0);
            if x1 < lo_x || x0 > hi_x {
                continue;
            }
            let mut best: Option<Contact> = None;
            for m in 0..self.per_column {
                let y = self.tooth_y(j, m);
                if y < lo_y || y > hi_y {
                    continue;
                }
                let end = Vector3::new(x1 - shift.x, y - shift.y, 0.0);
                let cp = closest_points(pa, pb, Vector3::new(x0, y, 0.0), end);
                if cp.distance <= self.capture && best.is_none_or(|c| cp.distance < c.distance) {
                    best = Some(Contact { column: j, tooth: m, s: cp.s, tooth_at: cp.point_b, distance: cp.distance });
                }
            }
            if best.is_some() {
                return best;
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn teeth() -> Teeth {
        Teeth::new(2.0, 5.0, 0.16, 4, (-1.0, 1.0), 1.0, 0.5, 0.026)
    }

    #[test]
    fn columns_appear_one_per_step_and_stagger() {
        let t = teeth();
        assert_eq!(t.column_x(1, 0.1), None);
        assert!((t.column_x(0, 0.1).unwrap_or(0.0) - 2.5).abs() < 1e-12);
        assert!((t.column_x(1, 0.16).unwrap_or(0.0) - 2.0).abs() < 1e-12);
        assert!((t.tooth_y(1, 0) - t.tooth_y(0, 0) - 0.5).abs() < 1e-15);
        // The teeth cover the y-extent plus a spacing.
        assert!(t.tooth_y(0, 0) <= -1.0 && t.tooth_y(0, t.per_column - 1) >= 1.0);
        assert_eq!(t.positions(0.2).len(), 2 * t.per_column as usize);
    }

    /// A segment across a tooth's path is hooked at the crossing; one beside it is not.
    #[test]
    fn hooking_uses_the_swept_path() {
        let t = teeth();
        let y = t.tooth_y(0, 1);
        // Across the path at x = 2.2, reached by column 0 between t = 0.02 and 0.06.
        let (a, b) = (Vector3::new(2.2, y - 0.3, 0.1), Vector3::new(2.2, y + 0.3, 0.1));
        let c = t.hook(a, b, Vector3::zeros(), 0.02, 0.06).expect("hooked");
        assert_eq!((c.column, c.tooth), (0, 1));
        assert!((c.s - 0.5).abs() < 1e-9 && c.distance < 1e-12);
        assert!(t.hook(a, b, Vector3::zeros(), 0.06, 0.1).is_none(), "the tooth has passed");
        // Parallel to the path, 0.03 mm beside it: outside the capture distance 0.026.
        let (a, b) = (Vector3::new(2.1, y + 0.03, 0.0), Vector3::new(2.3, y + 0.03, 0.0));
        assert!(t.hook(a, b, Vector3::zeros(), 0.0, 0.1).is_none());
    }

    /// The swept test takes the tooth's path relative to the moving segment: one carried along
    /// with the tooth is not hooked, one moving into the tooth is hooked before the tooth's own
    /// path reaches it, and the hooked point's offset from the tooth is the one at the crossing.
    #[test]
    fn a_moving_segment_is_hooked_by_the_relative_path() {
        let t = teeth();
        let y = t.tooth_y(0, 1);
        let (a, b) = (Vector3::new(2.2, y - 0.3, 0.1), Vector3::new(2.2, y + 0.3, 0.1));
        // Over [0.02, 0.06] column 0 goes from 2.1 to 2.3; a segment moving with it stays 0.1 ahead.
        assert!(t.hook(a, b, Vector3::zeros(), 0.02, 0.06).is_some());
        assert!(t.hook(a, b, Vector3::new(0.2, 0.0, 0.0), 0.02, 0.06).is_none());
        // Over [0, 0.02] the tooth goes from 2.0 to 2.1; a segment coming at it by 0.15 meets it.
        assert!(t.hook(a, b, Vector3::zeros(), 0.0, 0.02).is_none());
        let c = t.hook(a, b, Vector3::new(-0.15, 0.0, 0.0), 0.0, 0.02).expect("hooked");
        // They meet when 2.0 + 0.1 τ = 2.2 − 0.15 τ, τ = 0.8: the relative path's point is 2.2.
        assert!(c.distance < 1e-12 && (c.tooth_at.x - 2.2).abs() < 1e-12 && (c.s - 0.5).abs() < 1e-9);
        // Sideways motion too: a segment beside the path that moves onto it is hooked.
        let (a, b) = (Vector3::new(2.1, y + 0.06, 0.0), Vector3::new(2.3, y + 0.06, 0.0));
        assert!(t.hook(a, b, Vector3::zeros(), 0.0, 0.1).is_none());
        assert!(t.hook(a, b, Vector3::new(0.0, -0.06, 0.0), 0.0, 0.1).is_some());
    }
}
