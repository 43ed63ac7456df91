//! A picture of a calibrated rig, to see at a glance that it is right: where
//! every camera stands and where it looks, and the people between them.
//!
//! [`render_rig`] draws into an RGB buffer, [`rig_png`] writes it as a PNG. The
//! picture (its width is [`RigOptions::width`], its height follows the scene):
//!
//! ```text
//! +--------------------------------------------------------------------+
//! | rig: C cameras, P poses in F frames     [• joints] [— frame N] ... |
//! | top view: the floor plane x-y, from above (m)                      |
//! |   y +----------------------------------------------------------+   |
//! |   4 |  1 m grid          camera: frustum, name behind it        |   |
//! |   2 |      joints: faint dots; a few frames as skeletons        |   |
//! |     +----------------------------------------------------------+   |
//! |       -4     -2      0      2      4                         x     |
//! | side view: x-z, z up, from -y (m)                                  |
//! |   z +----------------------------------------------------------+   |
//! |   2 |  cameras at their heights, people standing on the floor   |   |
//! |   0 |================================================ floor z = 0|   |
//! |     +----------------------------------------------------------+   |
//! |       -4     -2      0      2      4                         x     |
//! +--------------------------------------------------------------------+
//! ```
//!
//! - World millimetres, labelled in metres. Both views have one scale, the same
//!   along both of their axes and in both views, and share the x axis: a camera
//!   stands in the same column in both. They cover the camera centres and every
//!   joint given, with a margin.
//! - Each camera is its frustum (the image corners' rays, distortion ignored),
//!   a few dozen pixels long whatever the scale, seen orthographically: the
//!   wedge opens the way the camera looks. Its optical axis (the third row of
//!   `R`) goes on dashed to where it meets the floor z = 0, marked with a cross,
//!   or leaves the view: the axes of a rig that is right cross where the people
//!   are. Its name stands behind it, or beside it where that would cover
//!   another name or camera.
//! - The people are COCO-17 joints in world mm, `(frame number, joints)`, as
//!   calibration triangulates them. Every joint of at most
//!   [`RigOptions::max_frames`] frames (evenly spread over the frames given) is a
//!   faint dot; [`RigOptions::skeleton_frames`] frames, evenly spread, are drawn
//!   as skeletons too, one colour per frame, named in the header.

use super::draw::{
    Area, BACKGROUND, CAMERA, FRAME_LINE, GRID, IMAGE_BG, INK, VIEW_BG, clip, err, line, px, rect,
    rgb, skeleton, text,
};
use super::layout::{MARGIN, Rect, TITLE_H};
use super::{PALETTE, RenderError, RgbImage, register_font, write_png};
use nalgebra::{Point3, Vector2, Vector3};
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::path::Path;
use sweeppose_core::camera::Camera;
use sweeppose_core::rig::Rig;

/// One person's COCO-17 joints in world mm; `None` where not placed.
type Joints = [Option<Point3<f64>>; 17];

/// How the rig picture looks.
#[derive(Debug, Clone, PartialEq)]
pub struct RigOptions {
    /// Width of the picture, px (at least 480); the height follows the scene.
    pub width: u32,
    /// Frames whose joints are drawn as dots, at most; more are subsampled evenly.
    pub max_frames: usize,
    /// Frames drawn as skeletons too, evenly spread over the frames given.
    pub skeleton_frames: usize,
}

impl Default for RigOptions {
    fn default() -> Self {
        RigOptions { width: 1100, max_frames: 400, skeleton_frames: 3 }
    }
}

/// Room between a view's edge and the scene, px: a frustum and a name fit.
const PAD: f64 = 64.0;
/// Width of the tick labels left of a view, px.
const LEFT_LABELS: f64 = 52.0;
/// Height of the tick labels under a view, px.
const BOTTOM_LABELS: f64 = 24.0;
/// Length of a camera's frustum in the picture, px (its longest edge).
const FRUSTUM_PX: f64 = 48.0;
/// Radius of a camera centre's dot, px.
const CAMERA_DOT: i32 = 4;
/// The colour of the joints' dots, and how opaque each dot is.
const JOINT_COLOUR: [u8; 3] = PALETTE[0];
const JOINT_ALPHA: f64 = 0.18;

/// One view: a world plane drawn orthographically into a rectangle.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneView {
    /// The plotting area, px.
    pub rect: Rect,
    /// The world axes drawn rightwards and upwards: (0, 1) from above, (0, 2) from the side.
    pub axes: (usize, usize),
    /// World mm at the rect's centre, along `axes`.
    centre: (f64, f64),
    /// Picture pixels per mm, along both axes.
    scale: f64,
}

