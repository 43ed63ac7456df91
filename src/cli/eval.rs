//! `sweeppose eval`: the benchmark tables.

use super::{CalibrationArgs, MethodArgs, Output};
use anyhow::bail;
use std::path::PathBuf;
use sweeppose_core::synth::scene::SceneConfig;
use sweeppose_eval::benchmark::{EVALUATED_ACTORS, read_actors_gt};
use sweeppose_eval::pcp::{Dataset, evaluate};
use sweeppose_eval::synthetic::{SyntheticScore, test_set};
use sweeppose_io::calibration::read_calibration;
use sweeppose_io::mocap::pool::build_pools;
use sweeppose_io::mocap::read_motion_dir;
use sweeppose_io::output::jsonl::read_poses;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Score a predictions file (JSON Lines) against Shelf/Campus ground truth.
    Pcp(PcpArgs),
    /// Score a method on synthetic scenes of held-out MoCap people in a rig.
    Synthetic(Box<SyntheticArgs>),
    /// Compare a poses file with a reference TRC file (e.g. Pose2Sim's triangulation).
    Trc(TrcArgs),
    /// Run a method on Campus as downloaded (a folder) and print its PCP table.
    Campus(Box<BenchmarkArgs>),
    /// Run a method on Shelf as downloaded (a folder) and print its PCP table.
    Shelf(Box<BenchmarkArgs>),
    /// Run a method on a CMU Panoptic sequence (projected ground truth plus
    /// noise as detections) and print AP, MPJPE and recall.
    Panoptic(Box<super::eval_panoptic::PanopticArgs>),
    /// How often the person depth (the first stage) lands within a threshold
    /// of the truth, per model, on synthetic scenes; a table and a PNG curve.
    DepthRecall(Box<super::eval_depth::DepthRecallArgs>),
}

#[derive(clap::Args)]
struct TrcArgs {
    /// Predictions, sweeppose JSON Lines.
    #[arg(long)]
    pred: PathBuf,
    /// The reference, one person's markers (OpenPose/Pose2Sim or COCO-17 names).
    #[arg(long)]
    reference: PathBuf,
    /// The TRC is in Pose2Sim's Y-up axes: (X, Y, Z) = world (y, z, x).
    #[arg(long)]
    y_up: bool,
    /// Frame number of TRC row `Frame#` is `Frame#` + this (Pose2Sim: -1).
    #[arg(long, default_value_t = -1, allow_hyphen_values = true)]
    frame_offset: i64,
}

#[derive(clap::Args)]
struct BenchmarkArgs {
    /// The dataset folder: calibration_<name>.json, actorsGT.mat and the
    /// detections (pred_<name>_maskrcnn_hrnet_coco.pkl, or .json).
    #[arg(long)]
    data: PathBuf,
    /// Detections to use instead of the folder's.
    #[arg(long)]
    detections: Option<PathBuf>,
    #[command(flatten)]
    method: MethodArgs,
    /// Frames A..B instead of the protocol's test frames.
    #[arg(long, value_parser = super::detections::parse_range)]
    frames: Option<std::ops::RangeInclusive<u64>>,
    /// Also write the poses (JSON Lines).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Synthetic scenes of held-out MoCap people in a rig (shared by the
/// commands that score on them).
#[derive(clap::Args)]
pub(super) struct SceneArgs {
    /// The rig to place people in.
    #[arg(long)]
    calibration: PathBuf,
    #[command(flatten)]
    calib: CalibrationArgs,
    /// MoCap folders, searched recursively.
    #[arg(long, required = true, num_args = 1..)]
    mocap: Vec<PathBuf>,
    /// Use only motions whose name contains one of these (the ones held out of
    /// training); without it every motion is used.
    #[arg(long, num_args = 1..)]
    hold_out: Vec<String>,
    #[arg(long, default_value_t = 200)]
    frames: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// People per scene, MIN..MAX.
    #[arg(long, default_value = "1..5", value_parser = super::detections::parse_range)]
    persons: std::ops::RangeInclusive<u64>,
    /// Floor rectangle people stand in, X0..X1,Y0..Y1 in world mm (default:
    /// the area the rig sees with two cameras).
    #[arg(long, value_parser = super::parse_region)]
    region: Option<sweeppose_core::synth::scene::GroundRegion>,
    /// 2D noise, pixels per axis.
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// Add the training's detector failures (missed joints and people, swaps,
    /// false positives) to the noise.
    #[arg(long)]
    detector_failures: bool,
    /// Poses kept per second of motion.
    #[arg(long, default_value_t = 10.0)]
    pose_rate: f64,
    /// Use only these cameras of the rig (names, comma separated).
    #[arg(long, value_delimiter = ',')]
    cameras: Vec<String>,
}

#[derive(clap::Args)]
struct SyntheticArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    method: MethodArgs,
    /// Also run the model on this engine kernel (e.g. avx512bf16) and report
    /// how far its per-view joints move from the default kernel's.
    #[arg(long)]
    compare_kernel: Option<String>,
}

