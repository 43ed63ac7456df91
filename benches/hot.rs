//! Criterion benches of the hot functions: the engine's networks per kernel,
//! one score volume, and one whole Shelf-like frame. `sweeppose bench` gives
//! the figures docs/performance.md reports; these track regressions of each
//! function alone. Run: `cargo bench --bench hot`.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use std::hint::black_box;
use std::path::Path;
use sweeppose_core::estimate::{Estimator, Workspace};
use sweeppose_core::nets::{Engine, Kernel, Model};
use sweeppose_core::pose::Frame;
use sweeppose_core::rig::Rig;
use sweeppose_core::sweep::{Planes, ReferenceView, SweepParams, Sweeper};
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::synth::{ObserveParams, observe};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shelf() -> (Rig, Frame) {
    let path = root().join("tests/data/calibration_shelf.json");
    let rig = read_calibration(&path, &CalibrationOptions::default()).expect("fixture").rig;
    let people = [
        Figure::standing(-500.0, -800.0, 0.4).joints(),
        Figure::standing(800.0, 700.0, 2.5).joints(),
        Figure::standing(1600.0, -1000.0, -1.3).joints(),
        Figure::standing(200.0, 300.0, 1.0).joints(),
    ];
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let (frame, _) = observe(&rig, &people, &ObserveParams { noise_px: 1.0 }, 0, &mut rng);
    (rig, frame)
}

fn model() -> Model {
    Model::load(root().join("models/shelf.safetensors")).expect("shipped model")
}

/// Score volumes in [0, 1] with one peak per row.
fn volumes(batch: usize) -> Vec<f32> {
    (0..batch * 17 * 64)
        .map(|i| {
            let (d, row) = ((i % 64) as f32, (i / 64) as f32);
            (-((d - (row * 7.0) % 64.0) / 4.0).powi(2)).exp()
        })
        .collect()
}

fn networks(c: &mut Criterion) {
    let model = model();
    let mut group = c.benchmark_group("jointnet");
    for kernel in Kernel::available().into_iter().filter(|k| *k != Kernel::Portable) {
        let engine = Engine::new(&model, kernel).expect("available");
        for batch in [1, 15, 64] {
            let v = volumes(batch);
            let mut out = Vec::new();
            group.throughput(Throughput::Elements(batch as u64));
            group.bench_with_input(BenchmarkId::new(kernel.name(), batch), &v, |b, v| {
                b.iter(|| engine.jointnet_logits(black_box(v), 64, &mut out))
            });
        }
    }
    group.finish();
    let engine = Engine::new(&model, Kernel::best()).expect("best is available");
    let v = volumes(15);
    let mut out = Vec::new();
    c.bench_function("posenet/best/15", |b| {
        b.iter(|| engine.posenet_logits(black_box(&v), 64, &mut out))
    });
}

fn sweep(c: &mut Criterion) {
    let (rig, frame) = shelf();
    let config = model().config;
    let params = SweepParams {
        sigma: config.pose_sigma,
        sigma_unit: config.sigma_unit,
        score_function: config.score_function,
        matching: config.matching,
        undistortion: sweeppose_core::camera::Undistortion::Exact,
        simd: sweeppose_core::sweep::Simd::best(),
    };
    let refs: Vec<ReferenceView<'_>> = (1..rig.len())
        .map(|v| ReferenceView { camera: &rig.cameras[v], poses: &frame.views[v] })
        .collect();
    let mut depths = Vec::new();
    Planes::new(500.0, 8000.0, 64).fill(&mut depths);
    let target = &frame.views[0][0];
    let mut sweeper = Sweeper::new();
    let mut out = vec![0.0f32; 17 * 64];
    c.bench_function("score_volume/shelf/64_planes", |b| {
        b.iter(|| {
            sweeper.score_volume(&rig.cameras[0], target, &refs, &depths, &params, &mut out);
            black_box(&out);
        })
    });
}

fn frame(c: &mut Criterion) {
    let (rig, frame) = shelf();
    let model = model();
    let engine = Engine::new(&model, Kernel::best()).expect("best is available");
    let est = Estimator::new(&rig, model.config.clone(), engine).expect("rig overlaps");
    let mut ws = Workspace::default();
    c.bench_function("estimate/shelf_frame/best", |b| {
        b.iter(|| black_box(est.estimate(black_box(&frame), &mut ws)))
    });
    let views = est.view_poses(&frame, &mut ws);
    c.bench_function("fuse/shelf_frame", |b| {
        b.iter(|| {
            black_box(sweeppose_core::fuse::fuse(&rig, black_box(&views), &model.config.fusion))
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = networks, sweep, frame
}
criterion_main!(benches);