impl PlaneView {
    /// Picture pixel of a world point.
    pub fn pixel(&self, p: &Point3<f64>) -> (f64, f64) {
        (
            self.rect.x + self.rect.w / 2.0 + self.scale * (p[self.axes.0] - self.centre.0),
            self.rect.y + self.rect.h / 2.0 - self.scale * (p[self.axes.1] - self.centre.1),
        )
    }

    /// Picture pixels per mm (the same along both axes and in both views).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The world range (mm) the rect spans rightwards.
    pub fn across(&self) -> (f64, f64) {
        let half = self.rect.w / 2.0 / self.scale;
        (self.centre.0 - half, self.centre.0 + half)
    }

    /// The world range (mm) the rect spans upwards.
    pub fn upwards(&self) -> (f64, f64) {
        let half = self.rect.h / 2.0 / self.scale;
        (self.centre.1 - half, self.centre.1 + half)
    }
}

/// The rig picture's geometry and what it shows.
#[derive(Debug, Clone, PartialEq)]
pub struct RigLayout {
    pub width: u32,
    pub height: u32,
    /// The header line (counts, legend).
    pub header: Rect,
    /// The floor plane x-y, from above (x right, y up).
    pub top: PlaneView,
    /// The plane x-z, from -y (x right, z up).
    pub side: PlaneView,
    /// Grid and tick spacing, mm.
    pub tick_mm: f64,
    /// A camera frustum's length along its optical axis, mm.
    pub frustum_mm: f64,
    /// The frames whose joints are drawn as dots, ascending.
    pub dot_frames: Vec<u64>,
    /// The frames drawn as skeletons, ascending, with their colours.
    pub skeletons: Vec<(u64, [u8; 3])>,
}

/// A rendered rig picture and the geometry it was drawn with.
#[derive(Debug, Clone)]
pub struct RenderedRig {
    pub image: RgbImage,
    pub layout: RigLayout,
}

/// The distinct frame numbers of `people`, ascending.
fn frames_of(people: &[(u64, Joints)]) -> Vec<u64> {
    let mut frames: Vec<u64> = people.iter().map(|p| p.0).collect();
    frames.sort_unstable();
    frames.dedup();
    frames
}

/// At most `n` of `frames`, spread evenly from the first to the last.
fn spread(frames: &[u64], n: usize) -> Vec<u64> {
    match (frames.len(), n) {
        (_, 0) | (0, _) => vec![],
        (len, n) if len <= n => frames.to_vec(),
        (len, 1) => vec![frames[len / 2]],
        (len, n) => (0..n).map(|i| frames[i * (len - 1) / (n - 1)]).collect(),
    }
}

/// `n` of `frames` (or all when fewer), each in the middle of its share.
fn centred(frames: &[u64], n: usize) -> Vec<u64> {
    let (len, n) = (frames.len(), n.min(frames.len()));
    (0..n).map(|i| frames[(2 * i + 1) * len / (2 * n)]).collect()
}

/// A round grid step, mm, at least `min_px` apart at `scale`.
fn tick_step(scale: f64, min_px: f64) -> f64 {
    let mut unit = 100.0;
    loop {
        for m in [1.0, 2.0, 5.0] {
            let step = unit * m;
            if step * scale >= min_px || step >= 1e9 {
                return step;
            }
        }
        unit *= 10.0;
    }
}

fn finite(p: &Point3<f64>) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// A camera's optical axis in the world (the third row of `R`), if usable.
fn optical_axis(cam: &Camera) -> Option<Vector3<f64>> {
    let a: Vector3<f64> = cam.rotation.row(2).transpose();
    (a.iter().all(|v| v.is_finite()) && a.norm() > 1e-9).then(|| a.normalize())
}

/// The normalised image coordinates of a camera's four image corners
/// (distortion ignored); a 0.4 half-width where the calibration has no size.
fn corner_rays(cam: &Camera) -> [Vector2<f64>; 4] {
    let (w, h) = (f64::from(cam.width), f64::from(cam.height));
    let usable = w > 0.0 && h > 0.0 && cam.fx > 0.0 && cam.fy > 0.0;
    [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)].map(|(a, b)| {
        let n = if usable {
            Vector2::new((a * w - cam.cx) / cam.fx, (b * h - cam.cy) / cam.fy)
        } else {
            Vector2::new(0.8 * a - 0.4, 0.6 * b - 0.3)
        };
        if n.iter().all(|v| v.is_finite()) { n } else { Vector2::new(0.8 * a - 0.4, 0.6 * b - 0.3) }
    })
}