#[derive(clap::Args)]
struct PcpArgs {
    /// shelf or campus (decides the head rule and the test frames).
    #[arg(long)]
    dataset: Dataset,
    /// actorsGT.mat.
    #[arg(long)]
    gt: PathBuf,
    /// Predictions, sweeppose JSON Lines.
    #[arg(long)]
    pred: PathBuf,
    /// Frames A..B instead of the protocol's test frames.
    #[arg(long, value_parser = super::detections::parse_range)]
    frames: Option<std::ops::RangeInclusive<u64>>,
}

/// The rig (cut to `--cameras`) and the seeded test set the scene
/// arguments describe.
pub(super) fn scene_set(
    a: &SceneArgs,
    out: Output,
) -> anyhow::Result<(sweeppose_core::rig::Rig, Vec<sweeppose_eval::synthetic::SyntheticFrame>)> {
    if a.frames == 0 {
        bail!("--frames must be positive");
    }
    if !(a.noise >= 0.0 && a.noise.is_finite()) {
        bail!("--noise must be a non-negative number of pixels");
    }
    let mut cal = read_calibration(&a.calibration, &a.calib.options())?;
    if !a.cameras.is_empty() {
        let mut kept = Vec::with_capacity(a.cameras.len());
        for name in &a.cameras {
            let Some(i) = cal.rig.camera_index(name) else {
                bail!(
                    "--cameras: {} has no camera \"{name}\" (it has {})",
                    a.calibration.display(),
                    cal.rig.names().join(", ")
                );
            };
            kept.push(cal.rig.cameras[i].clone());
        }
        cal.rig = sweeppose_core::rig::Rig::new(kept);
    }
    let mut motions = Vec::new();
    for dir in &a.mocap {
        motions.extend(read_motion_dir(dir)?);
    }
    let pools = build_pools(&motions, &a.hold_out, a.pose_rate);
    let (pool, names) = if a.hold_out.is_empty() {
        (&pools.train, &pools.train_motions)
    } else {
        (&pools.validation, &pools.validation_motions)
    };
    if pool.is_empty() {
        bail!(
            "no usable pose in the MoCap given{}",
            if a.hold_out.is_empty() { "" } else { " matching --hold-out" }
        );
    }
    out.note(&format!(
        "test poses: {} from {} motions ({})",
        pool.len(),
        names.len(),
        names.join(", ")
    ));
    let base = if a.detector_failures {
        SceneConfig::default()
    } else {
        SceneConfig {
            missed_joint_rate: 0.0,
            missed_person_rate: 0.0,
            swap_rate: 0.0,
            false_positives: 0.0,
            ..SceneConfig::default()
        }
    };
    let scene = SceneConfig {
        persons: [*a.persons.start() as usize, *a.persons.end() as usize],
        noise_px: a.noise,
        region: a.region,
        ..base
    };
    let set = test_set(&cal.rig, pool, &scene, a.frames, a.seed)?;
    Ok((cal.rig, set))
}

/// The name `--calibration` (and `--cameras`) give the rig in tables.
fn rig_name(a: &SceneArgs) -> String {
    let file = a
        .calibration
        .file_name()
        .map_or_else(|| a.calibration.display().to_string(), |n| n.to_string_lossy().into_owned());
    if a.cameras.is_empty() { file } else { format!("{file} [{}]", a.cameras.join(",")) }
}

