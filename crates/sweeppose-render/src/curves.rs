//! Training curves as a PNG: both losses per step (a running mean, since single
//! batches are noisy) beside the validation MPJPE and recall, from the CSV log
//! that `train` writes (`step,person_loss_mm,relative_loss_mm,val_mpjpe_mm,
//! val_recall_500`); beside them the other curves the tools draw: cost
//! scaling, depth recall, and a detector error model against real errors.

use super::RenderError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use sweeppose_io::ReadError;

/// A training log as read.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrainingLog {
    /// (step, person loss, relative loss), mm.
    pub losses: Vec<(u64, f64, f64)>,
    /// (step, validation MPJPE mm, recall within 500 mm in [0, 1]); the MPJPE
    /// is NaN where the validation found nobody.
    pub validation: Vec<(u64, f64, f64)>,
}

/// The data rows of a small CSV file: the header skipped, blank lines left
/// out, each row its place (`line N`) and its `fields` trimmed fields.
fn csv_rows(path: &Path, fields: usize) -> Result<Vec<(String, Vec<String>)>, ReadError> {
    let text = sweeppose_io::read_text(path)?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let place = format!("line {}", i + 1);
        let f: Vec<String> = line.split(',').map(|x| x.trim().to_string()).collect();
        if f.len() != fields {
            let why = format!("{} fields, expected {fields}", f.len());
            return Err(ReadError::format(path, place, why));
        }
        rows.push((place, f));
    }
    Ok(rows)
}

/// A finite number of a CSV row, or an error naming the file and the place.
fn csv_number(path: &Path, place: &str, field: &str) -> Result<f64, ReadError> {
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(ReadError::format(path, place, format!("'{field}' is not finite"))),
        Err(_) => Err(ReadError::format(path, place, format!("'{field}' is not a number"))),
    }
}

/// Reads a training CSV log.
pub fn read_training_log(path: &Path) -> Result<TrainingLog, ReadError> {
    let mut log = TrainingLog::default();
    for (place, f) in csv_rows(path, 5)? {
        let num = |k: usize| csv_number(path, &place, &f[k]);
        let step = f[0].parse::<u64>().map_err(|_| {
            ReadError::format(path, place.clone(), format!("step '{}' is not a count", f[0]))
        })?;
        log.losses.push((step, num(1)?, num(2)?));
        // The log writes NaN for the MPJPE of a validation that found nobody.
        if f[3] == "NaN" {
            log.validation.push((step, f64::NAN, num(4)?));
        } else if !f[3].is_empty() {
            log.validation.push((step, num(3)?, num(4)?));
        }
    }
    if log.losses.is_empty() {
        return Err(ReadError::format(path, "line 2", "no steps in the log"));
    }
    Ok(log)
}

/// Reads the points of [`speed_accuracy_png`] from a CSV file with the header
/// `variant,set,frames_per_s,mpjpe_mm`, one row per variant and set.
pub fn read_speed_accuracy(path: &Path) -> Result<Vec<SpeedAccuracy>, ReadError> {
    let mut points = Vec::new();
    for (place, f) in csv_rows(path, 4)? {
        let num = |k: usize| match csv_number(path, &place, &f[k])? {
            v if v >= 0.0 => Ok(v),
            v => Err(ReadError::format(path, place.clone(), format!("{v} is negative"))),
        };
        points.push(SpeedAccuracy {
            variant: f[0].clone(),
            set: f[1].clone(),
            frames_per_s: num(2)?,
            mpjpe_mm: num(3)?,
        });
    }
    if points.is_empty() {
        return Err(ReadError::format(path, "line 2", "no points"));
    }
    Ok(points)
}

/// The running mean of `values` over the last `window` entries.
fn running_mean(values: &[f64], window: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, v) in values.iter().enumerate() {
        sum += v;
        if i >= window {
            sum -= values[i - window];
        }
        out.push(sum / (i + 1).min(window) as f64);
    }
    out
}

