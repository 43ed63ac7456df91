//! The validation suite (`sweeppose eval suite`): candidate settings run on
//! every set the project can score, each set's change against a baseline,
//! and the worst set per candidate, so that a default is chosen by the set
//! it serves worst and not by the mean of them.
//!
//! Owns the candidates ([`Candidate`]: a label and the [`Options`] it
//! stands for), the table ([`SuiteTable`]) and the rule that reads it
//! (`SuiteTable::chosen`). The sets themselves are in [`sets`].
//!
//! The unit of change is the set's PCP in points where the set has a
//! ground truth (every real and synthetic set but one), so that one table
//! ranks real rigs and synthetic ones alike; a set without truth (the
//! Pose2Sim demo, against Pose2Sim's own triangulation) gives mm, and a
//! candidate that moves it further from the reference than the baseline does
//! counts as worse there.

use serde::Serialize;
use sweeppose_core::options::{CheckpointReader, Options, OptionsError};

pub mod sets;

pub use sets::SuiteSet;

/// A setting the suite tries: `label` (the CLI flags that give it) and the
/// options they make.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub label: String,
    pub options: Options,
}

/// One run's score on one set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    /// PCP (%) against the truth; `None` for a set without truth.
    pub pcp_percent: Option<f64>,
    /// MPJPE against the truth of the people found, or the distance to the
    /// reference, mm.
    pub mm: f64,
    /// Poses per frame that match no true person, where the set can tell
    /// (PCP cannot see them: it scores the people, not the poses).
    pub ghosts_per_frame: Option<f64>,
}

/// Ghosts per frame a candidate may add over the baseline on any set and
/// still count as no worse there: one more ghost every ten frames.
pub const GHOST_TOLERANCE: f64 = 0.1;

/// Why the suite cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    #[error(transparent)]
    Read(#[from] sweeppose_io::ReadError),
    #[error(transparent)]
    Options(#[from] OptionsError),
    #[error(transparent)]
    Pipeline(#[from] sweeppose_core::pipeline::PipelineError),
    #[error(transparent)]
    Scene(#[from] crate::demo::DemoError),
    #[error("camera {camera} of a rig of {cameras}")]
    Camera { camera: usize, cameras: usize },
    #[error("MVOR frame {frame} has no time stamp")]
    NoTimeStamp { frame: u64 },
    #[error("{0}: no floor region seen by two cameras to place people on")]
    NoFloor(String),
    #[error("{0}: nothing was scored")]
    Empty(String),
    #[error("{0}: {1}")]
    Reference(String, crate::trc::TrcError),
    #[error("the suite needs at least one set and one candidate")]
    Nothing,
}

/// A set as the table describes it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetInfo {
    pub name: String,
    pub real: bool,
    pub truth: bool,
    pub frames: usize,
    pub cameras: usize,
}

/// One candidate's scores, one per set in [`SuiteTable::sets`] order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuiteRow {
    pub label: String,
    pub scores: Vec<Score>,
}

/// The suite's result; row 0 is the baseline every change is taken against.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuiteTable {
    pub sets: Vec<SetInfo>,
    pub rows: Vec<SuiteRow>,
    /// Per row, its change on each set ([`SuiteTable::change`]).
    pub changes: Vec<Vec<f64>>,
    /// Per row, its worst set with truth and the change there.
    pub worst: Vec<Option<(String, f64)>>,
    /// The row [`SuiteTable::chosen`] picks.
    pub chosen: Option<String>,
}

/// Runs every candidate on every set (`candidates[0]` is the baseline),
/// calling `done` after each run with the set and candidate just scored.
pub fn run(
    sets: &[SuiteSet],
    candidates: &[Candidate],
    checkpoint: Option<CheckpointReader<'_>>,
    done: &mut dyn FnMut(&str, &str),
) -> Result<SuiteTable, SuiteError> {
    if sets.is_empty() || candidates.is_empty() {
        return Err(SuiteError::Nothing);
    }
    let mut rows = Vec::with_capacity(candidates.len());
    for c in candidates {
        let mut scores = Vec::with_capacity(sets.len());
        for s in sets {
            scores.push(s.score(&c.options, checkpoint)?);
            done(&s.name, &c.label);
        }
        rows.push(SuiteRow { label: c.label.clone(), scores });
    }
    let info = sets
        .iter()
        .map(|s| SetInfo {
            name: s.name.clone(),
            real: s.real,
            truth: s.has_truth(),
            frames: s.frames(),
            cameras: s.cameras(),
        })
        .collect();
    Ok(SuiteTable::new(info, rows))
}

/// `x` at the tables' precision (0.1): the rule decides on what the table
/// shows, so that a difference of a few hundredths (one limb in a
/// thousand) neither rules a row out nor chooses it.
fn shown(x: f64) -> f64 {
    (x * 10.0).round() / 10.0
}

/// The change from `base` to `row`, better positive: PCP points where
/// there is truth, else mm closer to the reference.
fn change(base: &Score, row: &Score) -> f64 {
    match (base.pcp_percent, row.pcp_percent) {
        (Some(b), Some(r)) => r - b,
        _ => base.mm - row.mm,
    }
}