fn run_synthetic(a: SyntheticArgs, out: Output) -> anyhow::Result<()> {
    if a.method.model.is_none() && !a.method.no_model && !a.method.triangulate {
        bail!("give --model FILE, --no-model (learning-free) or --triangulate (baseline)");
    }
    let method = super::method_name(&a.method);
    let (rig, set) = scene_set(&a.scene, out)?;
    let frames: Vec<_> = set.iter().map(|f| f.frame.clone()).collect();
    let (estimates, elapsed) = super::run_method(&a.method, &rig, &frames, out)?;
    let mut score = SyntheticScore::default();
    for (f, e) in set.iter().zip(&estimates) {
        score.add_frame(&f.people, &e.poses);
    }
    println!(
        "| rig | method | frames | people | MPJPE (mm) | found within 500 mm | PCP (%) | ghosts per frame | frames/s |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|");
    println!(
        "| {} | {} | {} | {} | {:.1} | {:.1} % | {:.1} | {:.2} | {:.1} |",
        rig_name(&a.scene),
        method,
        score.frames,
        score.people,
        score.mpjpe_mm(),
        100.0 * score.recall(),
        score.pcp_percent(),
        score.ghosts_per_frame(),
        score.frames as f64 / elapsed.max(1e-9)
    );
    if let Some(name) = &a.compare_kernel {
        let Some(path) = &a.method.model else {
            bail!("--compare-kernel compares a model's engine kernels; give --model");
        };
        compare_kernels(path, name, &a.method, &rig, &set)?;
    }
    Ok(())
}

/// Runs the test set through the model on the default kernel and on
/// `other`, and prints how far each per-view joint (before fusion) moved,
/// with both kernels' scores after fusion.
fn compare_kernels(
    path: &std::path::Path,
    other: &str,
    method: &super::MethodArgs,
    rig: &sweeppose_core::rig::Rig,
    set: &[sweeppose_eval::synthetic::SyntheticFrame],
) -> anyhow::Result<()> {
    use sweeppose_core::estimate::{Estimator, Workspace};
    use sweeppose_core::nets::{Engine, Kernel};
    let model = super::load_model(path)?;
    let base = super::kernel_from_env()?;
    let other = Kernel::from_name(other)
        .filter(|k| k.is_available())
        .ok_or_else(|| anyhow::anyhow!("--compare-kernel {other}: not a kernel this CPU has"))?;
    let config = method.config(rig)?;
    let a = Estimator::new(rig, config.clone(), Engine::new(&model, base)?)?.with_simd(base.simd());
    let b = Estimator::new(rig, config, Engine::new(&model, other)?)?.with_simd(other.simd());
    let (mut ws_a, mut ws_b) = (Workspace::default(), Workspace::default());
    let mut moves = Vec::new();
    let (mut score_a, mut score_b) = (SyntheticScore::default(), SyntheticScore::default());
    for f in set {
        let (va, vb) = (a.view_poses(&f.frame, &mut ws_a), b.view_poses(&f.frame, &mut ws_b));
        for (pa, pb) in va.iter().zip(&vb) {
            for (ka, kb) in pa.pose.keypoints.iter().zip(&pb.pose.keypoints) {
                if ka.confidence > 0.0 {
                    let d = ((ka.x - kb.x).powi(2) + (ka.y - kb.y).powi(2) + (ka.z - kb.z).powi(2))
                        .sqrt();
                    moves.push(d);
                }
            }
        }
        score_a.add_frame(&f.people, &a.estimate(&f.frame, &mut ws_a).poses);
        score_b.add_frame(&f.people, &b.estimate(&f.frame, &mut ws_b).poses);
    }
    println!();
    moves.sort_by(f64::total_cmp);
    let n = moves.len().max(1);
    let quantile = |q: f64| moves.get(((n - 1) as f64 * q) as usize).copied().unwrap_or(0.0);
    let over = moves.iter().filter(|d| **d > 0.5).count();
    println!(
        "| kernels | per-view joints | mean move (mm) | 99th / 99.9th percentile (mm) | max (mm) | over 0.5 mm | MPJPE (mm) | PCP (%) |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    println!(
        "| {} → {} | {} | {:.4} | {:.3} / {:.3} | {:.3} | {over} ({:.2} %) | {:.2} → {:.2} | {:.1} → {:.1} |",
        base.name(),
        other.name(),
        moves.len(),
        moves.iter().sum::<f64>() / n as f64,
        quantile(0.99),
        quantile(0.999),
        quantile(1.0),
        100.0 * over as f64 / n as f64,
        score_a.mpjpe_mm(),
        score_b.mpjpe_mm(),
        score_a.pcp_percent(),
        score_b.pcp_percent()
    );
    Ok(())
}