fn err<E: std::fmt::Debug>(e: E) -> RenderError {
    RenderError::Draw(format!("{e:?}"))
}

/// A white `w x h` canvas that `draw` fills, written to `path` as a PNG.
fn png(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), RenderError>,
) -> Result<(), RenderError> {
    super::register_font()?;
    let mut data = vec![255u8; 3 * (w * h) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut data, (w, h)).into_drawing_area();
        draw(&root)?;
        root.present().map_err(err)?;
    }
    super::write_png(path, &super::RgbImage { width: w, height: h, data })
}

/// Draws the series labels of `chart` in its corner `position`: one style
/// for every plot of this module.
fn draw_legend<'a, 'b: 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, CT>,
    position: SeriesLabelPosition,
    font_px: u32,
) -> Result<(), RenderError> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", font_px))
        .draw()
        .map_err(err)
}

/// A legend's sample of a 2-pixel line in `colour`.
fn legend_line(colour: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
}

/// Draws `log` as a 1200 x 450 PNG at `path`.
pub fn training_curves_png(log: &TrainingLog, title: &str, path: &Path) -> Result<(), RenderError> {
    let (w, h) = (1200u32, 450u32);
    png(path, (w, h), |root| {
        let (top, body) = root.split_vertically(30);
        top.draw_text(title, &("sans-serif", 18).into_font().color(&BLACK), (10, 6))
            .map_err(err)?;
        let (left, right) = body.split_horizontally(w / 2);
        let last = log.losses.last().map_or(1, |l| l.0).max(1);
        let window = (log.losses.len() / 40).clamp(1, 250);
        let person = running_mean(&log.losses.iter().map(|l| l.1).collect::<Vec<_>>(), window);
        let relative = running_mean(&log.losses.iter().map(|l| l.2).collect::<Vec<_>>(), window);
        // The early steps dwarf the rest: scale to what follows the first tenth.
        let tail = log.losses.len() / 10;
        let top_mm = person[tail..]
            .iter()
            .chain(&relative[tail..])
            .fold(1.0f64, |m, v| m.max(*v))
            .mul_add(1.1, 0.0);
        let mut chart = ChartBuilder::on(&left)
            .caption(
                format!("training loss, mean of {window} steps"),
                ("sans-serif", 15).into_font(),
            )
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(52)
            .build_cartesian_2d(0u64..last, 0.0..top_mm)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("step")
            .y_desc("smooth L1, mm")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        let steps: Vec<u64> = log.losses.iter().map(|l| l.0).collect();
        for (series, colour, name) in [
            (&person, RGBColor(31, 119, 180), "person depth"),
            (&relative, RGBColor(255, 127, 14), "relative depth"),
        ] {
            let points: Vec<(u64, f64)> =
                steps.iter().copied().zip(series.iter().map(|v| v.min(top_mm))).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(points, colour.stroke_width(2))))
                .map_err(err)?
                .label(name)
                .legend(legend_line(colour));
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight, 12)?;

        let top_val =
            log.validation.iter().filter(|v| v.1.is_finite()).fold(10.0f64, |m, v| m.max(v.1))
                * 1.1;
        let mut chart = ChartBuilder::on(&right)
            .caption("validation (held-out motions, full pipeline)", ("sans-serif", 15).into_font())
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(52)
            .right_y_label_area_size(52)
            .build_cartesian_2d(0u64..last, 0.0..top_val)
            .map_err(err)?
            .set_secondary_coord(0u64..last, 0.0..100.0);
        chart
            .configure_mesh()
            .x_desc("step")
            .y_desc("MPJPE, mm")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        chart
            .configure_secondary_axes()
            .y_desc("found within 500 mm, %")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        let blue = RGBColor(31, 119, 180);
        let green = RGBColor(44, 160, 44);
        let mpjpe: Vec<(u64, f64)> =
            log.validation.iter().filter(|v| v.1.is_finite()).map(|v| (v.0, v.1)).collect();
        let recall: Vec<(u64, f64)> = log.validation.iter().map(|v| (v.0, 100.0 * v.2)).collect();
        chart
            .draw_series(std::iter::once(PathElement::new(mpjpe.clone(), blue.stroke_width(2))))
            .map_err(err)?
            .label("MPJPE")
            .legend(legend_line(blue));
        chart.draw_series(mpjpe.iter().map(|&p| Circle::new(p, 3, blue.filled()))).map_err(err)?;
        chart
            .draw_secondary_series(std::iter::once(PathElement::new(recall, green.stroke_width(2))))
            .map_err(err)?
            .label("found")
            .legend(legend_line(green));
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight, 12)?;
        Ok(())
    })
}

