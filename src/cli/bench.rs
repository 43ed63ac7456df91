//! `sweeppose bench`: speed of the inference engine per kernel, and of whole
//! frames, measured here and now by `sweeppose_eval::speed` (which says what
//! each figure measures); printed as tables or, with `--json`, as the
//! serialised `speed::SpeedReport`.

use super::args::load_model;
use super::output::{Output, print_report};
use std::path::PathBuf;
use sweeppose_core::Options;
use sweeppose_core::nets::{Engine, Kernel};
use sweeppose_eval::demo::DEMO_MODEL;
use sweeppose_eval::speed::{
    FastFigures, Scenes, SpeedReport, check_model, curves, frame_ms, measure, scene_figures,
};

#[derive(clap::Args)]
pub struct Args {
    /// One JSON object on stdout instead of tables.
    #[arg(long)]
    json: bool,
    /// Kernels to measure (default: every one this CPU has).
    #[arg(long, value_delimiter = ',')]
    kernels: Vec<String>,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
    /// Also measure the cost against persons (1-16) and cameras (2-16) with
    /// the default kernel, print the table and draw it as this PNG.
    #[arg(long)]
    curves: Option<PathBuf>,
    /// A model file (default: the built-in Shelf model; speed does not
    /// depend on the weights).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Only time one frame of CAMERAS cameras in a ring and PERSONS people,
    /// and print the process's peak memory (run it alone to read that).
    #[arg(long, value_name = "CAMERAS,PERSONS", value_parser = parse_frame)]
    frame: Option<(usize, usize)>,
    /// Only the scaling table: synthetic scenes on 2 to 31 cameras of the CMU
    /// Panoptic dome with 1 to 16 people, the default settings, frames per
    /// second one at a time and batched, memory and accuracy per cell.
    #[arg(long)]
    scale: bool,
    /// The rig the scaling table takes its cameras from (all its HD cameras).
    #[arg(
        long,
        default_value = "../shared/data/panoptic/160906_band1/calibration_160906_band1.json"
    )]
    scale_calibration: PathBuf,
    /// Frames per cell of the scaling table.
    #[arg(long, default_value_t = 20)]
    scale_frames: usize,
    /// Draw the scaling table's cost against cameras and people as this PNG.
    #[arg(long)]
    scale_png: Option<PathBuf>,
    /// The scaling table with these options on top of the defaults: a JSON
    /// object of the method's options (the Python keywords, as in an
    /// `--options` file), e.g. '{"reference_views": 8}'.
    #[arg(long, value_name = "JSON")]
    scale_options: Option<String>,
    /// Only these cells of the scaling table, as CAMERAS,PEOPLE (repeat or
    /// separate by ';'): e.g. '31,8;5,8'.
    #[arg(long, value_name = "CAMERAS,PEOPLE", value_delimiter = ';', value_parser = parse_cell)]
    scale_cells: Vec<(usize, usize)>,
    /// Write the scenes of `--scale-cells` instead of timing them: per cell a
    /// folder `C-cameras-P-people` under this one, with its rig
    /// (`calibration.toml`, Pose2Sim), detections (`detections.jsonl`, the
    /// input of `infer` and `stream`) and the people's true joints
    /// (`truth.jsonl`, the pose JSON Lines `infer` writes, COCO-17 mm; each
    /// person's `track_id` is who it is).
    #[arg(long, value_name = "DIR", requires = "scale_cells")]
    scale_write: Option<PathBuf>,
    /// The fitted detector model the scaling table's scenes are seen with.
    #[arg(long, default_value = "models/detector-noise.json")]
    detector: PathBuf,
}

fn parse_cell(s: &str) -> Result<(usize, usize), String> {
    let (c, p) = s.split_once(',').ok_or_else(|| format!("'{s}' is not CAMERAS,PEOPLE"))?;
    let c: usize = c.trim().parse().map_err(|_| format!("'{c}' is not a camera count"))?;
    let p: usize = p.trim().parse().map_err(|_| format!("'{p}' is not a people count"))?;
    Ok((c, p))
}

fn parse_frame(s: &str) -> Result<(usize, usize), String> {
    let (c, p) = s.split_once(',').ok_or_else(|| format!("'{s}' is not CAMERAS,PERSONS"))?;
    let c: usize = c.trim().parse().map_err(|_| format!("'{c}' is not a camera count"))?;
    let p: usize = p.trim().parse().map_err(|_| format!("'{p}' is not a person count"))?;
    if (2..=64).contains(&c) && (1..=64).contains(&p) {
        Ok((c, p))
    } else {
        Err("cameras must be 2-64 and persons 1-64".into())
    }
}