impl RigLayout {
    pub fn new(rig: &Rig, people: &[(u64, Joints)], options: &RigOptions) -> RigLayout {
        let mut pts: Vec<Point3<f64>> =
            rig.cameras.iter().map(|c| c.center).filter(finite).collect();
        pts.extend(people.iter().flat_map(|(_, j)| j.iter().flatten()).copied().filter(finite));
        // The floor is always in the side view.
        pts.push(Point3::new(
            pts.first().map_or(0.0, |p| p.x),
            pts.first().map_or(0.0, |p| p.y),
            0.0,
        ));
        let (mut lo, mut hi) = (Vector3::repeat(f64::MAX), Vector3::repeat(f64::MIN));
        for p in &pts {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        // A margin of a tenth of the scene, at least 0.3 m; upwards at most 0.6 m
        // and under the lowest point (mostly the floor) 0.3 m, since the picture
        // is wider than the scene is tall. At least 2 m across.
        let margin = (0.1 * (hi - lo).max()).max(300.0);
        let range = |k: usize| {
            let (below, above) = if k == 2 { (300.0, margin.min(600.0)) } else { (margin, margin) };
            let (a, b) = (lo[k] - below, hi[k] + above);
            let grow = (2000.0 - (b - a)).max(0.0) / 2.0;
            (a - grow, b + grow)
        };
        let span = |k: usize| range(k).1 - range(k).0;
        let mid = |k: usize| (range(k).0 + range(k).1) / 2.0;

        let width = f64::from(options.width.max(480));
        let header = Rect { x: MARGIN, y: MARGIN * 0.5, w: width - 2.0 * MARGIN, h: TITLE_H };
        let plot_x = MARGIN + LEFT_LABELS;
        let plot_w = width - plot_x - MARGIN;
        // Fixed rows: the header, each view's title and tick labels, the gaps.
        let fixed = header.bottom() + 2.0 * (TITLE_H + BOTTOM_LABELS) + 2.0 * MARGIN;
        // Views of a scene long in y are kept to 1.3 times the width in all.
        let plots_h = (1.3 * width - fixed - 4.0 * PAD).max(200.0);
        let scale = ((plot_w - 2.0 * PAD) / span(0)).min(plots_h / (span(1) + span(2)));
        let top_rect = Rect {
            x: plot_x,
            y: header.bottom() + TITLE_H,
            w: plot_w,
            h: (span(1) * scale + 2.0 * PAD).round(),
        };
        let side_rect = Rect {
            x: plot_x,
            y: top_rect.bottom() + BOTTOM_LABELS + MARGIN + TITLE_H,
            w: plot_w,
            h: (span(2) * scale + 2.0 * PAD).round(),
        };
        let height = side_rect.bottom() + BOTTOM_LABELS + MARGIN;
        let top = PlaneView { rect: top_rect, axes: (0, 1), centre: (mid(0), mid(1)), scale };
        let side = PlaneView { rect: side_rect, axes: (0, 2), centre: (mid(0), mid(2)), scale };

        let frames = frames_of(people);
        let skeletons = centred(&frames, options.skeleton_frames)
            .into_iter()
            .enumerate()
            .map(|(k, f)| (f, PALETTE[1 + k % (PALETTE.len() - 1)]))
            .collect();
        RigLayout {
            width: width.ceil() as u32,
            height: height.ceil() as u32,
            header,
            top,
            side,
            tick_mm: tick_step(scale, 64.0),
            frustum_mm: FRUSTUM_PX / scale,
            dot_frames: spread(&frames, options.max_frames),
            skeletons,
        }
    }

    /// Where a camera's frustum reaches: its image corners at the depth that
    /// makes its longest edge [`RigLayout::frustum_mm`] long.
    pub fn frustum(&self, cam: &Camera) -> [Point3<f64>; 4] {
        let depth = self.frustum_depth(cam);
        corner_rays(cam).map(|n| cam.world_from_normalised(&n, depth))
    }

    /// How far a camera's frustum reaches along its optical axis, mm.
    pub fn frustum_depth(&self, cam: &Camera) -> f64 {
        let rays = corner_rays(cam);
        self.frustum_mm / rays.iter().map(|n| n.norm_squared() + 1.0).fold(1.0, f64::max).sqrt()
    }
}

/// Draws `rig` from above and from the side, with `people` (`(frame number,
/// COCO-17 joints in world mm)`, as calibration triangulates them) between the
/// cameras. Non-finite values are left out, not drawn.
pub fn render_rig(
    rig: &Rig,
    people: &[(u64, [Option<Point3<f64>>; 17])],
    options: &RigOptions,
) -> Result<RenderedRig, RenderError> {
    register_font()?;
    let layout = RigLayout::new(rig, people, options);
    let mut data = vec![0u8; 3 * layout.width as usize * layout.height as usize];
    {
        let area = BitMapBackend::with_buffer(&mut data, (layout.width, layout.height))
            .into_drawing_area();
        area.fill(&BACKGROUND).map_err(err)?;
        header(&area, &layout, rig, people)?;
        let views = [
            (&layout.top, "top view: the floor plane x-y, from above (m)", "y"),
            (&layout.side, "side view: x-z, z up, from -y (m)", "z"),
        ];
        for (view, title, up) in views {
            plane(&area, &layout, view, title, up, rig, people)?;
        }
        area.present().map_err(err)?;
    }
    Ok(RenderedRig { image: RgbImage { width: layout.width, height: layout.height, data }, layout })
}

/// [`render_rig`], written to `path` as a PNG.
pub fn rig_png(
    path: &Path,
    rig: &Rig,
    people: &[(u64, [Option<Point3<f64>>; 17])],
    options: &RigOptions,
) -> Result<(), RenderError> {
    let rendered = render_rig(rig, people, options)?;
    write_png(path, &rendered.image)
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn header(
    area: &Area,
    layout: &RigLayout,
    rig: &Rig,
    people: &[(u64, Joints)],
) -> Result<(), RenderError> {
    let h = &layout.header;
    let mid = h.y + h.h / 2.0;
    let frames = frames_of(people).len();
    let mut title = format!("rig: {}", plural(rig.len(), "camera", "cameras"));
    if !people.is_empty() {
        title += &format!(
            ", {} in {}",
            plural(people.len(), "pose", "poses"),
            plural(frames, "frame", "frames")
        );
    }
    text(area, &title, (h.x, mid), 17.0, INK, HPos::Left)?;
    let grid = format!("grid {} m", layout.tick_mm / 1000.0);
    text(area, &grid, (h.right(), mid), 13.0, CAMERA, HPos::Right)?;
    if people.is_empty() {
        return Ok(());
    }
    // The legend: the dots, then each skeleton's frame; it stops short of the grid note.
    let end = h.right() - 90.0;
    let mut x = h.x + 8.6 * title.len() as f64 + 24.0;
    let dots = if layout.dot_frames.len() < frames {
        format!("joints of {} frames", layout.dot_frames.len())
    } else {
        "joints, every frame".to_string()
    };
    let w = 20.0 + 7.5 * dots.len() as f64 + 16.0;
    if x + w > end {
        return Ok(());
    }
    area.draw(&Circle::new(px((x + 6.0, mid)), 4, rgb(JOINT_COLOUR).mix(0.6).filled()))
        .map_err(err)?;
    text(area, &dots, (x + 16.0, mid), 14.0, INK, HPos::Left)?;
    x += w;
    for &(frame, colour) in &layout.skeletons {
        let name = format!("frame {frame}");
        let w = 28.0 + 7.5 * name.len() as f64 + 16.0;
        if x + w > end {
            text(area, "...", (x, mid), 15.0, INK, HPos::Left)?;
            break;
        }
        let stroke = rgb(colour).stroke_width(3);
        area.draw(&PathElement::new(vec![px((x, mid)), px((x + 20.0, mid))], stroke))
            .map_err(err)?;
        text(area, &name, (x + 26.0, mid), 14.0, INK, HPos::Left)?;
        x += w;
    }
    Ok(())
}

/// Multiples of `step` in `range`.
fn ticks(range: (f64, f64), step: f64) -> impl Iterator<Item = f64> {
    let first = (range.0 / step).ceil() as i64;
    let last = (range.1 / step).floor() as i64;
    (first..=last).map(move |i| i as f64 * step)
}

/// A tick's label in metres: as many decimals as the step needs.
fn metres(mm: f64, step: f64) -> String {
    let m = mm / 1000.0;
    let m = if m.abs() < 1e-9 { 0.0 } else { m };
    if step >= 1000.0 { format!("{m:.0}") } else { format!("{m:.1}") }
}

/// A filled dot that lets what is under it show through.
fn faint_dot(
    area: &Area,
    p: (f64, f64),
    radius: i32,
    clip_to: &Rect,
    colour: RGBAColor,
) -> Result<(), RenderError> {
    if p.0.is_finite() && p.1.is_finite() && clip_to.contains(p) {
        area.draw(&Circle::new(px(p), radius, colour.filled())).map_err(err)?;
    }
    Ok(())
}

/// The convex hull of `pts`, counter-clockwise (Andrew's monotone chain).
fn hull(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let reversed: Vec<(f64, f64)> = pts.iter().rev().copied().collect();
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(2 * pts.len());
    for pass in [&pts, &reversed] {
        let start = out.len();
        for &p in pass {
            while out.len() >= start + 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0
            {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
    }
    out
}

fn plane(
    area: &Area,
    layout: &RigLayout,
    view: &PlaneView,
    title: &str,
    up_name: &str,
    rig: &Rig,
    people: &[(u64, Joints)],
) -> Result<(), RenderError> {
    let r = &view.rect;
    text(area, title, (r.x, r.y - TITLE_H / 2.0), 15.0, INK, HPos::Left)?;
    rect(area, r, VIEW_BG.filled())?;
    // Below the floor, in the side view: the ground.
    let floor_y = view.pixel(&Point3::origin()).1;
    if view.axes.1 == 2 && floor_y < r.bottom() {
        let top = floor_y.max(r.y);
        rect(area, &Rect { x: r.x, y: top, w: r.w, h: r.bottom() - top }, IMAGE_BG.filled())?;
    }
    // The grid, the world's zero lines a shade darker, the tick labels outside.
    let step = layout.tick_mm;
    let label_y = r.bottom() + BOTTOM_LABELS / 2.0 + 1.0;
    let (across, upwards) = (view.across(), view.upwards());
    for v in ticks(across, step) {
        let x = view.pixel(&point(view.axes, v, 0.0)).0;
        let colour = if v == 0.0 { FRAME_LINE } else { GRID };
        line(area, (x, r.y), (x, r.bottom()), r, colour.stroke_width(1))?;
        // The axis name stands at the right end, in place of a last tick label.
        if x < r.right() - 30.0 {
            text(area, &metres(v, step), (x, label_y), 12.0, CAMERA, HPos::Center)?;
        }
    }
    text(area, "x", (r.right() - 4.0, label_y), 14.0, INK, HPos::Right)?;
    for v in ticks(upwards, step) {
        let y = view.pixel(&point(view.axes, 0.0, v)).1;
        let colour = if v == 0.0 { FRAME_LINE } else { GRID };
        line(area, (r.x, y), (r.right(), y), r, colour.stroke_width(1))?;
        if y > r.y + 26.0 {
            text(area, &metres(v, step), (r.x - 6.0, y), 12.0, CAMERA, HPos::Right)?;
        }
    }
    text(area, up_name, (r.x - 6.0, r.y + 8.0), 14.0, INK, HPos::Right)?;
    if view.axes.1 == 2 && r.contains((r.x, floor_y)) {
        line(area, (r.x, floor_y), (r.right(), floor_y), r, INK.stroke_width(2))?;
        text(area, "floor z = 0", (r.right() - 6.0, floor_y + 11.0), 13.0, INK, HPos::Right)?;
    }
    rect(area, r, FRAME_LINE.stroke_width(1))?;

    // Where each camera looks, under everything else.
    for cam in rig.cameras.iter().filter(|c| finite(&c.center)) {
        sight_line(area, layout, view, cam)?;
    }

    // The people: every joint of the chosen frames a faint dot, then the skeletons.
    let faint = rgb(JOINT_COLOUR).mix(JOINT_ALPHA);
    for (frame, joints) in people {
        if layout.dot_frames.binary_search(frame).is_ok() {
            for p in joints.iter().flatten().filter(|p| finite(p)) {
                faint_dot(area, view.pixel(p), 2, r, faint)?;
            }
        }
    }
    for &(frame, colour) in &layout.skeletons {
        for (_, joints) in people.iter().filter(|p| p.0 == frame) {
            let pts: Vec<Option<(f64, f64)>> =
                joints.iter().map(|j| j.filter(finite).map(|p| view.pixel(&p))).collect();
            skeleton(area, &pts, r, rgb(colour), 2, 2)?;
        }
    }

    // The cameras on top: frustums, then names, then centres, so neither a
    // frustum nor a name hides another camera's centre.
    let cameras: Vec<&Camera> = rig.cameras.iter().filter(|c| finite(&c.center)).collect();
    for cam in &cameras {
        frustum(area, layout, view, cam)?;
    }
    // Names: behind each camera, clear of its centre, so the wedge stays
    // readable; elsewhere around it where that would cover another name, centre
    // or frustum.
    let boxes: Vec<Rect> = cameras
        .iter()
        .map(|cam| {
            let corners = layout.frustum(cam).map(|p| view.pixel(&p));
            let c = view.pixel(&cam.center);
            let d = f64::from(CAMERA_DOT);
            let (mut x0, mut y0, mut x1, mut y1) = (c.0 - d, c.1 - d, c.0 + d, c.1 + d);
            for p in corners.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
                (x0, y0, x1, y1) = (x0.min(p.0), y0.min(p.1), x1.max(p.0), y1.max(p.1));
            }
            Rect { x: x0, y: y0, w: x1 - x0, h: y1 - y0 }
        })
        .collect();
    let mut names: Vec<Rect> = Vec::new();
    for (i, cam) in cameras.iter().enumerate() {
        let c = view.pixel(&cam.center);
        let back = optical_axis(cam)
            .map(|a| {
                let tip = view.pixel(&(cam.center + a * layout.frustum_mm));
                Vector2::new(c.0 - tip.0, c.1 - tip.1)
            })
            .filter(|d| d.norm() > 0.15 * FRUSTUM_PX)
            .map_or(Vector2::new(0.0, -1.0), |d| d.normalize());
        let (half_w, half_h) = (3.8 * cam.name.chars().count() as f64, 7.0);
        let place = |d: Vector2<f64>| {
            let off = 8.0 + half_w * d.x.abs() + half_h * d.y.abs();
            let at = (c.0 + d.x * off, c.1 + d.y * off);
            (at, Rect { x: at.0 - half_w, y: at.1 - half_h, w: 2.0 * half_w, h: 2.0 * half_h })
        };
        let overlaps = |a: &Rect, b: &Rect| {
            a.x < b.right() && b.x < a.right() && a.y < b.bottom() && b.y < a.bottom()
        };
        let candidates = [
            back,
            Vector2::new(0.0, -1.0),
            Vector2::new(0.0, 1.0),
            Vector2::new(-back.y, back.x),
            Vector2::new(back.y, -back.x),
            Vector2::new(-1.0, 0.0),
            Vector2::new(1.0, 0.0),
        ];
        let free = candidates.iter().map(|&d| place(d)).find(|(_, b)| {
            let inside = r.contains((b.x, b.y)) && r.contains((b.right(), b.bottom()));
            let others = boxes.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, o)| o);
            inside && !names.iter().chain(others).any(|o| overlaps(o, b))
        });
        let (at, b) = free.unwrap_or_else(|| place(back));
        if r.contains(at) {
            text(area, &cam.name, at, 13.0, INK, HPos::Center)?;
            names.push(b);
        }
    }
    for cam in &cameras {
        let c = view.pixel(&cam.center);
        if r.contains(c) {
            area.draw(&Circle::new(px(c), CAMERA_DOT, CAMERA.filled())).map_err(err)?;
        }
    }
    Ok(())
}

/// A camera's optical axis beyond its frustum, dashed, to where it meets the
/// floor (marked with a cross) or leaves the view.
fn sight_line(
    area: &Area,
    layout: &RigLayout,
    view: &PlaneView,
    cam: &Camera,
) -> Result<(), RenderError> {
    let Some(a) = optical_axis(cam) else { return Ok(()) };
    let r = &view.rect;
    let start = layout.frustum_depth(cam);
    // Far enough to leave the view whichever way it points.
    let far = (view.across().1 - view.across().0) + (view.upwards().1 - view.upwards().0);
    let floor = (a.z < -1e-9).then(|| -cam.center.z / a.z).filter(|&t| t > start);
    let end = floor.unwrap_or(far).min(far);
    let (p, q) = (view.pixel(&(cam.center + a * start)), view.pixel(&(cam.center + a * end)));
    let style = CAMERA.mix(0.55).stroke_width(1);
    if let Some((p, q)) = clip(p, q, r) {
        let len = (q.0 - p.0).hypot(q.1 - p.1);
        let (on, period) = (6.0, 10.0);
        let mut s = 0.0;
        while s < len {
            let e = (s + on).min(len);
            let at = |t: f64| (p.0 + (q.0 - p.0) * t / len, p.1 + (q.1 - p.1) * t / len);
            area.draw(&PathElement::new(vec![px(at(s)), px(at(e))], style)).map_err(err)?;
            s += period;
        }
    }
    if let Some(t) = floor.filter(|&t| t <= far) {
        let hit = view.pixel(&(cam.center + a * t));
        if r.contains(hit) {
            let style = CAMERA.stroke_width(2);
            for (dx, dy) in [(4.0, 4.0), (4.0, -4.0)] {
                line(area, (hit.0 - dx, hit.1 - dy), (hit.0 + dx, hit.1 + dy), r, style)?;
            }
        }
    }
    Ok(())
}

/// The world point at `across`, `up` along a view's axes (0 on the third).
fn point(axes: (usize, usize), across: f64, up: f64) -> Point3<f64> {
    let mut p = Point3::origin();
    p[axes.0] = across;
    p[axes.1] = up;
    p
}

/// A camera's frustum seen in `view`: its outline filled faintly, its edges,
/// and its optical axis to the far face.
fn frustum(
    area: &Area,
    layout: &RigLayout,
    view: &PlaneView,
    cam: &Camera,
) -> Result<(), RenderError> {
    let r = &view.rect;
    let c = view.pixel(&cam.center);
    let corners = layout.frustum(cam).map(|p| view.pixel(&p));
    if !corners.iter().all(|p| p.0.is_finite() && p.1.is_finite()) {
        return Ok(());
    }
    let outline = hull(corners.iter().copied().chain([c]).collect());
    if outline.len() >= 3 && outline.iter().all(|&p| r.contains(p)) {
        let fill = CAMERA.mix(0.14).filled();
        area.draw(&Polygon::new(outline.iter().map(|&p| px(p)).collect::<Vec<_>>(), fill))
            .map_err(err)?;
    }
    let edge = CAMERA.stroke_width(1);
    for i in 0..4 {
        line(area, c, corners[i], r, edge)?;
        line(area, corners[i], corners[(i + 1) % 4], r, edge)?;
    }
    if let Some(a) = optical_axis(cam) {
        let tip = view.pixel(&(cam.center + a * layout.frustum_depth(cam)));
        line(area, c, tip, r, CAMERA.stroke_width(2))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::test_support::{shelf_people, shelf_rig};

    /// The Shelf rig's three people walking along x over six frames, joints
    /// 3 and 4 (the ears) unplaced in every frame.
    fn people() -> Vec<(u64, Joints)> {
        let mut out = Vec::new();
        for f in 0..6u64 {
            for person in shelf_people() {
                let mut joints: Joints =
                    person.map(|p| Some(p + Vector3::new(150.0 * f as f64, 0.0, 0.0)));
                joints[3] = None;
                joints[4] = None;
                out.push((10 + f, joints));
            }
        }
        out
    }

    fn at(image: &RgbImage, p: (f64, f64)) -> [u8; 3] {
        image.pixel(p.0.round() as i64, p.1.round() as i64).unwrap()
    }

    /// Whether `colour` is within `radius` px of `p`.
    fn near(image: &RgbImage, p: (f64, f64), radius: i64, colour: [u8; 3]) -> bool {
        let (x, y) = (p.0.round() as i64, p.1.round() as i64);
        (-radius..=radius)
            .any(|dx| (-radius..=radius).any(|dy| image.pixel(x + dx, y + dy) == Some(colour)))
    }

    const CAMERA_RGB: [u8; 3] = [CAMERA.0, CAMERA.1, CAMERA.2];

    #[test]
    fn cameras_stand_and_look_where_the_rig_says_and_people_are_between_them() {
        let (rig, people) = (shelf_rig(), people());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rig.png");
        rig_png(&path, &rig, &people, &RigOptions::default()).unwrap();
        // The file decodes, at the layout's size.
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut data = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut data).unwrap();
        let layout = RigLayout::new(&rig, &people, &RigOptions::default());
        assert_eq!((info.width, info.height), (layout.width, layout.height));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let image = RgbImage { width: info.width, height: info.height, data };
        assert_eq!(image, render_rig(&rig, &people, &RigOptions::default()).unwrap().image);

        for view in [&layout.top, &layout.side] {
            for cam in &rig.cameras {
                // The centre, and the optical axis two thirds down the frustum.
                let c = view.pixel(&cam.center);
                assert!(view.rect.contains(c), "camera {} at {c:?}", cam.name);
                assert_eq!(at(&image, c), CAMERA_RGB, "camera {} centre", cam.name);
                let axis = optical_axis(cam).unwrap();
                let along = view.pixel(&(cam.center + axis * 0.6 * layout.frustum_depth(cam)));
                let moved = (along.0 - c.0).hypot(along.1 - c.1);
                if moved > 10.0 {
                    assert!(
                        near(&image, along, 1, CAMERA_RGB),
                        "camera {} axis {along:?}",
                        cam.name
                    );
                }
            }
        }
        // Every joint of a frame drawn only as dots is tinted blue; the
        // skeletons' joints have their frame's colour.
        assert_eq!(layout.dot_frames, (10..16).collect::<Vec<_>>());
        let skeleton_frames: Vec<u64> = layout.skeletons.iter().map(|s| s.0).collect();
        assert_eq!(skeleton_frames, [11, 13, 15]);
        let white = [BACKGROUND.0, BACKGROUND.1, BACKGROUND.2];
        for (frame, joints) in &people {
            for p in joints.iter().flatten() {
                let c = at(&image, layout.side.pixel(p));
                assert_ne!(c, white);
                assert_ne!(c, [VIEW_BG.0, VIEW_BG.1, VIEW_BG.2], "frame {frame} joint {p}");
            }
            if *frame == 10 {
                let ankle = at(&image, layout.top.pixel(&joints[15].unwrap()));
                assert!(ankle[2] > ankle[0] + 20, "a faint blue dot: {ankle:?}");
            }
        }
        for &(frame, colour) in &layout.skeletons {
            let (_, joints) = people.iter().find(|p| p.0 == frame).unwrap();
            // The nose, above the rest of the body in the side view.
            assert_eq!(at(&image, layout.side.pixel(&joints[0].unwrap())), colour, "frame {frame}");
        }
        // The floor line in the side view, left of its label.
        let floor = layout.side.pixel(&Point3::new(layout.side.across().0, 0.0, 0.0));
        assert_eq!(at(&image, (floor.0 + 5.0, floor.1)), [INK.0, INK.1, INK.2]);
    }

    #[test]
    fn the_views_share_one_scale_and_the_x_axis_and_do_not_overlap() {
        let (rig, people) = (shelf_rig(), people());
        let l = RigLayout::new(&rig, &people, &RigOptions::default());
        let o = Point3::origin();
        let (x, y, z) = (
            Point3::new(1000.0, 0.0, 0.0),
            Point3::new(0.0, 1000.0, 0.0),
            Point3::new(0.0, 0.0, 1000.0),
        );
        let d = |v: &PlaneView, a: &Point3<f64>| {
            let (p, q) = (v.pixel(&o), v.pixel(a));
            (q.0 - p.0, q.1 - p.1)
        };
        let m = l.top.scale() * 1000.0;
        let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() + (a.1 - b.1).abs() < 1e-9;
        assert!(close(d(&l.top, &x), (m, 0.0)));
        assert!(close(d(&l.side, &x), (m, 0.0)));
        assert!(close(d(&l.top, &y), (0.0, -m)), "y is up in the top view");
        assert!(close(d(&l.side, &z), (0.0, -m)), "z is up in the side view");
        for cam in &rig.cameras {
            assert_eq!(l.top.pixel(&cam.center).0, l.side.pixel(&cam.center).0);
        }
        assert!(l.header.bottom() <= l.top.rect.y);
        assert!(l.top.rect.bottom() < l.side.rect.y);
        assert!(l.side.rect.bottom() <= f64::from(l.height));
        assert!(l.top.rect.right() <= f64::from(l.width));
        assert_eq!(l.tick_mm, 1000.0);
        // Cameras and joints lie inside by a margin.
        let floor = Point3::new(0.0, 0.0, 0.0);
        for p in rig.cameras.iter().map(|c| c.center).chain([floor]) {
            for v in [&l.top, &l.side] {
                let q = v.pixel(&p);
                assert!(q.0 > v.rect.x + PAD - 1.0 && q.0 < v.rect.right() - PAD + 1.0, "{p}");
                assert!(q.1 > v.rect.y + PAD - 1.0 && q.1 < v.rect.bottom() - PAD + 1.0, "{p}");
            }
        }
    }

    #[test]
    fn many_frames_are_subsampled_and_odd_input_draws_without_panicking() {
        let joints: Joints = shelf_people()[0].map(Some);
        let many: Vec<(u64, Joints)> = (0..5000).map(|f| (f, joints)).collect();
        let options = RigOptions { max_frames: 100, ..RigOptions::default() };
        let l = RigLayout::new(&shelf_rig(), &many, &options);
        assert_eq!(l.dot_frames.len(), 100);
        assert_eq!((l.dot_frames[0], *l.dot_frames.last().unwrap()), (0, 4999));
        assert_eq!(l.skeletons.iter().map(|s| s.0).collect::<Vec<_>>(), [833, 2500, 4166]);
        // No cameras, no people; non-finite joints and cameras; a camera of no size.
        render_rig(&Rig::new(vec![]), &[], &RigOptions::default()).unwrap();
        let mut rig = shelf_rig();
        rig.cameras[0].center = Point3::new(f64::NAN, 0.0, 0.0);
        rig.cameras[1].width = 0;
        rig.cameras[2].rotation[(2, 2)] = f64::INFINITY;
        let mut odd = joints;
        odd[0] = Some(Point3::new(f64::INFINITY, 0.0, 0.0));
        let r = render_rig(
            &rig,
            &[(3, odd), (3, [None; 17])],
            &RigOptions { width: 10, ..RigOptions::default() },
        )
        .unwrap();
        assert!(r.image.width >= 480);
    }

    #[test]
    fn a_bad_path_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("no/such/dir/rig.png");
        let e = rig_png(&bad, &shelf_rig(), &[], &RigOptions::default()).unwrap_err();
        assert!(e.to_string().contains("no/such/dir/rig.png"), "{e}");
    }
}