/// One configuration's cost curves: milliseconds per frame against persons
/// (on 5 cameras) and against cameras (with 4 persons).
#[derive(Debug, Clone, Copy)]
pub struct CostSeries<'a> {
    pub label: &'a str,
    pub persons: &'a [(usize, f64)],
    pub cameras: &'a [(usize, f64)],
}

/// The colours of successive series.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Cost scaling as a 1100 x 450 PNG: milliseconds per frame against persons
/// (left) and against cameras (right), one line per series.
pub fn cost_curves_png<'a>(
    series: &[CostSeries<'a>],
    kernel: &str,
    path: &Path,
) -> Result<(), RenderError> {
    let (w, h) = (1100u32, 450u32);
    png(path, (w, h), |root| {
        let (left, right) = root.split_horizontally(w / 2);
        let panels = [
            (true, "persons in the frame (5 cameras)", &left),
            (false, "cameras in the rig (4 persons)", &right),
        ];
        for (persons, label, area) in panels {
            let points_of = |s: &CostSeries<'a>| if persons { s.persons } else { s.cameras };
            let all = series.iter().flat_map(|s| points_of(s).iter());
            let x_max = all.clone().map(|p| p.0).max().unwrap_or(1) as f64;
            let y_max = all.map(|p| p.1).fold(0.0, f64::max).max(1e-3) * 1.15;
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("ms per frame, one frame at a time ({kernel})"),
                    ("sans-serif", 15).into_font(),
                )
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(52)
                .build_cartesian_2d(0.0..x_max + 1.0, 0.0..y_max)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(label)
                .y_desc("ms per frame")
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(err)?;
            for (s, colour) in series.iter().zip(PALETTE.iter().cycle()) {
                let line: Vec<(f64, f64)> =
                    points_of(s).iter().map(|&(x, y)| (x as f64, y)).collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        line.clone(),
                        colour.stroke_width(2),
                    )))
                    .map_err(err)?
                    .label(s.label)
                    .legend(legend_line(*colour));
                chart
                    .draw_series(line.into_iter().map(|p| Circle::new(p, 4, colour.filled())))
                    .map_err(err)?;
            }
            if series.len() > 1 {
                draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 12)?;
            }
        }
        Ok(())
    })
}

/// One cell of the scaling table: cameras, people, milliseconds per frame
/// one frame at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalePoint {
    pub cameras: usize,
    pub people: usize,
    pub ms: f64,
}