fn run_benchmark(dataset: Dataset, a: BenchmarkArgs, out: Output) -> anyhow::Result<()> {
    use sweeppose_io::detections::{DetectionOptions, read_detections};
    let name = dataset.name().to_lowercase();
    let calibration = a.data.join(format!("calibration_{name}.json"));
    let gt_path = a.data.join("actorsGT.mat");
    let detections = match &a.detections {
        Some(d) => d.clone(),
        None => {
            let stem = format!("pred_{name}_maskrcnn_hrnet_coco");
            let candidates =
                [".pkl", ".json", ".testframes.json"].map(|e| a.data.join(format!("{stem}{e}")));
            match candidates.iter().find(|p| p.is_file()) {
                Some(p) => p.clone(),
                None => bail!(
                    "{} holds no detections ({stem}.pkl or .json); give --detections",
                    a.data.display()
                ),
            }
        }
    };
    for p in [&calibration, &gt_path] {
        if !p.is_file() {
            bail!("{} is missing (expected in the dataset folder)", p.display());
        }
    }
    if a.method.model.is_none() && !a.method.no_model && !a.method.triangulate {
        bail!("give --model FILE, --no-model (learning-free) or --triangulate (baseline)");
    }
    let cal = read_calibration(&calibration, &Default::default())?;
    let gt = read_actors_gt(&gt_path)?;
    let ranges: Vec<(u64, u64)> = match &a.frames {
        Some(r) => vec![(*r.start(), *r.end())],
        None => dataset.test_frames().to_vec(),
    };
    let det = read_detections(&detections, &cal.rig, &DetectionOptions::default())?;
    let wanted = |n: u64| ranges.iter().any(|&(s, e)| (s..=e).contains(&n));
    let frames: Vec<_> = det.frames.into_iter().filter(|f| wanted(f.number)).collect();
    out.note(&format!(
        "{}: {} of the evaluated frames have detections in {}",
        dataset.name(),
        frames.len(),
        detections.display()
    ));
    let (poses, elapsed) = super::run_method(&a.method, &cal.rig, &frames, out)?;
    if let Some(path) = &a.out {
        let file = std::fs::File::create(path)
            .map_err(|e| anyhow::anyhow!("creating {}: {e}", path.display()))?;
        let mut w = sweeppose_io::output::jsonl::JsonlWriter::new(std::io::BufWriter::new(file));
        for f in &poses {
            sweeppose_io::output::PoseWriter::write_frame(
                &mut w,
                f,
                sweeppose_core::skeleton::Skeleton::Coco17,
            )?;
        }
        sweeppose_io::output::PoseWriter::finish(&mut w)?;
    }
    let report = evaluate(dataset, &gt, &poses, &ranges, EVALUATED_ACTORS);
    println!(
        "{} PCP (%), {} ({:.0} frames/s)\n",
        dataset.name(),
        super::method_name(&a.method),
        frames.len() as f64 / elapsed.max(1e-9)
    );
    print!("{}", report.to_markdown());
    Ok(())
}

