//! Pictures of a simulated tuft, drawn as the paper's figures are: one SVG file holding a grid of
//! frames (one frame per tooth step), all at one data→pixel scale so that the motion between
//! frames can be seen.
//!
//! The input is plain data in model units (mm), already projected on the x–y plane; this module
//! only draws. The SVG is composed with the `svg` crate (no string-built markup). Non-finite
//! coordinates are dropped, with a `tracing` warning, so the output never holds `NaN` or `inf`.

use std::path::Path;

use anyhow::Context;
use svg::node::element::{Circle, Group, Line, Polyline, Rectangle, Text, Title};
use svg::Document;

/// What a fibre is doing in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Neither gripped nor touched by a tooth.
    Free,
    /// Held at the gripping line.
    Gripped,
    /// Caught by a tooth and being carded.
    Carded,
    /// Pulled out of the tuft.
    Withdrawn,
}

impl Role {
    /// Every role, in the legend's order.
    pub const ALL: [Role; 4] = [Role::Free, Role::Gripped, Role::Carded, Role::Withdrawn];

    /// The stroke colour of a fibre in this role.
    pub fn colour(self) -> &'static str {
        match self {
            Role::Free => "#4d4d4d",
            Role::Gripped => "#1f5fbf",
            Role::Carded => "#d62728",
            Role::Withdrawn => "#ff8c00",
        }
    }

    /// The legend's word for this role (also the fibre's CSS class).
    pub fn name(self) -> &'static str {
        match self {
            Role::Free => "free",
            Role::Gripped => "gripped",
            Role::Carded => "carded",
            Role::Withdrawn => "withdrawn",
        }
    }
}

/// One fibre in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FibreLine {
    /// The fibre's joint points projected on the x–y plane, in mm, in order along the fibre.
    pub points: Vec<[f64; 2]>,
    /// What the fibre is doing in this frame.
    pub role: Role,
}

/// One tooth step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// Drawn in the panel's top-left corner (e.g. "step 3").
    pub label: String,
    /// The fibres, each drawn as a polyline.
    pub fibres: Vec<FibreLine>,
    /// The tooth tips in the x–y plane, in mm, each drawn as a dot.
    pub teeth: Vec<[f64; 2]>,
}

/// A strip of frames to draw into one SVG file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    /// Drawn at the top of the picture.
    pub title: String,
    /// The frames, drawn left to right, then top to bottom.
    pub frames: Vec<Frame>,
    /// The withdrawn fraction W in percent, drawn in the last frame's top-right corner.
    pub w_percent: Option<f64>,
    /// The x of the gripping line in mm, drawn dashed in every frame.
    pub gripping_line_x: f64,
}

/// Draws `s` into an SVG file at `path`.
///
/// The document is written atomically (`shared::files::write_atomic`): a failed write leaves no
/// partial file and an existing file is replaced only by a complete one. Errors name the path.
pub fn write_svg(path: &Path, s: &Snapshot) -> anyhow::Result<()> {
    let text = render(s).to_string();
    shared::files::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing the snapshot SVG {}", path.display()))
}

// Layout, in pixels.
/// The larger side of a panel's data area.
const PANEL_MAX: f64 = 320.0;
/// The smallest side of a panel's data area (room for the labels when the tuft is flat).
const PANEL_MIN: f64 = 60.0;
/// Padding inside a panel's border.
const PAD: f64 = 6.0;
/// Height of the row holding a panel's label, above its data area.
const LABEL_H: f64 = 14.0;
/// Gap between panels.
const GAP: f64 = 10.0;
/// Margin around the whole picture.
const MARGIN: f64 = 12.0;
/// Height of the title row.
const TITLE_H: f64 = 26.0;
/// Height of the legend row and of the scale-bar row.
const ROW_H: f64 = 20.0;
/// Frames per row of the grid.
const MAX_COLS: usize = 4;
/// Fibre stroke width.
const FIBRE_W: f64 = 0.8;
/// Tooth dot radius.
const TOOTH_R: f64 = 1.8;
/// Rough width of one character of the 10–11 px sans-serif labels, for sizing the picture.
const CHAR_W: f64 = 6.5;
const FONT: &str = "sans-serif";
const TOOTH_COLOUR: &str = "#111111";
const GRIP_COLOUR: &str = "#7f7f7f";