/// The scaling table as a 1100 x 450 PNG, both axes logarithmic: ms per
/// frame against cameras (left, one line per number of people) and against
/// people (right, one line per number of cameras), `cpu` named in the title.
pub fn scale_png(points: &[ScalePoint], cpu: &str, path: &Path) -> Result<(), RenderError> {
    let (w, h) = (1100u32, 450u32);
    let mut cameras: Vec<usize> = points.iter().map(|p| p.cameras).collect();
    let mut people: Vec<usize> = points.iter().map(|p| p.people).collect();
    for v in [&mut cameras, &mut people] {
        v.sort_unstable();
        v.dedup();
    }
    let ms = points.iter().map(|p| p.ms).filter(|m| *m > 0.0);
    let (lo, hi) = ms.fold((f64::INFINITY, 0.0f64), |(a, b), m| (a.min(m), b.max(m)));
    let (lo, hi) = if lo.is_finite() { (lo / 1.5, hi * 1.5) } else { (0.1, 10.0) };
    png(path, (w, h), |root| {
        let (left, right) = root.split_horizontally(w / 2);
        // (x axis: cameras?, the lines' values, the area)
        let panels = [(true, &people, &left), (false, &cameras, &right)];
        for (by_cameras, lines, area) in panels {
            let xs = if by_cameras { &cameras } else { &people };
            let (x_lo, x_hi) =
                (*xs.first().unwrap_or(&1) as f64 / 1.2, *xs.last().unwrap_or(&2) as f64 * 1.2);
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("ms per frame, one frame at a time ({cpu})"),
                    ("sans-serif", 14).into_font(),
                )
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d((x_lo..x_hi).log_scale(), (lo..hi).log_scale())
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(if by_cameras { "cameras" } else { "people" })
                .y_desc("ms per frame")
                .x_labels(6)
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_label_formatter(&|y| format!("{y}"))
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(err)?;
            for (&n, colour) in lines.iter().zip(PALETTE.iter().cycle()) {
                let line: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| if by_cameras { p.people == n } else { p.cameras == n })
                    .map(|p| ((if by_cameras { p.cameras } else { p.people }) as f64, p.ms))
                    .collect();
                let label = if by_cameras { format!("{n} people") } else { format!("{n} cameras") };
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        line.clone(),
                        colour.stroke_width(2),
                    )))
                    .map_err(err)?
                    .label(label)
                    .legend(legend_line(*colour));
                chart
                    .draw_series(line.into_iter().map(|p| Circle::new(p, 4, colour.filled())))
                    .map_err(err)?;
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 11)?;
        }
        Ok(())
    })
}

/// One network variant measured: its speed and its error on one test set.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedAccuracy {
    /// The variant, as the legend and its label name it.
    pub variant: String,
    /// The test set (one line per set).
    pub set: String,
    pub frames_per_s: f64,
    pub mpjpe_mm: f64,
}

/// Accuracy against speed as an 800 x 500 PNG: MPJPE (mm) against frames per
/// second, one line per test set through its variants (in the order given),
/// each variant named above its highest point.
pub fn speed_accuracy_png(
    points: &[SpeedAccuracy],
    title: &str,
    path: &Path,
) -> Result<(), RenderError> {
    let mut sets: Vec<&str> = Vec::new();
    for p in points {
        if !sets.contains(&p.set.as_str()) {
            sets.push(&p.set);
        }
    }
    let x_max = points.iter().map(|p| p.frames_per_s).fold(0.0, f64::max).max(1.0) * 1.15;
    let y_max = points.iter().map(|p| p.mpjpe_mm).fold(0.0, f64::max).max(1.0) * 1.2;
    png(path, (800, 500), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 15).into_font())
            .margin(14)
            .x_label_area_size(38)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("frames per second, one frame at a time")
            .y_desc("MPJPE (mm)")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        for (set, colour) in sets.iter().zip(PALETTE.iter().cycle()) {
            let mine: Vec<&SpeedAccuracy> = points.iter().filter(|p| p.set == *set).collect();
            let line: Vec<(f64, f64)> = mine.iter().map(|p| (p.frames_per_s, p.mpjpe_mm)).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    line.clone(),
                    colour.stroke_width(2),
                )))
                .map_err(err)?
                .label(*set)
                .legend(legend_line(*colour));
            // Each variant is named once, above its highest point, so that
            // the names of close lines do not overlap.
            let named = |p: &SpeedAccuracy| {
                points
                    .iter()
                    .filter(|q| q.variant == p.variant)
                    .max_by(|a, b| a.mpjpe_mm.total_cmp(&b.mpjpe_mm))
                    .is_some_and(|top| top.set == p.set)
            };
            chart
                .draw_series(mine.iter().map(|p| {
                    let name = if named(p) { p.variant.clone() } else { String::new() };
                    EmptyElement::at((p.frames_per_s, p.mpjpe_mm))
                        + Circle::new((0, 0), 4, colour.filled())
                        + Text::new(name, (6, -14), ("sans-serif", 11).into_font())
                }))
                .map_err(err)?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight, 12)?;
        Ok(())
    })
}

