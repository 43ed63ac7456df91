//! Where everything goes in the picture: the header line, the 3D view's square
//! and its fixed oblique orthographic camera, and one cell per rig camera.
//!
//! The layout is a pure function of the rig, the frame and the options, so tests
//! can ask it where a world point or a camera pixel lands and read the colour
//! there in the rendered buffer.

use super::RenderOptions;
use nalgebra::{Point2, Point3, Vector3};
use sweeppose_core::pose::Frame3d;
use sweeppose_core::rig::Rig;

/// Gap between blocks, px.
pub(crate) const MARGIN: f64 = 12.0;
/// Height of one line of titles, px.
pub(crate) const TITLE_H: f64 = 24.0;

/// An axis-aligned rectangle in picture pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl Rect {
    pub fn right(&self) -> f64 {
        self.x + self.w
    }
    pub fn bottom(&self) -> f64 {
        self.y + self.h
    }
    pub fn contains(&self, p: (f64, f64)) -> bool {
        p.0 >= self.x && p.0 <= self.right() && p.1 >= self.y && p.1 <= self.bottom()
    }
}

/// One camera's cell: its title line and its image frame, scaled to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Panel {
    /// The whole cell, title included.
    pub cell: Rect,
    /// Where the camera's `width x height` image sits.
    pub image: Rect,
    /// Picture pixels per camera pixel.
    pub scale: f64,
}

/// The 3D view's orthographic camera, fitted to the cameras, the poses and the
/// ground grid.
#[derive(Debug, Clone, PartialEq)]
pub struct View3d {
    /// Unit vector from the scene towards the viewer.
    pub eye: Vector3<f64>,
    right: Vector3<f64>,
    up: Vector3<f64>,
    /// Picture pixels per mm.
    scale: f64,
    /// Picture pixel of the world origin.
    origin_px: (f64, f64),
    /// Ground grid: x and y ranges in whole metres (mm values) and the step.
    pub grid_x: (f64, f64),
    pub grid_y: (f64, f64),
    pub grid_step: f64,
}

impl View3d {
    /// Picture pixel of a world point.
    pub fn pixel(&self, p: &Point3<f64>) -> (f64, f64) {
        let v = p.coords;
        (
            self.origin_px.0 + self.scale * v.dot(&self.right),
            self.origin_px.1 - self.scale * v.dot(&self.up),
        )
    }

    /// Distance towards the viewer, mm: larger is nearer (for painter's order).
    pub fn nearness(&self, p: &Point3<f64>) -> f64 {
        p.coords.dot(&self.eye)
    }

    /// Picture pixels per mm.
    pub fn scale(&self) -> f64 {
        self.scale
    }
}

/// The whole picture's geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    /// The header line (frame number, colour legend).
    pub header: Rect,
    /// The 3D view's square.
    pub view_rect: Rect,
    pub view: View3d,
    /// One per rig camera, in rig order.
    pub panels: Vec<Panel>,
}

impl Layout {
    pub fn new(rig: &Rig, frame: &Frame3d, options: &RenderOptions) -> Layout {
        let n = rig.len();
        let cell_w = f64::from(options.panel_width.max(160));
        // Cells are 4:3 (most rigs); other aspects are letterboxed inside.
        let image_h = (cell_w * 0.75).round();
        let cell_h = TITLE_H + image_h;
        let rows = match n {
            0 | 1 => 1,
            2..=8 => 2,
            _ => 3,
        };
        let cols = n.div_ceil(rows).max(1);
        let grid_h = rows as f64 * cell_h + (rows - 1) as f64 * MARGIN;
        let side = grid_h.max(480.0);
        let header = Rect { x: MARGIN, y: MARGIN * 0.5, w: 0.0, h: TITLE_H };
        let top = header.bottom() + MARGIN * 0.5;
        let view_rect = Rect { x: MARGIN, y: top, w: side, h: side };
        let grid_x0 = view_rect.right() + MARGIN;
        let mut panels = Vec::with_capacity(n);
        for (i, cam) in rig.cameras.iter().enumerate() {
            let (r, c) = (i / cols, i % cols);
            let cell = Rect {
                x: grid_x0 + c as f64 * (cell_w + MARGIN),
                y: top + r as f64 * (cell_h + MARGIN),
                w: cell_w,
                h: cell_h,
            };
            let (w, h) = (f64::from(cam.width.max(1)), f64::from(cam.height.max(1)));
            let scale = (cell_w / w).min(image_h / h);
            let image = Rect {
                x: cell.x + (cell_w - w * scale) / 2.0,
                y: cell.y + TITLE_H + (image_h - h * scale) / 2.0,
                w: w * scale,
                h: h * scale,
            };
            panels.push(Panel { cell, image, scale });
        }
        let width = if n == 0 {
            view_rect.right() + MARGIN
        } else {
            grid_x0 + cols as f64 * cell_w + (cols - 1) as f64 * MARGIN + MARGIN
        };
        let height = top + side + MARGIN;
        let header = Rect { w: width - 2.0 * MARGIN, ..header };
        let view = fit_view(rig, frame, options, &view_rect);
        Layout {
            width: width.ceil() as u32,
            height: height.ceil() as u32,
            header,
            view_rect,
            view,
            panels,
        }
    }