impl SuiteTable {
    /// The table of `rows` (row 0 the baseline) on `sets`, with each row's
    /// changes, worst set and the rule's choice filled in.
    pub fn new(sets: Vec<SetInfo>, rows: Vec<SuiteRow>) -> Self {
        let base = rows.first().map(|r| r.scores.clone()).unwrap_or_default();
        let changes: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| base.iter().zip(&r.scores).map(|(b, s)| change(b, s)).collect())
            .collect();
        let worst = changes
            .iter()
            .map(|c| {
                sets.iter()
                    .zip(c)
                    .filter(|(s, _)| s.truth)
                    .min_by(|a, b| a.1.total_cmp(b.1))
                    .map(|(s, &d)| (s.name.clone(), d))
            })
            .collect();
        let mut table = SuiteTable { sets, rows, changes, worst, chosen: None };
        table.chosen = table.choose().map(|r| table.rows[r].label.clone());
        table
    }

    /// Whether row `r` is no worse than the baseline on any set: no loss
    /// of PCP (or distance to the reference) that the table shows, and no
    /// more than
    /// [`GHOST_TOLERANCE`] ghosts per frame added.
    pub fn never_worse(&self, r: usize) -> bool {
        let ghosts = self.rows[r].scores.iter().zip(&self.rows[0].scores).all(|(s, b)| {
            match (s.ghosts_per_frame, b.ghosts_per_frame) {
                (Some(g), Some(b)) => g <= b + GHOST_TOLERANCE,
                _ => true,
            }
        });
        ghosts && self.changes[r].iter().all(|&d| shown(d) >= 0.0)
    }

    /// The rule: among the rows no worse than the baseline on any set (the
    /// baseline itself is one), the one whose worst set with truth gains
    /// most; where two tie there, their second-worst sets decide, and so on
    /// (leximin); a full tie goes to the earlier row. A set no candidate
    /// moves (MVOR's sampled frames, for the temporal settings) then ties
    /// every row and leaves the choice to the sets that do move.
    fn choose(&self) -> Option<usize> {
        let sorted = |r: usize| {
            let mut c: Vec<f64> = self
                .sets
                .iter()
                .zip(&self.changes[r])
                .filter(|(s, _)| s.truth)
                .map(|(_, &d)| shown(d))
                .collect();
            c.sort_by(f64::total_cmp);
            c
        };
        let better = |a: &[f64], b: &[f64]| {
            for (x, y) in a.iter().zip(b) {
                if (x - y).abs() > 1e-6 {
                    return x > y;
                }
            }
            false
        };
        (0..self.rows.len()).filter(|&r| self.never_worse(r)).fold(None, |best, r| match best {
            Some(b) if !better(&sorted(r), &sorted(b)) => Some(b),
            _ => Some(r),
        })
    }
}

/// A candidate's name in the tables: its flags, or "(defaults)".
fn label(flags: &str) -> &str {
    if flags.is_empty() { "(defaults)" } else { flags }
}

impl SuiteTable {
    /// One table of a figure per row and set, headed by `title`.
    fn figure_table(&self, title: &str, cell: impl Fn(&Score) -> String) -> String {
        let mut s = format!("\n{title}\n\n| candidate |");
        for set in &self.sets {
            s.push_str(&format!(" {} |", set.name));
        }
        s.push_str("\n|---|");
        s.push_str(&"---:|".repeat(self.sets.len()));
        s.push('\n');
        for row in &self.rows {
            s.push_str(&format!("| {} |", label(&row.label)));
            for score in &row.scores {
                s.push_str(&format!(" {} |", cell(score)));
            }
            s.push('\n');
        }
        s
    }
}

