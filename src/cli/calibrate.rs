//! `sweeppose calibrate`: every camera's pose from the people the detections
//! see (intrinsics from `--calibration`, its extrinsics ignored), written as a
//! calibration file, with a JSON report. A rig whose residuals pass the limit
//! fails the command; the report is kept.

use super::args::{DetectionArgs, RigArgs};
use super::output::Output;
use anyhow::{Context, bail};
use std::path::PathBuf;
use sweeppose_calib::adjust::AdjustOptions;
use sweeppose_calib::align::{compare_rigs, transform_rig};
use sweeppose_calib::world::{DEFAULT_PERSON_HEIGHT_MM, ScaleSource};
use sweeppose_calib::{CalibrateOptions, calibrate, check};
use sweeppose_io::calibration::{CalibrationFormat, read_calibration, write_calibration};
use sweeppose_io::detections::read_detections;

#[derive(clap::Args)]
pub struct Args {
    /// The starting calibration: its intrinsics are used, its camera poses
    /// only with --refine.
    #[command(flatten)]
    rig: RigArgs,
    /// The 2D detections (any supported format) of people moving in the scene.
    #[arg(long)]
    detections: PathBuf,
    #[command(flatten)]
    input: DetectionArgs,
    /// The calibration to write: .toml (Pose2Sim), .json (VoxelPose), .yml or a
    /// folder (EasyMocap intri.yml + extri.yml).
    #[arg(long)]
    out: PathBuf,
    /// Also write the report (per camera residuals, warnings) as JSON.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Compare with this calibration (rotation and centre errors after a
    /// similarity alignment), printed and added to the report.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Also draw the rig found and the people it rests on (top and side
    /// views, as `render --rig`) to this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
    /// With --reference: also write the rig found moved into the reference's
    /// frame and scale by the alignment (to score poses against the
    /// reference's ground truth).
    #[arg(long, requires = "reference")]
    aligned_out: Option<PathBuf>,
    /// The people's mean body height, metres: sets the scale (default: adult
    /// proportions of a 1.70 m person).
    #[arg(long, conflicts_with = "distance")]
    person_height: Option<f64>,
    /// Exact scale from two cameras' distance: CAM_A CAM_B METRES.
    #[arg(long, num_args = 3, value_names = ["CAM_A", "CAM_B", "METRES"])]
    distance: Option<Vec<String>>,
    /// Joints below this detector confidence are not used.
    #[arg(long, default_value_t = CalibrateOptions::default().min_confidence)]
    min_confidence: f64,
    /// RANSAC hypotheses drawn per camera pair.
    #[arg(long, default_value_t = CalibrateOptions::default().hypotheses)]
    hypotheses: usize,
    /// Start from --calibration's camera poses (a roughly right board
    /// calibration) and keep its world frame and scale.
    #[arg(long, conflicts_with_all = ["person_height", "distance"])]
    refine: bool,
    /// Also solve each camera's frame offset against the first (cameras not
    /// started together), searched within this many frames either way, and
    /// solve the rig on the detections shifted by them (offsets in the report).
    #[arg(long, value_name = "MAX_FRAMES", num_args = 0..=1, default_missing_value = "10")]
    sync: Option<usize>,
    /// Also refine each camera's focal length (fx and fy by one factor) in
    /// the bundle adjustment; the principal point and distortion are kept.
    #[arg(long)]
    refine_focal: bool,
    /// Seed of the RANSAC draws.
    #[arg(long, default_value_t = CalibrateOptions::default().seed)]
    seed: u64,
}

impl Args {
    fn options(&self, rig: &sweeppose_core::rig::Rig) -> anyhow::Result<CalibrateOptions> {
        let scale = match (&self.distance, self.person_height) {
            (Some(d), _) => {
                let index = |name: &str| {
                    rig.camera_index(name).with_context(|| {
                        format!(
                            "--distance: no camera '{name}' in the rig ({})",
                            rig.names().join(", ")
                        )
                    })
                };
                let metres: f64 =
                    d[2].parse().ok().filter(|m: &f64| m.is_finite() && *m > 0.0).with_context(
                        || format!("--distance: '{}' is not a positive length in metres", d[2]),
                    )?;
                let (a, b) = (index(&d[0])?, index(&d[1])?);
                if a == b {
                    bail!("--distance: the two cameras must differ");
                }
                ScaleSource::CameraDistance { a, b, distance_mm: metres * 1000.0 }
            }
            (None, Some(h)) => {
                if !(h.is_finite() && (0.5..=2.5).contains(&h)) {
                    bail!("--person-height {h}: give the height in metres (0.5 to 2.5)");
                }
                ScaleSource::Proportions { height_mm: h * 1000.0 }
            }
            (None, None) => ScaleSource::Proportions { height_mm: DEFAULT_PERSON_HEIGHT_MM },
        };
        if self.hypotheses == 0 {
            bail!("--hypotheses: give at least 1");
        }
        if !(0.0..1.0).contains(&self.min_confidence) {
            bail!("--min-confidence {}: give a value in [0, 1)", self.min_confidence);
        }
        Ok(CalibrateOptions {
            scale,
            min_confidence: self.min_confidence,
            seed: self.seed,
            hypotheses: self.hypotheses,
            refine: self.refine,
            sync_max_frames: self.sync,
            adjust: AdjustOptions {
                refine_focal: self.refine_focal,
                ..CalibrateOptions::default().adjust
            },
            ..CalibrateOptions::default()
        })
    }
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let cal = args.rig.read(out)?;
    let options = args.options(&cal.rig)?;
    let reference = match &args.reference {
        Some(path) => Some(read_calibration(path, &args.rig.calib.options())?.rig),
        None => None,
    };
    let det = read_detections(&args.detections, &cal.rig, &args.input.options())?;
    out.note(&format!(
        "calibrating {} cameras from {} frames ({} poses)",
        cal.rig.len(),
        det.frames.len(),
        det.frames.iter().map(|f| f.pose_count()).sum::<usize>()
    ));
    let started = std::time::Instant::now();
    let found = calibrate(&cal.rig, &det.frames, &options)
        .with_context(|| format!("calibrating from {}", args.detections.display()))?;
    out.note(&format!("solved in {:.1} s", started.elapsed().as_secs_f64()));