/// The data window, in mm, shared by all frames.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bounds {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Bounds {
    /// The window shown when there is nothing to show.
    const EMPTY: Bounds = Bounds { x0: -1.0, x1: 1.0, y0: -1.0, y1: 1.0 };

    /// All frames' finite fibre points and teeth, and the gripping line's x, with a margin of 5 %
    /// of the larger span (0.5 mm if everything is one point).
    fn of(s: &Snapshot) -> Bounds {
        let mut b: Option<Bounds> = None;
        let mut grow = |x: f64, y: f64| {
            b = Some(match b {
                None => Bounds { x0: x, x1: x, y0: y, y1: y },
                Some(b) => Bounds { x0: b.x0.min(x), x1: b.x1.max(x), y0: b.y0.min(y), y1: b.y1.max(y) },
            });
        };
        for frame in &s.frames {
            let points = frame.fibres.iter().flat_map(|f| f.points.iter()).chain(frame.teeth.iter());
            for &[x, y] in points.filter(|p| is_finite(p)) {
                grow(x, y);
            }
        }
        let Some(mut b) = b else { return Bounds::EMPTY };
        if s.gripping_line_x.is_finite() {
            b.x0 = b.x0.min(s.gripping_line_x);
            b.x1 = b.x1.max(s.gripping_line_x);
        }
        let span = (b.x1 - b.x0).max(b.y1 - b.y0);
        let m = if span > 0.0 { 0.05 * span } else { 0.5 };
        let b = Bounds { x0: b.x0 - m, x1: b.x1 + m, y0: b.y0 - m, y1: b.y1 + m };
        // Spans that overflow, or vanish next to huge coordinates, would give no finite scale.
        let (sx, sy) = (b.x1 - b.x0, b.y1 - b.y0);
        if sx.is_finite() && sy.is_finite() && sx > 0.0 && sy > 0.0 {
            b
        } else {
            Bounds::EMPTY
        }
    }
}