/// Person-level depth recall as a 700 x 450 PNG: for each named method,
/// the fraction of detections whose person depth error is at most the
/// threshold, thresholds 0 to `max_mm`.
pub fn depth_recall_png(
    series: &[(String, Vec<f64>)],
    max_mm: f64,
    caption: &str,
    path: &Path,
) -> Result<(), RenderError> {
    let (w, h) = (700u32, 450u32);
    png(path, (w, h), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(caption, ("sans-serif", 15).into_font())
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..max_mm, 0.0..1.02)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("person depth error threshold (mm)")
            .y_desc("recall")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        for (i, (name, errors)) in series.iter().enumerate() {
            let points = cdf_points(errors, max_mm);
            // Past the palette: black, then greys, so that no two curves share a colour.
            let [r, g, b] = super::PALETTE.get(i).copied().unwrap_or_else(|| {
                let grey = (((i - super::PALETTE.len()) * 60) % 200) as u8;
                [grey, grey, grey]
            });
            let colour = RGBColor(r, g, b);
            chart
                .draw_series(std::iter::once(PathElement::new(points, colour.stroke_width(2))))
                .map_err(err)?
                .label(name.as_str())
                .legend(legend_line(colour));
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight, 12)?;
        Ok(())
    })
}

/// The empirical distribution of `values` up to `max` as a step line, one
/// step per value, drawn exactly.
fn cdf_points(values: &[f64], max: f64) -> Vec<(f64, f64)> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len().max(1) as f64;
    let mut points = vec![(0.0, 0.0)];
    for (k, &e) in sorted.iter().enumerate().take_while(|(_, e)| **e <= max) {
        points.push((e, k as f64 / n));
        points.push((e, (k + 1) as f64 / n));
    }
    let last = points.last().map_or(0.0, |p| p.1);
    points.push((max, last));
    points
}

