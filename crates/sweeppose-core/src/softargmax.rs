//! Reading one depth off a distribution over planes (PAPER-NOTES §5).
//!
//! All functions work on plane indices `0..D` and return a fractional index;
//! `sweep::Planes::depth_at` maps it to mm. Distributions are softmax outputs
//! (non-negative, summing to 1), but nothing here relies on the sum.

use std::ops::Range;

use crate::config::SoftArgmax;

/// A depth read off one distribution: fractional plane index and confidence.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DepthReading {
    pub index: f64,
    /// The peak of the distribution (networks: softmax peak; learning-free:
    /// the score at the argmax), in [0, 1].
    pub peak: f64,
}

/// Keeps an all-zero window from dividing by zero, as the release does.
const EPS: f64 = 1e-8;

/// Expectation of the index inside `[start, end)`, normalised by its mass.
fn window_expectation(p: &[f32], start: usize, end: usize) -> f64 {
    let (mut mass, mut moment) = (0.0f64, 0.0f64);
    for (i, &v) in p.iter().enumerate().take(end).skip(start) {
        mass += f64::from(v);
        moment += i as f64 * f64::from(v);
    }
    moment / (mass + EPS)
}

fn window_mass(p: &[f32], start: usize, end: usize) -> f64 {
    p[start..end].iter().map(|&v| f64::from(v)).sum()
}

/// Index of the window of `width` with the largest mass among `starts` (first on ties).
fn heaviest(p: &[f32], width: usize, starts: impl Iterator<Item = usize>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for s in starts {
        let m = window_mass(p, s, s + width);
        if m > best.1 {
            best = (s, m);
        }
    }
    best.0
}

/// The planes `[start, end)` whose mass-normalised expectation `mode` reads
/// from `p`. Training uses it to pick the window from the data and then
/// differentiate the expectation inside it (`train::step`).
pub fn window(p: &[f32], mode: SoftArgmax) -> Range<usize> {
    let d = p.len();
    match mode {
        SoftArgmax::Plain => 0..d,
        SoftArgmax::Sliding { window } if window > 0 && window < d => {
            let s = heaviest(p, window, 0..=d - window);
            s..s + window
        }
        SoftArgmax::FixedWindows { window } if window > 0 && window < d => {
            // Like avg_pool1d with stride = kernel: a remainder shorter than the
            // window is never a candidate.
            let s = heaviest(p, window, (0..=d - window).step_by(window));
            s..s + window
        }
        // A window as wide as the distribution is the plain expectation.
        SoftArgmax::Sliding { .. } | SoftArgmax::FixedWindows { .. } => 0..d,
    }
}

/// The fractional index that `mode` reads from `p`.
pub fn read_index(p: &[f32], mode: SoftArgmax) -> f64 {
    let w = window(p, mode);
    window_expectation(p, w.start, w.end)
}

/// The largest value of `p` (the release's joint confidence factor).
pub fn peak(p: &[f32]) -> f64 {
    p.iter().copied().fold(0.0f32, f32::max).into()
}

/// Argmax refined by a parabola through the peak and its neighbours: the
/// learning-free reading of a score row. Returns (fractional index, peak value).
pub fn argmax_refined(scores: &[f32]) -> (f64, f64) {
    let Some((i, &top)) =
        scores.iter().enumerate().fold(None, |best: Option<(usize, &f32)>, (i, v)| match best {
            Some((_, b)) if *b >= *v => best,
            _ => Some((i, v)),
        })
    else {
        return (0.0, 0.0);
    };
    let mut index = i as f64;
    if i > 0 && i + 1 < scores.len() {
        let (l, c, r) = (f64::from(scores[i - 1]), f64::from(top), f64::from(scores[i + 1]));
        let curvature = l - 2.0 * c + r;
        if curvature < 0.0 {
            index += (0.5 * (l - r) / curvature).clamp(-0.5, 0.5);
        }
    }
    (index, f64::from(top))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-6
    }

    #[test]
    fn plain_is_the_expectation() {
        let p = [0.25f32, 0.5, 0.25, 0.0];
        assert!(close(read_index(&p, SoftArgmax::Plain), 1.0));
    }

    #[test]
    fn windows_by_hand() {
        // D = 8, mass 0.4 at index 3 and 0.4 at 4 (straddling the fixed
        // boundary at 4), 0.2 at 7.
        let mut p = [0.0f32; 8];
        p[3] = 0.4;
        p[4] = 0.4;
        p[7] = 0.2;
        // Sliding window of 4: [1,5) .. best first start is 1 (mass 0.8),
        // expectation (3*0.4 + 4*0.4)/0.8 = 3.5.
        assert!(close(read_index(&p, SoftArgmax::Sliding { window: 4 }), 3.5));
        // Fixed windows [0,4) mass 0.4 and [4,8) mass 0.6: the second wins,
        // (4*0.4 + 7*0.2)/0.6 = 5.0 — the peak is cut in two.
        assert!(close(read_index(&p, SoftArgmax::FixedWindows { window: 4 }), 5.0));
        // Plain: 3*0.4 + 4*0.4 + 7*0.2 = 4.2.
        assert!(close(read_index(&p, SoftArgmax::Plain), 4.2));
        assert!(close(peak(&p), 0.4));
    }

    #[test]
    fn argmax_parabola_finds_the_vertex() {
        // Samples of -(x - 2.3)^2 at 0..5.
        let s: Vec<f32> = (0..6).map(|x| 10.0 - (x as f32 - 2.3).powi(2)).collect();
        let (i, top) = argmax_refined(&s);
        assert!((i - 2.3).abs() < 1e-5, "{i}");
        assert!((top - f64::from(s[2])).abs() < 1e-9);
        assert_eq!(argmax_refined(&[]), (0.0, 0.0));
        assert_eq!(argmax_refined(&[0.0, 1.0]).0, 1.0);
    }
}
