//! Writers of 3D poses. One file per format, all behind [`PoseWriter`]:
//! `jsonl` (the crate's own format, streamable), `csv` (one row per joint,
//! streamable), `trc` (OpenSim markers, one person per file, written on
//! `finish`) and `c3d` (C3D points, one person per file, written on
//! `finish`). [`OutputFormat::from_path`] picks one by file extension.

pub mod c3d;
pub mod csv;
pub mod jsonl;
pub mod trc;

use std::path::Path;
use sweeppose_core::pose::{Frame3d, Pose3d};
use sweeppose_core::skeleton::Skeleton;

/// A sink for 3D pose frames, written in frame order.
pub trait PoseWriter {
    /// Writes one frame.
    fn write_frame(&mut self, frame: &Frame3d, skeleton: Skeleton) -> std::io::Result<()>;
    /// Writes one frame with a note on how it was made (a stream's
    /// `dropped`: what a frame left out), where the format has room for one;
    /// formats without it write the frame alone.
    fn write_frame_noted(
        &mut self,
        frame: &Frame3d,
        skeleton: Skeleton,
        note: Option<(&str, &serde_json::Value)>,
    ) -> std::io::Result<()> {
        let _ = note;
        self.write_frame(frame, skeleton)
    }
    /// Finishes the output (flushes; formats with a header/footer write it).
    fn finish(&mut self) -> std::io::Result<()>;
}

/// The output formats, by the extension of the output file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    Jsonl,
    Csv,
    Trc,
    C3d,
}

impl OutputFormat {
    /// The format of a file name: `.jsonl`, `.csv`, `.trc` or `.c3d` (any case).
    /// Anything else is an error that names the extension.
    pub fn from_path(path: &Path) -> Result<OutputFormat, String> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        match ext.to_ascii_lowercase().as_str() {
            "jsonl" => Ok(OutputFormat::Jsonl),
            "csv" => Ok(OutputFormat::Csv),
            "trc" => Ok(OutputFormat::Trc),
            "c3d" => Ok(OutputFormat::C3d),
            "" => Err(format!(
                "{}: no file extension; the output format is chosen by it (.jsonl, .csv, .trc or .c3d)",
                path.display()
            )),
            other => Err(format!(
                "{}: unknown output extension \".{other}\" (expected .jsonl, .csv, .trc or .c3d)",
                path.display()
            )),
        }
    }
}

/// One person's file: (its path, what to call the person in messages, rows
/// of (frame number, the person's pose in that frame if any)).
pub(crate) type PersonFile<'f> = (std::path::PathBuf, String, Vec<(u64, Option<&'f Pose3d>)>);

/// Who is written to a one-person-per-file format (TRC, C3D) and in which
/// file: without `per_track`, the highest-score pose of each frame in one
/// person at `path`; with it, one person per confirmed track id, at
/// `track_path(id)`, with a row for every frame. Tracking on but no track
/// confirmed is an error, not a silent empty run.
pub(crate) fn persons_per_file<'f>(
    frames: &'f [Frame3d],
    per_track: bool,
    path: &Path,
    track_path: impl Fn(u64) -> std::path::PathBuf,
) -> std::io::Result<Vec<PersonFile<'f>>> {
    if !per_track {
        let rows = frames
            .iter()
            .map(|f| (f.number, f.poses.iter().max_by(|a, b| a.score.total_cmp(&b.score))))
            .collect();
        return Ok(vec![(path.to_path_buf(), "highest-score pose of each frame".into(), rows)]);
    }
    let mut ids: Vec<u64> =
        frames.iter().flat_map(|f| f.poses.iter().filter_map(|p| p.track_id)).collect();
    ids.sort_unstable();
    ids.dedup();
    if ids.is_empty() {
        return Err(std::io::Error::other(format!(
            "no track was confirmed, so there is no person to write to {}",
            path.display()
        )));
    }
    Ok(ids
        .into_iter()
        .map(|id| {
            let rows = frames
                .iter()
                .map(|f| (f.number, f.poses.iter().find(|p| p.track_id == Some(id))))
                .collect();
            (track_path(id), format!("track {id}"), rows)
        })
        .collect())
}

/// What a one-person-per-file writer (TRC, C3D) holds until `finish`: the
/// frames in order, their joint set, and the files written. The two formats
/// differ only in how one person's rows become bytes.
pub(crate) struct PersonFiles {
    path: std::path::PathBuf,
    skeleton: Skeleton,
    frames: Vec<Frame3d>,
    written: Vec<std::path::PathBuf>,
}