    /// Picture pixel of a camera pixel in that camera's panel.
    pub fn panel_pixel(&self, camera: usize, pixel: &Point2<f64>) -> (f64, f64) {
        let p = &self.panels[camera];
        (p.image.x + pixel.x * p.scale, p.image.y + pixel.y * p.scale)
    }
}

/// Points the 3D view must show: camera centres and every placed joint.
fn scene_points(rig: &Rig, frame: &Frame3d) -> Vec<Point3<f64>> {
    let mut pts: Vec<Point3<f64>> = rig.cameras.iter().map(|c| c.center).collect();
    for pose in &frame.poses {
        pts.extend(
            pose.keypoints
                .iter()
                .filter(|k| k.confidence > 0.0)
                .map(|k| Point3::new(k.x, k.y, k.z)),
        );
    }
    pts
}

fn fit_view(rig: &Rig, frame: &Frame3d, options: &RenderOptions, rect: &Rect) -> View3d {
    let (az, el) = (options.azimuth_deg.to_radians(), options.elevation_deg.to_radians());
    let eye = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    // Right is horizontal, so the ground's vertical stays vertical in the picture.
    let right = Vector3::new(-az.sin(), az.cos(), 0.0);
    let up = eye.cross(&right);
    let mut pts = scene_points(rig, frame);
    if pts.is_empty() {
        pts.push(Point3::origin());
    }
    // The grid spans the scene's ground footprint in whole metres, at least 2 m.
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &pts {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    let metre = |v: f64, up: bool| {
        if up { (v / 1000.0).ceil() * 1000.0 } else { (v / 1000.0).floor() * 1000.0 }
    };
    let (mut gx, mut gy) =
        ((metre(x0, false), metre(x1, true)), (metre(y0, false), metre(y1, true)));
    for g in [&mut gx, &mut gy] {
        if g.1 - g.0 < 2000.0 {
            let mid = ((g.0 + g.1) / 2000.0).round() * 1000.0;
            *g = (mid - 1000.0, mid + 1000.0);
        }
    }
    // 1 m lines, unless the scene is so large that they would be a grey wash.
    let span = (gx.1 - gx.0).max(gy.1 - gy.0);
    let grid_step = if span > 60_000.0 { 10_000.0 } else { 1000.0 };
    let corners = [(gx.0, gy.0), (gx.0, gy.1), (gx.1, gy.0), (gx.1, gy.1)];
    pts.extend(corners.iter().map(|&(x, y)| Point3::new(x, y, 0.0)));
    let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &pts {
        let (u, v) = (p.coords.dot(&right), p.coords.dot(&up));
        u0 = u0.min(u);
        u1 = u1.max(u);
        v0 = v0.min(v);
        v1 = v1.max(v);
    }
    // Room for camera names and the axis letters at the edges.
    let pad = 36.0;
    let avail = (rect.w - 2.0 * pad).max(1.0);
    let scale = (avail / (u1 - u0).max(1.0)).min(avail / (v1 - v0).max(1.0));
    let cx = rect.x + rect.w / 2.0 - scale * (u0 + u1) / 2.0;
    let cy = rect.y + rect.h / 2.0 + scale * (v0 + v1) / 2.0;
    View3d { eye, right, up, scale, origin_px: (cx, cy), grid_x: gx, grid_y: gy, grid_step }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::test_support::rig_of as rig;

    #[test]
    fn up_is_up_and_panels_do_not_overlap() {
        let r = rig(&["a", "b", "c", "d", "e"]);
        let frame = Frame3d { number: 0, poses: vec![] };
        let l = Layout::new(&r, &frame, &RenderOptions::default());
        let low = l.view.pixel(&Point3::new(0.0, 0.0, 0.0));
        let high = l.view.pixel(&Point3::new(0.0, 0.0, 1000.0));
        assert!(high.1 < low.1, "z up is picture up: {low:?} {high:?}");
        for (i, a) in l.panels.iter().enumerate() {
            assert!(a.cell.right() <= f64::from(l.width) && a.cell.bottom() <= f64::from(l.height));
            for b in &l.panels[i + 1..] {
                let apart = a.cell.right() <= b.cell.x
                    || b.cell.right() <= a.cell.x
                    || a.cell.bottom() <= b.cell.y
                    || b.cell.bottom() <= a.cell.y;
                assert!(apart, "{a:?} overlaps {b:?}");
            }
        }
        // Every camera centre lands inside the 3D view.
        for cam in &r.cameras {
            assert!(l.view_rect.contains(l.view.pixel(&cam.center)));
        }
    }
}