fn run_trc(a: TrcArgs, out: Output) -> anyhow::Result<()> {
    use sweeppose_core::skeleton::coco17_index_of_marker;
    use sweeppose_io::output::trc::read_trc;
    let trc = read_trc(&a.reference)?;
    let pred = read_poses(&a.pred)?;
    let map: Vec<(usize, usize)> = trc
        .markers
        .iter()
        .enumerate()
        .filter_map(|(m, name)| coco17_index_of_marker(name).map(|c| (m, c)))
        .collect();
    if map.len() < 8 {
        bail!("{}: only {} markers name COCO-17 joints (need 8)", a.reference.display(), map.len());
    }
    out.note(&format!(
        "comparing {} joints: {}",
        map.len(),
        map.iter().map(|&(m, _)| trc.markers[m].as_str()).collect::<Vec<_>>().join(", ")
    ));
    let by_number: std::collections::HashMap<u64, &sweeppose_core::pose::Frame3d> =
        pred.iter().map(|f| (f.number, f)).collect();
    let (mut errors, mut unmatched) = (Vec::new(), 0usize);
    for (frame_no, points) in &trc.rows {
        let Some(number) = u64::try_from(*frame_no as i64 + a.frame_offset).ok() else { continue };
        let reference: Vec<(usize, [f64; 3])> = map
            .iter()
            .filter_map(|&(m, c)| {
                points[m].map(|p| (c, if a.y_up { [p[2], p[0], p[1]] } else { p }))
            })
            .collect();
        if reference.len() < 8 {
            continue;
        }
        let best = by_number
            .get(&number)
            .into_iter()
            .flat_map(|f| &f.poses)
            .filter_map(|p| {
                let e: Vec<f64> = reference
                    .iter()
                    .filter_map(|(c, r)| {
                        let k = p.keypoints.get(*c).filter(|k| k.confidence > 0.0)?;
                        Some(
                            ((k.x - r[0]).powi(2) + (k.y - r[1]).powi(2) + (k.z - r[2]).powi(2))
                                .sqrt(),
                        )
                    })
                    .collect();
                (e.len() >= 8).then(|| e.iter().sum::<f64>() / e.len() as f64)
            })
            .fold(None, |m: Option<f64>, e| Some(m.map_or(e, |m| m.min(e))));
        match best {
            Some(e) => errors.push(e),
            None => unmatched += 1,
        }
    }
    if errors.is_empty() {
        bail!(
            "no frame of {} has a pose in {} to compare (check --frame-offset and --y-up)",
            a.reference.display(),
            a.pred.display()
        );
    }
    errors.sort_by(f64::total_cmp);
    let q = |f: f64| errors[((errors.len() - 1) as f64 * f).round() as usize];
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let poses: usize = pred.iter().map(|f| f.poses.len()).sum();
    println!(
        "| reference | frames compared | frames without a pose | median (mm) | mean (mm) | p90 (mm) | poses per frame |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    println!(
        "| {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.2} |",
        a.reference.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        errors.len(),
        unmatched,
        q(0.5),
        mean,
        q(0.9),
        poses as f64 / pred.len().max(1) as f64
    );
    Ok(())
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    match args.what {
        What::Trc(a) => run_trc(a, out),
        What::Campus(a) => run_benchmark(Dataset::Campus, *a, out),
        What::Shelf(a) => run_benchmark(Dataset::Shelf, *a, out),
        What::Synthetic(a) => run_synthetic(*a, out),
        What::Panoptic(a) => super::eval_panoptic::run(*a, out),
        What::DepthRecall(a) => super::eval_depth::run(*a, out),
        What::Pcp(a) => {
            let gt = read_actors_gt(&a.gt)?;
            let pred = read_poses(&a.pred)?;
            let frames: Vec<(u64, u64)> = match &a.frames {
                Some(r) => vec![(*r.start(), *r.end())],
                None => a.dataset.test_frames().to_vec(),
            };
            let report = evaluate(a.dataset, &gt, &pred, &frames, EVALUATED_ACTORS);
            if report.frames_without_predictions > 0 {
                out.note(&format!(
                    "note: {} of {} evaluated frames have no line in {} (counted as no detection)",
                    report.frames_without_predictions,
                    report.frames,
                    a.pred.display()
                ));
            }
            println!("{} PCP (%)\n", a.dataset.name());
            print!("{}", report.to_markdown());
            Ok(())
        }
    }
}