/// One person's rows, as [`persons_per_file`] gives them.
pub(crate) type Rows<'f> = [(u64, Option<&'f Pose3d>)];

impl PersonFiles {
    pub(crate) fn new(path: std::path::PathBuf) -> Self {
        PersonFiles { path, skeleton: Skeleton::Coco17, frames: Vec::new(), written: Vec::new() }
    }

    pub(crate) fn push(&mut self, frame: &Frame3d, skeleton: Skeleton) {
        self.skeleton = skeleton;
        self.frames.push(frame.clone());
    }

    pub(crate) fn written(&self) -> &[std::path::PathBuf] {
        &self.written
    }

    /// Writes each person's file ([`persons_per_file`]; tracked: at
    /// `track_path(path, id)`) through `write(out, path, skeleton, rows,
    /// person)` on a buffered file; an error names the file.
    pub(crate) fn finish(
        &mut self,
        per_track: bool,
        track_path: impl Fn(&Path, u64) -> std::path::PathBuf,
        mut write: impl FnMut(
            &mut std::io::BufWriter<std::fs::File>,
            &Path,
            Skeleton,
            &Rows<'_>,
            &str,
        ) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        let frames = std::mem::take(&mut self.frames);
        let path = self.path.clone();
        for (file, person, rows) in
            persons_per_file(&frames, per_track, &path, |id| track_path(&path, id))?
        {
            let context = |e: std::io::Error, doing: &str| {
                std::io::Error::new(e.kind(), format!("{doing} {}: {e}", file.display()))
            };
            let out = std::fs::File::create(&file).map_err(|e| context(e, "creating"))?;
            write(&mut std::io::BufWriter::new(out), &file, self.skeleton, &rows, &person)
                .map_err(|e| context(e, "writing"))?;
            self.written.push(file);
        }
        Ok(())
    }
}

/// Writes `frames` (poses of joint set `skeleton`) to `path` in `format`,
/// as `sweeppose infer --out` and the Python `write` do; returns the files
/// written (TRC and C3D of tracked poses: one per track, named after `path`).
/// C3D takes the rate and `per_track` of `trc` (its units and axes are TRC's).
pub fn write_poses(
    path: &Path,
    format: OutputFormat,
    trc: trc::TrcOptions,
    frames: &[Frame3d],
    skeleton: Skeleton,
) -> std::io::Result<Vec<std::path::PathBuf>> {
    fn all(
        writer: &mut dyn PoseWriter,
        frames: &[Frame3d],
        skeleton: Skeleton,
    ) -> std::io::Result<()> {
        for f in frames {
            writer.write_frame(f, skeleton)?;
        }
        writer.finish()
    }
    let create = || {
        std::fs::File::create(path)
            .map(std::io::BufWriter::new)
            .map_err(|e| std::io::Error::new(e.kind(), format!("creating {}: {e}", path.display())))
    };
    match format {
        OutputFormat::Jsonl => all(&mut jsonl::JsonlWriter::new(create()?), frames, skeleton)?,
        OutputFormat::Csv => all(&mut csv::CsvWriter::new(create()?), frames, skeleton)?,
        OutputFormat::Trc => {
            // TRC may write one file per track: it names them.
            let mut w = trc::TrcWriter::new(path, trc);
            all(&mut w, frames, skeleton)?;
            return Ok(w.written().to_vec());
        }
        OutputFormat::C3d => {
            let mut w = c3d::C3dWriter::new(path, c3d::C3dOptions::from(&trc));
            all(&mut w, frames, skeleton)?;
            return Ok(w.written().to_vec());
        }
    }
    Ok(vec![path.to_path_buf()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_follows_the_extension_and_unknown_ones_are_named() {
        assert_eq!(OutputFormat::from_path(Path::new("a/p.jsonl")), Ok(OutputFormat::Jsonl));
        assert_eq!(OutputFormat::from_path(Path::new("p.CSV")), Ok(OutputFormat::Csv));
        assert_eq!(OutputFormat::from_path(Path::new("p.trc")), Ok(OutputFormat::Trc));
        assert_eq!(OutputFormat::from_path(Path::new("p.C3D")), Ok(OutputFormat::C3d));
        let err = OutputFormat::from_path(Path::new("p.xlsx")).unwrap_err();
        assert!(err.contains("\".xlsx\"") && err.contains(".trc or .c3d"), "{err}");
        let err = OutputFormat::from_path(Path::new("poses")).unwrap_err();
        assert!(err.contains("no file extension"), "{err}");
    }
}
