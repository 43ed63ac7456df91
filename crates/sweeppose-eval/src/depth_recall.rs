//! Person depth recall: how often the first stage's person depth lands
//! within a threshold of the truth ([`crate::synthetic::person_depth_errors`]),
//! per method, as the table of `eval depth-recall`.

use crate::synthetic::recall_at;

/// The table's thresholds, mm.
pub const THRESHOLDS_MM: [f64; 5] = [25.0, 50.0, 100.0, 200.0, 500.0];

/// One method's row.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DepthRecallRow {
    pub method: String,
    /// Detections of real people scored.
    pub detections: usize,
    /// Per threshold of [`DepthRecallTable::thresholds_mm`], the share of
    /// detections within it, percent.
    pub recall_percent: Vec<f64>,
    /// NaN (JSON `null`) without detections.
    pub median_error_mm: f64,
}

impl DepthRecallRow {
    /// The row of one method's person depth errors (mm), at [`THRESHOLDS_MM`].
    pub fn new(method: String, errors: &[f64]) -> Self {
        DepthRecallRow {
            method,
            detections: errors.len(),
            recall_percent: THRESHOLDS_MM.iter().map(|&t| 100.0 * recall_at(errors, t)).collect(),
            median_error_mm: median(errors),
        }
    }
}

/// The result of `eval depth-recall`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DepthRecallTable {
    /// Synthetic frames the detections came from.
    pub frames: usize,
    pub thresholds_mm: Vec<f64>,
    pub rows: Vec<DepthRecallRow>,
}

impl DepthRecallTable {
    /// The table of `(method, person depth errors)` over `frames` frames.
    pub fn new(frames: usize, series: &[(String, Vec<f64>)]) -> Self {
        DepthRecallTable {
            frames,
            thresholds_mm: THRESHOLDS_MM.to_vec(),
            rows: series.iter().map(|(name, e)| DepthRecallRow::new(name.clone(), e)).collect(),
        }
    }
}

impl crate::report::Report for DepthRecallTable {
    fn to_markdown(&self) -> String {
        let header: Vec<String> =
            self.thresholds_mm.iter().map(|t| format!("≤ {t:.0} mm")).collect();
        let mut s =
            format!("| method | detections | {} | median error (mm) |\n", header.join(" | "));
        s.push_str(&format!("|---|---:|{}---:|\n", "---:|".repeat(self.thresholds_mm.len())));
        for r in &self.rows {
            let cells: Vec<String> = r.recall_percent.iter().map(|v| format!("{v:.1} %")).collect();
            s.push_str(&format!(
                "| {} | {} | {} | {:.1} |\n",
                r.method,
                r.detections,
                cells.join(" | "),
                r.median_error_mm
            ));
        }
        s
    }
}

/// The upper median of `values` (the middle one of an odd count, the upper
/// of the two middle ones of an even count); NaN when empty.
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Report;

    #[test]
    fn rows_count_recall_at_each_threshold() {
        let errors = [10.0, 30.0, 60.0, 150.0, 400.0, 900.0];
        let r = DepthRecallRow::new("m".into(), &errors);
        assert_eq!(r.detections, 6);
        let expected = [1.0, 2.0, 3.0, 4.0, 5.0].map(|n: f64| 100.0 * n / 6.0);
        assert_eq!(r.recall_percent.len(), expected.len());
        for (got, want) in r.recall_percent.iter().zip(expected) {
            assert!((got - want).abs() < 1e-9, "{:?}", r.recall_percent);
        }
        assert_eq!(r.median_error_mm, 150.0);
    }

    #[test]
    fn the_table_prints_a_row_per_method() {
        let t = DepthRecallTable::new(
            2,
            &[("a".into(), vec![20.0, 80.0]), ("learning-free".into(), vec![])],
        );
        let md = t.to_markdown();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(
            lines[0],
            "| method | detections | ≤ 25 mm | ≤ 50 mm | ≤ 100 mm | ≤ 200 mm | ≤ 500 mm | median error (mm) |"
        );
        assert_eq!(lines[1], "|---|---:|---:|---:|---:|---:|---:|---:|");
        assert_eq!(lines[2], "| a | 2 | 50.0 % | 50.0 % | 100.0 % | 100.0 % | 100.0 % | 80.0 |");
        assert_eq!(lines[3], "| learning-free | 0 | 0.0 % | 0.0 % | 0.0 % | 0.0 % | 0.0 % | NaN |");
        let json = serde_json::to_value(&t).expect("json");
        assert_eq!(json["rows"][1]["median_error_mm"], serde_json::Value::Null);
        assert_eq!(json["thresholds_mm"][4], 500.0);
    }

    #[test]
    fn the_median_is_the_upper_middle_value() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 3.0);
        assert!(median(&[]).is_nan());
    }
}