    let comparison = match &reference {
        Some(r) => Some(compare_rigs(&found.rig, r)?),
        None => None,
    };
    // The reference's own residuals on the same detections: a reference that
    // explains them worse than the rig found is not the truth about them.
    let reference_check = match &reference {
        Some(r) => Some(
            check(r, &det.frames, &options)
                .with_context(|| "checking the reference on the detections")?,
        ),
        None => None,
    };
    println!(
        "| camera | median px | p90 px | inlier joints | frames |{}",
        if comparison.is_some() {
            " rotation error ° | centre error mm | reference median px | reference p90 px |"
        } else {
            ""
        }
    );
    println!("|---|---|---|---|---|{}", if comparison.is_some() { "---|---|---|---|" } else { "" });
    for (i, c) in found.report.cameras.iter().enumerate() {
        let extra = comparison
            .as_ref()
            .and_then(|cmp| cmp.cameras.get(i))
            .zip(reference_check.as_ref().and_then(|r| r.cameras.get(i)))
            .map(|(e, r)| {
                format!(
                    " {:.3} | {:.1} | {:.2} | {:.2} |",
                    e.rotation_deg, e.center_mm, r.median_px, r.p90_px
                )
            })
            .unwrap_or_default();
        println!(
            "| {} | {:.2} | {:.2} | {}/{} | {} |{extra}",
            c.name, c.median_px, c.p90_px, c.inlier_joints, c.joints, c.frames
        );
    }
    if let Some(cmp) = &comparison {
        println!("scale against the reference: {:.4}", cmp.scale);
    }
    if args.sync.is_some() {
        let offsets: Vec<String> = found
            .report
            .cameras
            .iter()
            .map(|c| format!("{} {:+}", c.name, c.time_offset_frames))
            .collect();
        println!("frame offsets against the first camera: {}", offsets.join(", "));
    }
    if args.refine_focal {
        let focal: Vec<String> = found
            .report
            .cameras
            .iter()
            .zip(&found.rig.cameras)
            .map(|(c, cam)| {
                let sigma =
                    c.focal_sigma.map_or_else(String::new, |s| format!(" ±{:.2}", 100.0 * s));
                format!(
                    "{} {:.1} px ({:+.2}{sigma} %)",
                    c.name,
                    cam.fx,
                    100.0 * (c.focal_scale - 1.0)
                )
            })
            .collect();
        println!("focal lengths (fx) refined: {}", focal.join(", "));
    }
    println!("scale from {}", found.report.scale_from);
    for w in &found.report.warnings {
        out.note(&format!("warning: {w}"));
    }
    if let Some(path) = &args.report {
        let mut value = serde_json::to_value(&found.report)?;
        if let (Some(cmp), Some(map)) = (&comparison, value.as_object_mut()) {
            map.insert("reference".into(), serde_json::to_value(cmp)?);
            map.insert("reference_residuals".into(), serde_json::to_value(&reference_check)?);
        }
        let text = serde_json::to_string_pretty(&value)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
        out.note(&format!("wrote {}", path.display()));
    }
    if let Some(path) = &args.png {
        let options = sweeppose_render::rig::RigOptions::default();
        sweeppose_render::rig::rig_png(path, &found.rig, &found.people, &options)?;
        out.note(&format!("wrote {}", path.display()));
    }
    if let (Some(path), Some(cmp)) = (&args.aligned_out, &comparison) {
        let aligned = transform_rig(&found.rig, &cmp.similarity);
        let format = write_calibration(path, &aligned, CalibrationFormat::Auto)?;
        out.note(&format!("wrote {} ({format}, in the reference's frame)", path.display()));
    }
    found.report.check()?;
    // The error names the file already.
    let format = write_calibration(&args.out, &found.rig, CalibrationFormat::Auto)?;
    out.note(&format!("wrote {} ({format})", args.out.display()));
    Ok(())
}
