//! The drawing itself, with plotters on an RGB buffer: primitives at picture
//! pixels that [`super::layout`] computed. Segments are clipped here, not by
//! plotters, so a reprojection far outside a camera's image never paints over
//! a neighbouring panel.

use super::layout::{Layout, Rect, TITLE_H};
use super::{RenderError, person_colour};
use nalgebra::{Point3, Vector2};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use sweeppose_core::camera::Projection;
use sweeppose_core::pose::{Frame, Frame3d, Pose3d};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::COCO17_LIMBS;

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

pub(crate) const BACKGROUND: RGBColor = RGBColor(255, 255, 255);
pub(crate) const VIEW_BG: RGBColor = RGBColor(248, 248, 246);
pub(crate) const IMAGE_BG: RGBColor = RGBColor(238, 238, 238);
pub(crate) const FRAME_LINE: RGBColor = RGBColor(160, 160, 160);
pub(crate) const GRID: RGBColor = RGBColor(214, 214, 210);
pub(crate) const INK: RGBColor = RGBColor(40, 40, 40);
pub(crate) const CAMERA: RGBColor = RGBColor(90, 90, 90);
/// 2D detections: grey and thin, so the coloured reprojection reads on top.
pub(crate) const DETECTION: RGBColor = RGBColor(125, 125, 125);

pub(crate) fn err<E: std::fmt::Debug>(e: E) -> RenderError {
    RenderError::Draw(format!("{e:?}"))
}

pub(crate) fn px(p: (f64, f64)) -> (i32, i32) {
    (p.0.round() as i32, p.1.round() as i32)
}

pub(crate) fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Liang-Barsky: the part of segment `a`-`b` inside `r`, if any.
pub(crate) fn clip(a: (f64, f64), b: (f64, f64), r: &Rect) -> Option<((f64, f64), (f64, f64))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in
        [(-dx, a.0 - r.x), (dx, r.right() - a.0), (-dy, a.1 - r.y), (dy, r.bottom() - a.1)]
    {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some(((a.0 + t0 * dx, a.1 + t0 * dy), (a.0 + t1 * dx, a.1 + t1 * dy)))
}

pub(crate) fn line(
    area: &Area,
    a: (f64, f64),
    b: (f64, f64),
    clip_to: &Rect,
    style: ShapeStyle,
) -> Result<(), RenderError> {
    if let Some((a, b)) = clip(a, b, clip_to) {
        area.draw(&PathElement::new(vec![px(a), px(b)], style)).map_err(err)?;
    }
    Ok(())
}

pub(crate) fn dot(
    area: &Area,
    p: (f64, f64),
    r: i32,
    clip_to: &Rect,
    colour: RGBColor,
) -> Result<(), RenderError> {
    if p.0.is_finite() && p.1.is_finite() && clip_to.contains(p) {
        area.draw(&Circle::new(px(p), r, colour.filled())).map_err(err)?;
    }
    Ok(())
}

pub(crate) fn rect(area: &Area, r: &Rect, style: ShapeStyle) -> Result<(), RenderError> {
    let (x0, y0) = px((r.x, r.y));
    let (x1, y1) = px((r.right(), r.bottom()));
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], style)).map_err(err)
}

pub(crate) fn text(
    area: &Area,
    s: &str,
    at: (f64, f64),
    size: f64,
    colour: RGBColor,
    h: HPos,
) -> Result<(), RenderError> {
    let style = TextStyle::from(("sans-serif", size).into_font())
        .color(&colour)
        .pos(Pos::new(h, VPos::Center));
    area.draw(&Text::new(s.to_string(), px(at), style)).map_err(err)
}

/// The colour of each pose of the frame, in frame order.
fn colours(frame: &Frame3d) -> Vec<RGBColor> {
    frame.poses.iter().enumerate().map(|(i, p)| rgb(person_colour(i, p.track_id))).collect()
}

fn label(i: usize, pose: &Pose3d) -> String {
    match pose.track_id {
        Some(t) => format!("track {t}"),
        None => format!("person {i}"),
    }
}

pub(crate) fn draw(
    buffer: &mut [u8],
    layout: &Layout,
    rig: &Rig,
    frame: &Frame3d,
    detections: Option<&Frame>,
) -> Result<(), RenderError> {
    let area =
        BitMapBackend::with_buffer(buffer, (layout.width, layout.height)).into_drawing_area();
    area.fill(&BACKGROUND).map_err(err)?;
    let colours = colours(frame);
    header(&area, layout, frame, &colours, detections.is_some())?;
    view3d(&area, layout, rig, frame, &colours)?;
    for c in 0..layout.panels.len() {
        camera_panel(&area, layout, rig, c, frame, detections, &colours)?;
    }
    area.present().map_err(err)
}