fn is_finite(p: &[f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// Rounds a pixel coordinate to 0.01 px, to keep the file small.
fn r(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// The common data→pixel map and the panel geometry.
#[derive(Debug, Clone, Copy)]
struct Layout {
    bounds: Bounds,
    /// Pixels per mm.
    scale: f64,
    /// Size of a panel's data area.
    area_w: f64,
    area_h: f64,
    /// Offset of the data window inside the data area (centred when the area was widened).
    off_x: f64,
    off_y: f64,
    /// Size of a whole panel, border included.
    panel_w: f64,
    panel_h: f64,
}

impl Layout {
    fn new(bounds: Bounds) -> Layout {
        let (sx, sy) = (bounds.x1 - bounds.x0, bounds.y1 - bounds.y0);
        let scale = PANEL_MAX / sx.max(sy);
        let (data_w, data_h) = (sx * scale, sy * scale);
        let (area_w, area_h) = (data_w.max(PANEL_MIN), data_h.max(PANEL_MIN));
        Layout {
            bounds,
            scale,
            area_w,
            area_h,
            off_x: (area_w - data_w) / 2.0,
            off_y: (area_h - data_h) / 2.0,
            panel_w: area_w + 2.0 * PAD,
            panel_h: area_h + LABEL_H + 2.0 * PAD,
        }
    }

    /// A data point in panel pixels, y up; `None` if the point, or its image, is not finite.
    fn px(&self, [x, y]: [f64; 2]) -> Option<(f64, f64)> {
        let b = &self.bounds;
        let p =
            (r(PAD + self.off_x + (x - b.x0) * self.scale), r(PAD + LABEL_H + self.off_y + (b.y1 - y) * self.scale));
        (p.0.is_finite() && p.1.is_finite()).then_some(p)
    }
}

/// The whole picture.
fn render(s: &Snapshot) -> Document {
    let layout = Layout::new(Bounds::of(s));
    let n = s.frames.len();
    let cols = n.clamp(1, MAX_COLS);
    let rows = n.div_ceil(cols);
    let grid_w = if n == 0 { 0.0 } else { cols as f64 * layout.panel_w + (cols - 1) as f64 * GAP };
    let grid_h = if n == 0 { 0.0 } else { rows as f64 * layout.panel_h + (rows - 1) as f64 * GAP };

    let (legend, legend_w) = legend();
    let scale_bar = (n > 0).then(|| scale_bar(layout.scale, layout.area_w));
    let title_w = s.title.chars().count() as f64 * CHAR_W * 1.3;
    let bar_w = scale_bar.as_ref().map_or(0.0, |b| b.1);
    let width = grid_w.max(legend_w).max(title_w).max(bar_w) + 2.0 * MARGIN;
    let grid_y = MARGIN + TITLE_H;
    let legend_y = grid_y + grid_h + if n == 0 { 0.0 } else { GAP };
    let height = legend_y + ROW_H + if scale_bar.is_some() { ROW_H } else { 0.0 } + MARGIN;

    let mut doc = Document::new()
        .set("width", r(width))
        .set("height", r(height))
        .set("viewBox", (0, 0, r(width), r(height)))
        .add(Title::new(s.title.clone()))
        .add(Rectangle::new().set("width", "100%").set("height", "100%").set("fill", "white"))
        .add(
            Text::new(s.title.clone())
                .set("x", MARGIN)
                .set("y", MARGIN + 14.0)
                .set("font-family", FONT)
                .set("font-size", 14)
                .set("font-weight", "bold"),
        );

    let mut dropped = 0usize;
    for (i, frame) in s.frames.iter().enumerate() {
        let x = MARGIN + (i % cols) as f64 * (layout.panel_w + GAP);
        let y = grid_y + (i / cols) as f64 * (layout.panel_h + GAP);
        let w = if i + 1 == n { s.w_percent } else { None };
        let (panel, d) = panel(&layout, frame, s.gripping_line_x, w);
        dropped += d;
        doc = doc.add(panel.set("transform", format!("translate({} {})", r(x), r(y))));
    }
    if dropped > 0 {
        tracing::warn!(dropped, "snapshot: non-finite points left out of the drawing");
    }
    if n == 0 {
        doc = doc.add(
            Text::new("(no frames)")
                .set("x", MARGIN)
                .set("y", grid_y)
                .set("font-family", FONT)
                .set("font-size", 11)
                .set("fill", GRIP_COLOUR),
        );
    }

    doc = doc.add(legend.set("transform", format!("translate({} {})", MARGIN, r(legend_y))));
    if let Some((bar, _)) = scale_bar {
        doc = doc.add(bar.set("transform", format!("translate({} {})", MARGIN, r(legend_y + ROW_H))));
    }
    doc
}

/// One frame, in panel pixels; also the number of non-finite points left out.
fn panel(layout: &Layout, frame: &Frame, gripping_line_x: f64, w_percent: Option<f64>) -> (Group, usize) {
    let mut dropped = 0;
    let mut g = Group::new().set("class", "frame").add(
        Rectangle::new()
            .set("width", r(layout.panel_w))
            .set("height", r(layout.panel_h))
            .set("fill", "none")
            .set("stroke", "#cccccc")
            .set("stroke-width", 0.5),
    );
    if let Some((x, _)) = layout.px([gripping_line_x, layout.bounds.y0]) {
        g = g.add(
            Line::new()
                .set("class", "gripping-line")
                .set("x1", x)
                .set("x2", x)
                .set("y1", PAD + LABEL_H)
                .set("y2", r(PAD + LABEL_H + layout.area_h))
                .set("stroke", GRIP_COLOUR)
                .set("stroke-width", 0.8)
                .set("stroke-dasharray", "4 3"),
        );
    }
    for fibre in &frame.fibres {
        let points: Vec<(f64, f64)> = fibre.points.iter().filter_map(|&p| layout.px(p)).collect();
        dropped += fibre.points.len() - points.len();
        // A polyline needs two points to be seen.
        if points.len() < 2 {
            continue;
        }
        g = g.add(
            Polyline::new()
                .set("class", format!("fibre {}", fibre.role.name()))
                .set("points", points)
                .set("fill", "none")
                .set("stroke", fibre.role.colour())
                .set("stroke-width", FIBRE_W)
                .set("stroke-linejoin", "round")
                .set("stroke-linecap", "round"),
        );
    }
    for &tooth in &frame.teeth {
        let Some((cx, cy)) = layout.px(tooth) else {
            dropped += 1;
            continue;
        };
        g = g.add(
            Circle::new().set("class", "tooth").set("cx", cx).set("cy", cy).set("r", TOOTH_R).set("fill", TOOTH_COLOUR),
        );
    }
    g = g.add(
        Text::new(frame.label.clone())
            .set("class", "frame-label")
            .set("x", PAD)
            .set("y", PAD + 10.0)
            .set("font-family", FONT)
            .set("font-size", 11),
    );
    if let Some(w) = w_percent {
        let text = if w.is_finite() { format!("W = {w:.1} %") } else { "W = n/a".to_owned() };
        g = g.add(
            Text::new(text)
                .set("class", "w-label")
                .set("x", r(layout.panel_w - PAD))
                .set("y", PAD + 10.0)
                .set("text-anchor", "end")
                .set("font-family", FONT)
                .set("font-size", 11),
        );
    }
    (g, dropped)
}

/// The roles' colours, the tooth dot and the gripping line; also the row's width.
fn legend() -> (Group, f64) {
    let mut g = Group::new().set("class", "legend");
    let mut x = 0.0;
    let y = ROW_H / 2.0;
    let label = |x: f64, text: &str| {
        Text::new(text.to_owned()).set("x", r(x)).set("y", y + 4.0).set("font-family", FONT).set("font-size", 10)
    };
    for role in Role::ALL {
        g = g
            .add(
                Line::new()
                    .set("x1", r(x))
                    .set("x2", r(x + 18.0))
                    .set("y1", y)
                    .set("y2", y)
                    .set("stroke", role.colour())
                    .set("stroke-width", 2),
            )
            .add(label(x + 22.0, role.name()));
        x += 22.0 + role.name().len() as f64 * CHAR_W + 12.0;
    }
    g = g.add(Circle::new().set("cx", r(x + 4.0)).set("cy", y).set("r", TOOTH_R + 0.4).set("fill", TOOTH_COLOUR));
    g = g.add(label(x + 12.0, "tooth"));
    x += 12.0 + 5.0 * CHAR_W + 12.0;
    g = g
        .add(
            Line::new()
                .set("x1", r(x))
                .set("x2", r(x + 18.0))
                .set("y1", y)
                .set("y2", y)
                .set("stroke", GRIP_COLOUR)
                .set("stroke-width", 1)
                .set("stroke-dasharray", "4 3"),
        )
        .add(label(x + 22.0, "gripping line"));
    x += 22.0 + 13.0 * CHAR_W;
    (g, x)
}

/// A bar of 1 mm, or of the power of ten nearest to it that fits in a panel and is at least
/// 20 px long; also its row's width.
fn scale_bar(scale: f64, max_len: f64) -> (Group, f64) {
    let mut k: i32 = 0;
    while 10f64.powi(k) * scale > max_len && k > -6 {
        k -= 1;
    }
    while 10f64.powi(k) * scale < 20.0 && k < 6 {
        k += 1;
    }
    let len = r(10f64.powi(k) * scale);
    let text = if k < 0 {
        format!("{:.*} mm", k.unsigned_abs() as usize, 10f64.powi(k))
    } else {
        format!("{:.0} mm", 10f64.powi(k))
    };
    let y = ROW_H / 2.0;
    let tick =
        |x: f64| Line::new().set("x1", x).set("x2", x).set("y1", y - 3.0).set("y2", y + 3.0).set("stroke", "black");
    let g = Group::new()
        .set("class", "scale-bar")
        .add(
            Line::new()
                .set("x1", 0)
                .set("x2", len)
                .set("y1", y)
                .set("y2", y)
                .set("stroke", "black")
                .set("stroke-width", 1.5),
        )
        .add(tick(0.0))
        .add(tick(len))
        .add(
            Text::new(text.clone())
                .set("x", r(len + 6.0))
                .set("y", y + 4.0)
                .set("font-family", FONT)
                .set("font-size", 10),
        );
    (g, len + 6.0 + text.len() as f64 * CHAR_W)
}

#[cfg(test)]
mod tests {
    use super::*;
    use svg::node::element::tag::Type;
    use svg::parser::Event;

    fn fibre(role: Role, points: &[[f64; 2]]) -> FibreLine {
        FibreLine { points: points.to_vec(), role }
    }

    fn small() -> Snapshot {
        Snapshot {
            title: "Tuft 7 <seed 3> & friends".to_owned(),
            frames: vec![
                Frame {
                    label: "step 0".to_owned(),
                    fibres: vec![
                        fibre(Role::Free, &[[0.0, 0.0], [0.5, 0.2], [1.0, 0.3]]),
                        fibre(Role::Gripped, &[[-0.5, 0.1], [0.0, 0.4]]),
                        fibre(Role::Carded, &[[0.2, -0.3], [0.8, -0.1], [1.4, 0.2]]),
                    ],
                    teeth: vec![[1.5, 0.5], [2.0, 0.0]],
                },
                Frame {
                    label: "step 1".to_owned(),
                    fibres: vec![
                        fibre(Role::Free, &[[0.0, 0.0], [0.5, 0.2], [1.0, 0.3]]),
                        fibre(Role::Withdrawn, &[[1.0, 0.5], [2.0, 0.8]]),
                    ],
                    teeth: vec![[1.8, 0.4], [2.3, -0.1], [2.8, -0.6]],
                },
            ],
            w_percent: Some(42.31),
            gripping_line_x: -0.2,
        }
    }

    fn write_and_read(s: &Snapshot) -> String {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("snap.svg");
        write_svg(&path, s).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        // Only the picture is left behind: no temporary file.
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("snap.svg")]);
        text
    }

    /// Parses `text` with the svg crate's parser, checks that every start tag is closed by its
    /// end tag, and returns the tags (name and attributes) in document order.
    fn tags(text: &str) -> Vec<(String, svg::node::Attributes)> {
        let mut open = Vec::new();
        let mut tags = Vec::new();
        for event in svg::read(text).unwrap() {
            match event {
                Event::Error(e) => panic!("the SVG does not parse: {e}"),
                Event::Tag(name, Type::Start, attributes) => {
                    open.push(name.to_owned());
                    tags.push((name.to_owned(), attributes));
                }
                Event::Tag(name, Type::Empty, attributes) => tags.push((name.to_owned(), attributes)),
                Event::Tag(name, Type::End, _) => assert_eq!(open.pop().as_deref(), Some(name)),
                _ => {}
            }
        }
        assert!(open.is_empty(), "unclosed tags: {open:?}");
        assert_eq!(tags.first().map(|t| t.0.as_str()), Some("svg"));
        tags
    }

    fn count_class(tags: &[(String, svg::node::Attributes)], name: &str, class: &str) -> usize {
        tags.iter().filter(|(n, a)| n == name && a.get("class").is_some_and(|c| *c == class)).count()
    }

    fn assert_finite_numbers(text: &str) {
        let lower = text.to_lowercase();
        assert!(!lower.contains("nan"), "NaN in the output");
        assert!(!lower.contains("inf"), "inf in the output");
    }

    #[test]
    fn small_snapshot_has_one_polyline_per_fibre_and_one_dot_per_tooth() {
        let s = small();
        let text = write_and_read(&s);
        assert!(text.contains("<svg"));
        let tags = tags(&text);
        let polylines = tags.iter().filter(|t| t.0 == "polyline").count();
        assert_eq!(polylines, 5);
        assert_eq!(count_class(&tags, "polyline", "fibre free"), 2);
        assert_eq!(count_class(&tags, "polyline", "fibre gripped"), 1);
        assert_eq!(count_class(&tags, "polyline", "fibre carded"), 1);
        assert_eq!(count_class(&tags, "polyline", "fibre withdrawn"), 1);
        assert_eq!(count_class(&tags, "circle", "tooth"), 5);
        assert_eq!(count_class(&tags, "line", "gripping-line"), 2);
        assert_eq!(count_class(&tags, "g", "frame"), 2);
        assert_eq!(count_class(&tags, "g", "legend"), 1);
        assert_eq!(count_class(&tags, "g", "scale-bar"), 1);
        // W only once, in the last frame; labels and the (escaped) title are there.
        assert_eq!(text.matches("W = 42.3 %").count(), 1);
        assert!(text.contains("step 0") && text.contains("step 1"));
        assert!(text.contains("Tuft 7 &lt;seed 3&gt; &amp; friends"));
        assert!(text.contains("1 mm"));
        assert_finite_numbers(&text);
    }

    #[test]
    fn frames_share_one_scale() {
        // The same fibre in two frames is drawn at the same panel coordinates; a fibre moved
        // by 1 mm moves by the scale bar's length.
        let text = write_and_read(&small());
        let tags = tags(&text);
        let free: Vec<String> = tags
            .iter()
            .filter(|(n, a)| n == "polyline" && a.get("class").is_some_and(|c| *c == "fibre free"))
            .map(|(_, a)| a.get("points").unwrap().to_string())
            .collect();
        assert_eq!(free.len(), 2);
        assert_eq!(free[0], free[1]);

        let layout = Layout::new(Bounds::of(&small()));
        let (a, _) = layout.px([0.0, 0.0]).unwrap();
        let (b, _) = layout.px([1.0, 0.0]).unwrap();
        assert!((b - a - layout.scale).abs() <= 0.01, "{a} {b} {}", layout.scale);
    }

    #[test]
    fn y_is_up() {
        let layout = Layout::new(Bounds::of(&small()));
        let (_, low) = layout.px([0.0, 0.0]).unwrap();
        let (_, high) = layout.px([0.0, 1.0]).unwrap();
        assert!(high < low);
    }

    #[test]
    fn empty_snapshot_does_not_panic() {
        let text = write_and_read(&Snapshot::default());
        assert!(text.contains("<svg"));
        let tags = tags(&text);
        assert_eq!(tags.iter().filter(|t| t.0 == "polyline").count(), 0);
        assert_eq!(count_class(&tags, "circle", "tooth"), 0);
        assert_finite_numbers(&text);
    }

    #[test]
    fn empty_frames_and_non_finite_input_give_finite_output() {
        let s = Snapshot {
            title: String::new(),
            frames: vec![
                Frame::default(),
                Frame {
                    label: "bad".to_owned(),
                    fibres: vec![
                        fibre(Role::Free, &[]),
                        fibre(Role::Carded, &[[0.0, 0.0]]),
                        fibre(Role::Gripped, &[[f64::NAN, 0.0], [1.0, 1.0], [2.0, f64::INFINITY], [2.0, 1.0]]),
                    ],
                    teeth: vec![[f64::NAN, 1.0], [0.5, 0.5]],
                },
                Frame::default(),
            ],
            w_percent: Some(f64::NAN),
            gripping_line_x: f64::NAN,
        };
        let text = write_and_read(&s);
        let tags = tags(&text);
        // Only the gripped fibre keeps two finite points.
        assert_eq!(tags.iter().filter(|t| t.0 == "polyline").count(), 1);
        assert_eq!(count_class(&tags, "circle", "tooth"), 1);
        assert_eq!(count_class(&tags, "g", "frame"), 3);
        assert_eq!(count_class(&tags, "line", "gripping-line"), 0);
        assert!(text.contains("W = n/a"));
        assert_finite_numbers(&text);
    }

    #[test]
    fn one_point_and_huge_coordinates_give_finite_output() {
        for p in [[3.0, 4.0], [f64::MAX, -f64::MAX]] {
            let s = Snapshot {
                frames: vec![Frame { teeth: vec![p], ..Frame::default() }],
                gripping_line_x: 0.0,
                ..Snapshot::default()
            };
            let text = write_and_read(&s);
            tags(&text);
            assert_finite_numbers(&text);
        }
    }

    #[test]
    fn scale_bar_is_a_power_of_ten_that_fits() {
        // A tuft a few µm across: 1 mm would be far wider than a panel.
        let (_, w) = scale_bar(PANEL_MAX / 0.005, PANEL_MAX);
        assert!(w < PANEL_MAX + 100.0);
        let (g, _) = scale_bar(PANEL_MAX / 0.005, PANEL_MAX);
        assert!(g.to_string().contains("0.001 mm"));
        // A tuft 500 mm across: 1 mm would be under a pixel.
        let (g, _) = scale_bar(PANEL_MAX / 500.0, PANEL_MAX);
        assert!(g.to_string().contains("100 mm"));
    }

    #[test]
    fn five_frames_wrap_to_a_second_row() {
        let mut s = small();
        s.frames = (0..5).map(|i| Frame { label: format!("step {i}"), ..s.frames[0].clone() }).collect();
        let text = write_and_read(&s);
        let tags = tags(&text);
        let transforms: Vec<String> = tags
            .iter()
            .filter(|(n, a)| n == "g" && a.get("class").is_some_and(|c| *c == "frame"))
            .map(|(_, a)| a.get("transform").unwrap().to_string())
            .collect();
        assert_eq!(transforms.len(), 5);
        // The fifth frame starts the second row at the first one's x.
        let x = |t: &str| t.trim_start_matches("translate(").split(' ').next().unwrap().to_owned();
        assert_eq!(x(&transforms[4]), x(&transforms[0]));
        assert_ne!(transforms[4], transforms[0]);
    }

    #[test]
    fn write_errors_name_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no-such-folder").join("snap.svg");
        let e = write_svg(&path, &small()).unwrap_err();
        let message = format!("{e:#}");
        assert!(message.contains(&path.display().to_string()), "{message}");
        assert!(!path.exists());
    }

    #[test]
    fn an_existing_file_is_replaced_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("snap.svg");
        std::fs::write(&path, "old").unwrap();
        write_svg(&path, &small()).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("<svg"));
    }
}