use sweeppose_eval::speed::scale::peak_rss_mib;

/// `--scale`: every cell of cameras x people on the Panoptic dome, with the
/// library's default options.
fn run_scale(args: &Args, out: Output) -> anyhow::Result<()> {
    use sweeppose_eval::speed::scale::{SCALE_CAMERAS, SCALE_PEOPLE, scale};
    use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
    anyhow::ensure!(args.scale_frames > 0, "--scale-frames must be at least 1");
    let all_hd: Vec<String> = (0..31).map(|i| format!("00_{i:02}")).collect();
    let options = CalibrationOptions { panoptic_cameras: all_hd, ..CalibrationOptions::default() };
    let rig = read_calibration(&args.scale_calibration, &options)?.rig;
    let model = sweeppose_eval::detector_fit::read_model(&args.detector)?;
    let observation = sweeppose_core::synth::scene::SceneConfig {
        detector: Some(std::sync::Arc::new(model)),
        ..Default::default()
    };
    let clips = super::builtin::clips()?;
    let name = args.scale_calibration.file_name().map_or_else(
        || args.scale_calibration.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let options: Options = match &args.scale_options {
        Some(json) => {
            serde_json::from_str(json).map_err(|e| anyhow::anyhow!("--scale-options: {e}"))?
        }
        None => Options::default(),
    };
    if let Some(dir) = &args.scale_write {
        use sweeppose_eval::speed::scale::cell_scenes;
        for &(c, p) in &args.scale_cells {
            cell_scenes(&rig, &clips, &observation, args.scale_frames, &[c], &[p], 1, &mut |s| {
                let folder = dir.join(format!("{}-cameras-{}-people", s.cameras, s.people));
                write_scene(&folder, &s.rig, &s.detections, &s.truth)
                    .map_err(|e| sweeppose_eval::speed::scale::ScaleError::Write(e.to_string()))?;
                out.note(&format!("wrote {}", folder.display()));
                Ok(())
            })?;
        }
        return Ok(());
    }
    // Cell by cell, each with the seed and people the whole table gives it
    // (people outer, as the table's JSON lists them).
    let cells: Vec<(usize, usize)> = if args.scale_cells.is_empty() {
        SCALE_PEOPLE.iter().flat_map(|&p| SCALE_CAMERAS.iter().map(move |&c| (c, p))).collect()
    } else {
        args.scale_cells.clone()
    };
    let bar = out.progress(cells.len() as u64, "scale");
    let mut whole: Option<sweeppose_eval::speed::scale::ScaleReport> = None;
    for &(c, p) in &cells {
        let one = scale(
            &rig,
            &name,
            &clips,
            &observation,
            &options,
            args.scale_frames,
            &[c],
            &[p],
            1,
            &mut |_| bar.inc(1),
        )?;
        match &mut whole {
            Some(w) => w.cells.extend(one.cells),
            None => whole = Some(one),
        }
    }
    bar.finish_and_clear();
    let report = whole.ok_or_else(|| anyhow::anyhow!("--scale-cells: no cell given"))?;
    if let Some(path) = &args.scale_png {
        let points: Vec<_> = report
            .cells
            .iter()
            .map(|c| sweeppose_render::curves::ScalePoint {
                cameras: c.cameras,
                people: c.people,
                ms: 1000.0 / c.fps_stream,
            })
            .collect();
        sweeppose_render::curves::scale_png(&points, &report.cpu.describe(), path)?;
        out.note(&format!("wrote {}", path.display()));
    }
    print_report(&report, args.json)
}

/// One cell's rig and detections, as `infer` and `stream` read them.
fn write_scene(
    folder: &std::path::Path,
    rig: &sweeppose_core::Rig,
    detections: &[sweeppose_core::Frame],
    truth: &[Vec<sweeppose_core::pose::Joints>],
) -> anyhow::Result<()> {
    use anyhow::Context;
    std::fs::create_dir_all(folder).with_context(|| format!("creating {}", folder.display()))?;
    sweeppose_io::calibration::write_calibration(
        &folder.join("calibration.toml"),
        rig,
        sweeppose_io::calibration::CalibrationFormat::Auto,
    )?;
    let path = folder.join("detections.jsonl");
    let file =
        std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    sweeppose_io::detections::jsonl::write(&mut out, rig, detections)
        .and_then(|()| std::io::Write::flush(&mut out))
        .with_context(|| format!("writing {}", path.display()))?;
    let frames: Vec<sweeppose_core::Frame3d> = truth
        .iter()
        .zip(detections)
        .map(|(people, f)| sweeppose_core::Frame3d {
            number: f.number,
            poses: people
                .iter()
                .enumerate()
                .map(|(who, joints)| sweeppose_core::Pose3d::certain(joints, Some(who as u64)))
                .collect(),
        })
        .collect();
    let path = folder.join("truth.jsonl");
    sweeppose_io::output::write_poses(
        &path,
        sweeppose_io::output::OutputFormat::Jsonl,
        Default::default(),
        &frames,
        sweeppose_core::Skeleton::Coco17,
    )
    .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn kernels(args: &Args) -> anyhow::Result<Vec<Kernel>> {
    if args.kernels.is_empty() {
        return Ok(Kernel::available());
    }
    args.kernels
        .iter()
        .map(|name| {
            let k = Kernel::from_name(name).ok_or_else(|| {
                anyhow::anyhow!(
                    "unknown kernel '{name}' (kernels: {})",
                    Kernel::ALL.map(|k| k.name()).join(", ")
                )
            })?;
            anyhow::ensure!(k.is_available(), "this CPU cannot run the {name} kernel");
            Ok(k)
        })
        .collect()
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    anyhow::ensure!(args.seconds > 0.0 && args.seconds.is_finite(), "--seconds must be positive");
    let model = match &args.model {
        Some(p) => load_model(p)?,
        None => load_model(DEMO_MODEL.as_ref())?,
    };
    check_model(&model)?;
    let default = Options::default().resolve_kernel()?;
    if args.scale {
        return run_scale(&args, out);
    }
    if let Some((cameras, persons)) = args.frame {
        let before = peak_rss_mib();
        let ms = frame_ms(&Engine::new(&model, default)?, &model, cameras, persons, args.seconds)?;
        let peak = peak_rss_mib();
        let mib = |m: Option<f64>| m.map_or("unknown".into(), |m| format!("{m:.1} MiB"));
        println!(
            "{cameras} cameras, {persons} persons, {} kernel: {ms:.2} ms per frame; peak resident memory {} (before the frame: {})",
            default.name(),
            mib(peak),
            mib(before)
        );
        return Ok(());
    }
    let scenes = Scenes::builtin()?;
    let mut figures = Vec::new();
    for kernel in kernels(&args)? {
        out.note(&format!("bench: measuring the {} kernel", kernel.name()));
        figures.push(measure(&model, kernel, &scenes, args.seconds)?);
    }
    // The fast preset: the model's `-fast` variant (the built-in Shelf
    // model's when none is given), with the default kernel.
    let fast_model = {
        let given = args.model.clone().unwrap_or_else(|| DEMO_MODEL.into());
        let method = Options { model: Some(given), fast: true, ..Options::default() };
        match method.model_path() {
            Ok(Some(path)) => Some((path.display().to_string(), load_model(&path)?)),
            _ => {
                out.note("bench: no fast variant of this model, so no fast preset figures");
                None
            }
        }
    };
    let mut fast = match &fast_model {
        Some((name, m)) => {
            out.note(&format!(
                "bench: the fast preset ({name}) with the {} kernel",
                default.name()
            ));
            let (shelf, campus) =
                scene_figures(&Engine::new(m, default)?, m, &scenes, args.seconds)?;
            Some(FastFigures { model: name.clone(), shelf, campus, curves: None })
        }
        None => None,
    };
    let curves = match &args.curves {
        Some(path) => {
            out.note(&format!("bench: cost curves with the {} kernel", default.name()));
            let c = curves(&Engine::new(&model, default)?, &model, args.seconds)?;
            let fast_curves = match (&fast_model, &mut fast) {
                (Some((_, m)), Some(f)) => {
                    f.curves = Some(curves(&Engine::new(m, default)?, m, args.seconds)?);
                    f.curves.as_ref()
                }
                _ => None,
            };
            let mut series = vec![sweeppose_render::curves::CostSeries {
                label: "default",
                persons: &c.persons,
                cameras: &c.cameras,
            }];
            if let Some(fc) = fast_curves {
                series.push(sweeppose_render::curves::CostSeries {
                    label: "--fast",
                    persons: &fc.persons,
                    cameras: &fc.cameras,
                });
            }
            sweeppose_render::curves::cost_curves_png(&series, default.name(), path)?;
            out.note(&format!("wrote {}", path.display()));
            Some(c)
        }
        None => None,
    };
    let cpu = sweeppose_eval::cpu::Cpu::this_machine();
    let report = SpeedReport { cpu, kernel: default.name(), kernels: figures, curves, fast };
    print_report(&report, args.json)
}
