//! End-to-end tests of `sweeppose train`: a tiny run on the shipped Shelf rig
//! and MoCap clip, its loss, and exact resumption. Training is behind the
//! binary's `train` feature (`cargo test --features train`).
#![cfg(feature = "train")]

use std::path::{Path, PathBuf};
use std::process::Command;
use sweeppose_train::nets::{BurnModel as Model, jointnet_probabilities, posenet_probabilities};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

/// The tiny training command every test runs, writing `out`.
fn train_command(out: &Path, steps: u64, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sweeppose"));
    c.arg("--quiet")
        .arg("train")
        .arg("--calibration")
        .arg(data("calibration_shelf.json"))
        .arg("--mocap")
        .arg(data("mocap"))
        .arg("--out")
        .arg(out)
        .args(["--steps", &steps.to_string()])
        .args([
            "--batch",
            "16",
            "--hidden",
            "16",
            "--validate-every",
            "0",
            "--validation-frames",
            "2",
        ])
        .args(["--depth-range", "1000..8000", "--checkpoint-every", "5"])
        .args(extra);
    c
}

fn train(out: &Path, steps: u64, extra: &[&str]) {
    assert!(train_command(out, steps, extra).status().unwrap().success());
}

fn losses(log: &Path) -> Vec<f64> {
    std::fs::read_to_string(log)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            v[1].parse::<f64>().unwrap() + v[2].parse::<f64>().unwrap()
        })
        .collect()
}

#[test]
fn a_tiny_training_run_lowers_its_loss() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tiny.safetensors");
    train(&out, 60, &["--lr", "3e-3"]);
    let l = losses(&dir.path().join("tiny.safetensors.csv"));
    assert_eq!(l.len(), 60);
    let first = l[..10].iter().sum::<f64>() / 10.0;
    let last = l[50..].iter().sum::<f64>() / 10.0;
    assert!(last < 0.5 * first, "loss {first:.0} -> {last:.0} mm");
    // The result is a model the estimator can load.
    let model = Model::load(&out).unwrap();
    assert_eq!(model.hidden(), 16);
}

fn outputs(path: &Path) -> (Vec<f32>, Vec<f32>) {
    let model = Model::load(path).unwrap();
    let input: Vec<f32> = (0..2 * 17 * 64).map(|i| ((i * 37 % 101) as f32) / 101.0).collect();
    (
        posenet_probabilities(&model.posenet, &input, 2, 64).unwrap(),
        jointnet_probabilities(&model.jointnet, &input, 2, 64).unwrap(),
    )
}

#[test]
fn a_resumed_run_ends_where_an_uninterrupted_one_does() {
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight.safetensors");
    train(&straight, 12, &[]);
    let resumed = dir.path().join("resumed.safetensors");
    train(&resumed, 7, &[]);
    train(&resumed, 12, &["--resume"]);
    assert_eq!(outputs(&straight), outputs(&resumed));
    assert_eq!(losses(&dir.path().join("resumed.safetensors.csv")).len(), 12, "the log continues");
}

#[test]
fn a_run_killed_with_sigkill_and_resumed_ends_where_an_uninterrupted_one_does() {
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight.safetensors");
    train(&straight, 30, &[]);
    let killed = dir.path().join("killed.safetensors");
    let ckpt = dir.path().join("killed.safetensors.ckpt");
    // Far more steps than it gets to do: it is killed (SIGKILL, no chance to
    // clean up) soon after its first checkpoint is on disk.
    let mut child = train_command(&killed, 100_000, &[]).spawn().unwrap();
    let started = std::time::Instant::now();
    while !ckpt.exists() {
        assert!(started.elapsed().as_secs() < 120, "no checkpoint after 2 minutes");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(150));
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    assert!(!killed.exists(), "the killed run never finished, so wrote no model");
    // Where it stopped is up to the scheduler; it must be before step 30.
    let logged = losses(&dir.path().join("killed.safetensors.csv")).len();
    assert!(logged < 30, "the run got to step {logged} before it was killed");
    train(&killed, 30, &["--resume"]);
    assert_eq!(outputs(&straight), outputs(&killed));
    assert_eq!(
        losses(&dir.path().join("killed.safetensors.csv")),
        losses(&dir.path().join("straight.safetensors.csv")),
        "the log holds each step once, as the uninterrupted run's does"
    );
}