impl crate::report::Report for SuiteTable {
    fn to_markdown(&self) -> String {
        let mut s = String::from("| candidate |");
        for set in &self.sets {
            s.push_str(&format!(" {} |", set.name));
        }
        s.push_str(" worst set (change) |\n|---|");
        s.push_str(&"---:|".repeat(self.sets.len()));
        s.push_str("---|\n");
        for (r, row) in self.rows.iter().enumerate() {
            s.push_str(&format!("| {} |", label(&row.label)));
            for (set, (score, d)) in self.sets.iter().zip(row.scores.iter().zip(&self.changes[r])) {
                let sign = if r == 0 { String::new() } else { format!(" ({d:+.1})") };
                match score.pcp_percent {
                    Some(p) if set.truth => s.push_str(&format!(" {p:.1}{sign} |")),
                    _ => s.push_str(&format!(" {:.1} mm{sign} |", score.mm)),
                }
            }
            match (&self.worst[r], r) {
                (_, 0) => s.push_str(" (baseline) |\n"),
                (Some((name, d)), _) => s.push_str(&format!(" {name} ({d:+.1}) |\n")),
                (None, _) => s.push_str(" - |\n"),
            }
        }
        s.push_str(&self.figure_table(
            "MPJPE of the people found (mm; the reference's distance where no truth):",
            |score| format!("{:.1}", score.mm),
        ));
        s.push_str(&self.figure_table(
            "Ghosts per frame (poses that match no true person; - where the set cannot tell):",
            |score| score.ghosts_per_frame.map_or_else(|| "-".to_string(), |g| format!("{g:.2}")),
        ));
        s.push_str(&format!(
            "\nChosen by the worst set (among candidates no worse than the baseline on any set, in PCP and in ghosts, the one whose worst set gains most; ties go to the second-worst, and so on): {}\n",
            self.chosen.as_deref().map_or("none", label)
        ));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(name: &str, truth: bool) -> SetInfo {
        SetInfo { name: name.into(), real: true, truth, frames: 1, cameras: 2 }
    }

    fn row(label: &str, scores: &[(Option<f64>, f64)]) -> SuiteRow {
        let scores = scores
            .iter()
            .map(|&(pcp_percent, mm)| Score { pcp_percent, mm, ghosts_per_frame: None })
            .collect();
        SuiteRow { label: label.into(), scores }
    }

    #[test]
    fn the_worst_set_chooses_and_a_loss_anywhere_rules_a_row_out() {
        let sets = vec![info("a", true), info("b", true), info("ref", false)];
        let rows = vec![
            row("base", &[(Some(90.0), 50.0), (Some(80.0), 60.0), (None, 20.0)]),
            // Best mean, but loses 0.5 on b: out.
            row("mean", &[(Some(99.0), 40.0), (Some(79.5), 61.0), (None, 19.0)]),
            // Gains on both, worst +1.
            row("steady", &[(Some(91.0), 49.0), (Some(81.5), 59.0), (None, 19.5)]),
            // Gains more where it gains, but further from the reference: out.
            row("far", &[(Some(95.0), 45.0), (Some(85.0), 55.0), (None, 21.0)]),
        ];
        let t = SuiteTable::new(sets, rows);
        assert_eq!(t.worst[1], Some(("b".into(), -0.5)));
        assert_eq!(t.worst[2], Some(("a".into(), 1.0)));
        assert!(!t.never_worse(1) && t.never_worse(2) && !t.never_worse(3));
        assert_eq!(t.changes[3][2], -1.0, "1 mm further from the reference");
        assert_eq!(t.chosen.as_deref(), Some("steady"));
        let md = crate::report::Report::to_markdown(&t);
        assert!(
            md.contains("| steady | 91.0 (+1.0) | 81.5 (+1.5) | 19.5 mm (+0.5) | a (+1.0) |"),
            "{md}"
        );
    }

    #[test]
    fn a_tie_on_the_worst_set_goes_to_the_second_worst() {
        let sets = vec![info("still", true), info("a", true), info("b", true)];
        let rows = vec![
            row("base", &[(Some(50.0), 9.0), (Some(90.0), 9.0), (Some(80.0), 9.0)]),
            // Both move nothing on "still"; x's second-worst is +1, y's +2.
            row("x", &[(Some(50.0), 9.0), (Some(99.0), 9.0), (Some(81.0), 9.0)]),
            row("y", &[(Some(50.0), 9.0), (Some(92.0), 9.0), (Some(82.5), 9.0)]),
        ];
        let t = SuiteTable::new(sets, rows);
        assert_eq!(t.worst[1], Some(("still".into(), 0.0)));
        assert_eq!(
            t.chosen.as_deref(),
            Some("y"),
            "x has the larger total, y the better worst case"
        );
    }

    #[test]
    fn ghosts_rule_a_row_out_that_pcp_cannot_see() {
        let sets = vec![info("a", true)];
        let mut rows =
            vec![row("base", &[(Some(90.0), 9.0)]), row("more people", &[(Some(92.0), 9.0)])];
        rows[0].scores[0].ghosts_per_frame = Some(0.7);
        rows[1].scores[0].ghosts_per_frame = Some(0.7 + GHOST_TOLERANCE + 0.01);
        assert_eq!(SuiteTable::new(sets.clone(), rows.clone()).chosen.as_deref(), Some("base"));
        rows[1].scores[0].ghosts_per_frame = Some(0.75);
        assert_eq!(SuiteTable::new(sets, rows).chosen.as_deref(), Some("more people"));
    }

    #[test]
    fn hundredths_decide_nothing() {
        let sets = vec![info("still", true), info("a", true)];
        let rows = vec![
            row("base", &[(Some(44.54), 9.0), (Some(90.0), 9.0)]),
            row("x", &[(Some(44.53), 9.0), (Some(92.0), 9.0)]),
            row("y", &[(Some(44.57), 9.0), (Some(91.0), 9.0)]),
        ];
        let t = SuiteTable::new(sets, rows);
        assert!(t.never_worse(1), "-0.01 shows as 0.0");
        assert_eq!(t.chosen.as_deref(), Some("x"), "+0.03 on 'still' is a tie");
    }

    #[test]
    fn with_every_candidate_worse_the_baseline_stays() {
        let sets = vec![info("a", true)];
        let rows = vec![row("base", &[(Some(90.0), 50.0)]), row("x", &[(Some(89.0), 50.0)])];
        assert_eq!(SuiteTable::new(sets, rows).chosen.as_deref(), Some("base"));
    }
}