fn header(
    area: &Area,
    layout: &Layout,
    frame: &Frame3d,
    colours: &[RGBColor],
    with_detections: bool,
) -> Result<(), RenderError> {
    let h = &layout.header;
    let mid = h.y + h.h / 2.0;
    let key = if with_detections {
        "panels: 3D reprojected in colour over the 2D detections in grey"
    } else {
        "panels: 3D reprojected"
    };
    text(area, key, (h.right(), mid), 13.0, CAMERA, HPos::Right)?;
    // The legend stops short of the key.
    let legend_end = h.right() - 8.0 * key.len() as f64;
    let people = frame.poses.len();
    let title = format!(
        "frame {}: {} {}",
        frame.number,
        people,
        if people == 1 { "person" } else { "people" }
    );
    text(area, &title, (h.x, mid), 17.0, INK, HPos::Left)?;
    // A legend of the person colours; it stops where the line ends.
    let mut x = h.x + 230.0;
    for (i, (pose, colour)) in frame.poses.iter().zip(colours).enumerate() {
        let name = label(i, pose);
        let w = 22.0 + 8.0 * name.len() as f64 + 14.0;
        if x + w > legend_end {
            text(area, "...", (x, mid), 15.0, INK, HPos::Left)?;
            break;
        }
        rect(area, &Rect { x, y: mid - 6.0, w: 14.0, h: 12.0 }, colour.filled())?;
        text(area, &name, (x + 20.0, mid), 14.0, INK, HPos::Left)?;
        x += w;
    }
    Ok(())
}

fn view3d(
    area: &Area,
    layout: &Layout,
    rig: &Rig,
    frame: &Frame3d,
    colours: &[RGBColor],
) -> Result<(), RenderError> {
    let r = &layout.view_rect;
    let v = &layout.view;
    rect(area, r, VIEW_BG.filled())?;
    rect(area, r, FRAME_LINE.stroke_width(1))?;
    // Ground grid at z = 0.
    let grid = GRID.stroke_width(1);
    let (gx, gy, step) = (v.grid_x, v.grid_y, v.grid_step);
    let mut x = gx.0;
    while x <= gx.1 + 1e-6 {
        line(
            area,
            v.pixel(&Point3::new(x, gy.0, 0.0)),
            v.pixel(&Point3::new(x, gy.1, 0.0)),
            r,
            grid,
        )?;
        x += step;
    }
    let mut y = gy.0;
    while y <= gy.1 + 1e-6 {
        line(
            area,
            v.pixel(&Point3::new(gx.0, y, 0.0)),
            v.pixel(&Point3::new(gx.1, y, 0.0)),
            r,
            grid,
        )?;
        y += step;
    }
    // World axes at the origin, 1 m each, named so the view's orientation is known.
    let o = v.pixel(&Point3::origin());
    for (axis, name) in [
        (Point3::new(1000.0, 0.0, 0.0), "x"),
        (Point3::new(0.0, 1000.0, 0.0), "y"),
        (Point3::new(0.0, 0.0, 1000.0), "z"),
    ] {
        let end = v.pixel(&axis);
        line(area, o, end, r, INK.stroke_width(2))?;
        let dir = Vector2::new(end.0 - o.0, end.1 - o.1);
        let off = if dir.norm() > 1e-9 { dir.normalize() * 9.0 } else { Vector2::zeros() };
        if r.contains((end.0 + off.x, end.1 + off.y)) {
            text(area, name, (end.0 + off.x, end.1 + off.y), 13.0, INK, HPos::Center)?;
        }
    }
    // Cameras: a small frustum towards what each one sees, and its name.
    let size = (36.0 / v.scale()).max(1.0);
    for cam in &rig.cameras {
        let c = v.pixel(&cam.center);
        let (w, h) = (f64::from(cam.width), f64::from(cam.height));
        let corners: Vec<(f64, f64)> = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
            .iter()
            .map(|&(u, y)| {
                // Distortion is ignored: the frustum only shows where the camera points.
                let n = Vector2::new((u - cam.cx) / cam.fx, (y - cam.cy) / cam.fy);
                v.pixel(&cam.world_from_normalised(&n, size))
            })
            .collect();
        let style = CAMERA.stroke_width(1);
        for i in 0..4 {
            line(area, c, corners[i], r, style)?;
            line(area, corners[i], corners[(i + 1) % 4], r, style)?;
        }
        dot(area, c, 3, r, CAMERA)?;
        let at = (c.0, c.1 - 12.0);
        if r.contains(at) {
            text(area, &cam.name, at, 13.0, CAMERA, HPos::Center)?;
        }
    }
    // People far to near, so nearer ones are on top.
    let mut order: Vec<usize> = (0..frame.poses.len()).collect();
    let depth = |p: &Pose3d| {
        let placed: Vec<f64> = p
            .keypoints
            .iter()
            .filter(|k| k.confidence > 0.0)
            .map(|k| v.nearness(&Point3::new(k.x, k.y, k.z)))
            .collect();
        placed.iter().sum::<f64>() / placed.len().max(1) as f64
    };
    order.sort_by(|&a, &b| depth(&frame.poses[a]).total_cmp(&depth(&frame.poses[b])));
    for i in order {
        let pose = &frame.poses[i];
        let pts: Vec<Option<(f64, f64)>> = pose
            .keypoints
            .iter()
            .map(|k| (k.confidence > 0.0).then(|| v.pixel(&Point3::new(k.x, k.y, k.z))))
            .collect();
        skeleton(area, &pts, r, colours[i], 3, 3)?;
    }
    Ok(())
}