/// A detector error model against the real detections it describes, as a
/// grid of panels (4 per row, 300 x 260 each): per joint group, the share of
/// keypoints within each error (percent of the person's size), real and
/// sampled from the model.
pub fn detector_errors_png(
    panels: &[(String, Vec<f64>, Vec<f64>)],
    max_percent: f64,
    caption: &str,
    path: &Path,
) -> Result<(), RenderError> {
    let columns = 4usize;
    let rows = panels.len().div_ceil(columns).max(1);
    let (pw, ph) = (300u32, 260u32);
    let (w, h) = (pw * columns as u32, ph * rows as u32 + 30);
    png(path, (w, h), |root| {
        let (title, grid) = root.split_vertically(30);
        title
            .draw_text(caption, &("sans-serif", 16).into_font().color(&BLACK), (10, 8))
            .map_err(err)?;
        let areas = grid.split_evenly((rows, columns));
        for ((name, real, sampled), area) in panels.iter().zip(&areas) {
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{name} ({} real)", real.len()), ("sans-serif", 13).into_font())
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(36)
                .build_cartesian_2d(0.0..max_percent, 0.0..1.02)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("error, % of person size")
                .label_style(("sans-serif", 10))
                .draw()
                .map_err(err)?;
            let [r, g, b] = super::PALETTE[0];
            let real_colour = RGBColor(r, g, b);
            let [r, g, b] = super::PALETTE[1];
            let sampled_colour = RGBColor(r, g, b);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    cdf_points(real, max_percent),
                    real_colour.stroke_width(2),
                )))
                .map_err(err)?
                .label("real, held out")
                .legend(legend_line(real_colour));
            chart
                .draw_series(std::iter::once(PathElement::new(
                    cdf_points(sampled, max_percent),
                    sampled_colour.stroke_width(2),
                )))
                .map_err(err)?
                .label("sampled")
                .legend(legend_line(sampled_colour));
            draw_legend(&mut chart, SeriesLabelPosition::LowerRight, 10)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logs_read_and_draw() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("log.csv");
        let mut text =
            String::from("step,person_loss_mm,relative_loss_mm,val_mpjpe_mm,val_recall_500\n");
        for s in 1..=40u64 {
            let val = match s {
                20 => "NaN,0".to_string(),
                _ if s % 10 == 0 => format!("{:.1},0.9", 100.0 / s as f64),
                _ => ",".into(),
            };
            text.push_str(&format!("{s},{},{},{val}\n", 500.0 / s as f64, 50.0 / s as f64));
        }
        std::fs::write(&csv, text).unwrap();
        let log = read_training_log(&csv).unwrap();
        assert_eq!(log.losses.len(), 40);
        assert_eq!(log.validation.len(), 4);
        assert_eq!(log.validation[0], (10, 10.0, 0.9));
        assert!(log.validation[1].1.is_nan() && log.validation[1].2 == 0.0);
        let png = dir.path().join("log.png");
        training_curves_png(&log, "test", &png).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);

        std::fs::write(&csv, "step,a,b,c,d\n1,2,x,,\n").unwrap();
        let e = read_training_log(&csv).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("'x'"), "{e}");
    }

    #[test]
    fn running_mean_is_over_the_window() {
        assert_eq!(running_mean(&[2.0, 4.0, 6.0, 8.0], 2), vec![2.0, 3.0, 5.0, 7.0]);
    }

    #[test]
    fn depth_recall_draws() {
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("recall.png");
        let series =
            vec![("a".to_string(), vec![5.0, 20.0, 80.0, 900.0]), ("b".to_string(), Vec::new())];
        depth_recall_png(&series, 500.0, "test", &png).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    }

    #[test]
    fn cost_curves_and_speed_against_accuracy_draw() {
        let dir = tempfile::tempdir().unwrap();
        let costs = dir.path().join("costs.png");
        let (p, c) = ([(1, 2.0), (4, 7.5)], [(2, 1.0), (5, 3.0)]);
        let series = [
            CostSeries { label: "default", persons: &p, cameras: &c },
            CostSeries { label: "--fast", persons: &p[..1], cameras: &c[..1] },
        ];
        cost_curves_png(&series, "avx2", &costs).unwrap();
        assert!(std::fs::metadata(&costs).unwrap().len() > 1000);
        let png = dir.path().join("speed.png");
        let point = |variant: &str, set: &str, frames_per_s, mpjpe_mm| SpeedAccuracy {
            variant: variant.into(),
            set: set.into(),
            frames_per_s,
            mpjpe_mm,
        };
        let points = [point("128", "1 px", 50.0, 9.6), point("64", "1 px", 150.0, 9.5)];
        speed_accuracy_png(&points, "test", &png).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        let csv = dir.path().join("points.csv");
        std::fs::write(
            &csv,
            "variant,set,frames_per_s,mpjpe_mm\n128,1 px,50,9.6\n64,1 px,150,9.5\n",
        )
        .unwrap();
        assert_eq!(read_speed_accuracy(&csv).unwrap(), points);
        std::fs::write(&csv, "variant,set,frames_per_s,mpjpe_mm\n128,1 px,fast,9.6\n").unwrap();
        let e = read_speed_accuracy(&csv).unwrap_err().to_string();
        assert!(e.contains("points.csv") && e.contains("line 2") && e.contains("'fast'"), "{e}");
    }
}