/// Limbs between placed joints, then the joints; `None` joints are not drawn.
pub(crate) fn skeleton(
    area: &Area,
    pts: &[Option<(f64, f64)>],
    clip_to: &Rect,
    colour: RGBColor,
    width: u32,
    radius: i32,
) -> Result<(), RenderError> {
    for &(a, b) in COCO17_LIMBS.iter() {
        if let (Some(Some(pa)), Some(Some(pb))) = (pts.get(a), pts.get(b)) {
            line(area, *pa, *pb, clip_to, colour.stroke_width(width))?;
        }
    }
    for p in pts.iter().flatten() {
        dot(area, *p, radius, clip_to, colour)?;
    }
    Ok(())
}

fn camera_panel(
    area: &Area,
    layout: &Layout,
    rig: &Rig,
    c: usize,
    frame: &Frame3d,
    detections: Option<&Frame>,
    colours: &[RGBColor],
) -> Result<(), RenderError> {
    let panel = &layout.panels[c];
    let cam = &rig.cameras[c];
    let img = &panel.image;
    let mid = panel.cell.y + TITLE_H / 2.0;
    // A bare number reads as a count, not a name.
    let title = if cam.name.chars().all(|c| c.is_ascii_digit()) {
        format!("camera {}", cam.name)
    } else {
        cam.name.clone()
    };
    text(area, &title, (panel.cell.x + 2.0, mid), 16.0, INK, HPos::Left)?;
    let views = detections.and_then(|d| d.views.get(c));
    let info = match views {
        Some(v) => format!("{}x{}, {} detected", cam.width, cam.height, v.len()),
        None => format!("{}x{}", cam.width, cam.height),
    };
    text(area, &info, (panel.cell.right() - 2.0, mid), 13.0, CAMERA, HPos::Right)?;
    rect(area, img, IMAGE_BG.filled())?;
    rect(area, img, FRAME_LINE.stroke_width(1))?;
    for pose in views.into_iter().flatten() {
        let pts: Vec<Option<(f64, f64)>> = pose
            .keypoints
            .iter()
            .map(|k| {
                k.is_present().then(|| layout.panel_pixel(c, &nalgebra::Point2::new(k.x, k.y)))
            })
            .collect();
        skeleton(area, &pts, img, DETECTION, 1, 2)?;
    }
    for (i, pose) in frame.poses.iter().enumerate() {
        let pts: Vec<Option<(f64, f64)>> = pose
            .keypoints
            .iter()
            .map(|k| {
                if k.confidence <= 0.0 {
                    return None;
                }
                let Projection { pixel, in_front, .. } = cam.project(&Point3::new(k.x, k.y, k.z));
                in_front.then(|| layout.panel_pixel(c, &pixel))
            })
            .collect();
        skeleton(area, &pts, img, colours[i], 2, 3)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_inside_part() {
        let r = Rect { x: 0.0, y: 0.0, w: 10.0, h: 10.0 };
        let (a, b) = clip((-5.0, 5.0), (5.0, 5.0), &r).unwrap();
        assert_eq!((a, b), ((0.0, 5.0), (5.0, 5.0)));
        assert!(clip((-5.0, -1.0), (15.0, -1.0), &r).is_none());
        assert!(clip((f64::NAN, 0.0), (1.0, 1.0), &r).is_none());
    }
}
