//! One coordinate's constant-velocity Kalman filter and its
//! Rauch-Tung-Striebel smoother ([`rts`]), and the maximum-likelihood fit of
//! its two noise levels ([`fit_noise`]): the arithmetic under
//! [`super::smooth_tracks`].

use nalgebra::{Matrix2, Vector2};

/// The grids `fit_noise` searches: joint accelerations from a slow walk's
/// to a swung wrist's, mm/s², and errors from a close rig's to a far
/// one's, mm.
const ACCEL_GRID_MM_S2: [f64; 12] = [
    300.0, 500.0, 1000.0, 2000.0, 3000.0, 5000.0, 10000.0, 20000.0, 30000.0, 50000.0, 100000.0,
    200000.0,
];
pub(super) const NOISE_GRID_MM: [f64; 11] =
    [2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 80.0, 120.0, 200.0];

/// One coordinate of one joint of one track: its times (s) and values
/// (`None` where the joint was not placed).
#[derive(Debug, Clone)]
pub(super) struct Series {
    pub(super) times: Vec<f64>,
    pub(super) measured: Vec<Option<f64>>,
}

/// The (acceleration mm/s², noise mm) under which `series` are most likely:
/// the pair of the grids whose Kalman filter gives the measurements the
/// highest likelihood (the innovations' Gaussian densities), with a given
/// value held rather than searched. Maximum likelihood reads the noise the
/// rig and detector actually have, where one fixed pair suits one rig.
pub(super) fn fit_noise(series: &[&Series], accel: Option<f64>, noise: Option<f64>) -> (f64, f64) {
    let accels = accel.map_or(ACCEL_GRID_MM_S2.to_vec(), |a| vec![a]);
    let noises = noise.map_or(NOISE_GRID_MM.to_vec(), |n| vec![n]);
    let mut best = (f64::NEG_INFINITY, accels[0], noises[0]);
    for &a in &accels {
        for &n in &noises {
            let ll: f64 = series
                .iter()
                .filter_map(|s| forward(&s.times, &s.measured, a, n, false))
                .map(|f| f.log_likelihood)
                .sum();
            if ll > best.0 {
                best = (ll, a, n);
            }
        }
    }
    (best.1, best.2)
}

/// The Kalman filter's forward pass over one coordinate: per step the
/// filtered (x, P) and the predicted (x, P, F), and the log-likelihood of the
/// measurements after the first (the sum of the innovations' log densities,
/// less the constant), which `fit_noise` maximises. With `keep` false the
/// steps are not kept (the search needs only the likelihood).
pub(super) struct Forward {
    first: usize,
    filtered: Vec<(Vector2<f64>, Matrix2<f64>)>,
    predicted: Vec<(Vector2<f64>, Matrix2<f64>, Matrix2<f64>)>,
    log_likelihood: f64,
}

pub(super) fn forward(
    times: &[f64],
    measured: &[Option<f64>],
    accel_mm_s2: f64,
    noise_mm: f64,
    keep: bool,
) -> Option<Forward> {
    let first = measured.iter().position(Option::is_some)?;
    let r = noise_mm * noise_mm;
    let q = accel_mm_s2 * accel_mm_s2;
    let h = Vector2::new(1.0, 0.0);
    let n = measured.len();
    let mut filtered = Vec::with_capacity(if keep { n } else { 0 });
    let mut predicted = Vec::with_capacity(if keep { n } else { 0 });
    let mut log_likelihood = 0.0;
    // Start at the first measurement, speed unknown (1 m/s spread).
    let mut x = Vector2::new(measured[first].unwrap_or(0.0), 0.0);
    let mut p = Matrix2::new(r, 0.0, 0.0, 1.0e6);
    for k in 0..n {
        let (f, xp, pp) = if k <= first {
            (Matrix2::identity(), x, p)
        } else {
            let dt = (times[k] - times[k - 1]).max(0.0);
            let f = Matrix2::new(1.0, dt, 0.0, 1.0);
            // Discrete white acceleration over dt.
            let (dt2, dt3, dt4) = (dt * dt, dt * dt * dt, dt * dt * dt * dt);
            let qm = q * Matrix2::new(dt4 / 4.0, dt3 / 2.0, dt3 / 2.0, dt2);
            (f, f * x, f * p * f.transpose() + qm)
        };
        if keep {
            predicted.push((xp, pp, f));
        }
        (x, p) = match measured[k] {
            Some(z) if k > first => {
                let s = (h.transpose() * pp * h)[0] + r;
                let nu = z - (h.transpose() * xp)[0];
                log_likelihood -= 0.5 * (s.ln() + nu * nu / s);
                let gain = pp * h / s;
                let x = xp + gain * nu;
                (x, (Matrix2::identity() - gain * h.transpose()) * pp)
            }
            _ => (xp, pp),
        };
        if keep {
            filtered.push((x, p));
        }
    }
    Some(Forward { first, filtered, predicted, log_likelihood })
}

/// The smoothed values of one coordinate measured at `times` (s, increasing;
/// `None` where not measured), `None` where it was not measured.
pub(super) fn rts(
    times: &[f64],
    measured: &[Option<f64>],
    accel_mm_s2: f64,
    noise_mm: f64,
) -> Vec<Option<f64>> {
    let states = rts_states(times, measured, accel_mm_s2, noise_mm);
    measured.iter().zip(states).map(|(m, x)| m.and(x)).collect()
}

/// The smoother's estimate at every step from the first measurement on
/// (`None` before it), measured or not: what a step whose measurement was
/// set aside is given.
pub(super) fn rts_states(
    times: &[f64],
    measured: &[Option<f64>],
    accel_mm_s2: f64,
    noise_mm: f64,
) -> Vec<Option<f64>> {
    let Some(Forward { first, filtered, predicted, .. }) =
        forward(times, measured, accel_mm_s2, noise_mm, true)
    else {
        return vec![None; measured.len()];
    };
    let n = measured.len();
    let mut smoothed = filtered.clone();
    for k in (first..n.saturating_sub(1)).rev() {
        let (xf, pf) = filtered[k];
        let (xp, pp, f) = predicted[k + 1];
        let Some(inv) = pp.try_inverse() else { continue };
        let c = pf * f.transpose() * inv;
        smoothed[k].0 = xf + c * (smoothed[k + 1].0 - xp);
    }
    (0..n).map(|k| (k >= first).then(|| smoothed[k].0[0])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// 17 series of a walk along x at 1 m/s, 300 frames at 30 fps, each
    /// measured with `noise` mm of error.
    fn walk_x(noise: f64, seed: u64) -> Vec<Series> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let n = Normal::new(0.0, noise).unwrap();
        let times: Vec<f64> = (0..300).map(|f| f as f64 / 30.0).collect();
        (0..17)
            .map(|j| Series {
                times: times.clone(),
                measured: times
                    .iter()
                    .map(|t| Some(100.0 * j as f64 + 1000.0 * t + n.sample(&mut rng)))
                    .collect(),
            })
            .collect()
    }

    #[test]
    fn the_fitted_noise_is_the_noise_the_joints_were_measured_with() {
        for (noise, lo, hi) in [(5.0, 5.0, 5.0), (20.0, 15.0, 20.0), (60.0, 60.0, 60.0)] {
            let (_, fitted) = fit_noise(&walk_x(noise, 7).iter().collect::<Vec<_>>(), None, None);
            assert!((lo..=hi).contains(&fitted), "{noise} mm measured, {fitted} fitted");
        }
        // A value given is held, the other one searched.
        let series = walk_x(20.0, 8);
        let all: Vec<&Series> = series.iter().collect();
        let (accel, fitted) = fit_noise(&all, Some(777.0), None);
        assert_eq!(accel, 777.0);
        assert!(NOISE_GRID_MM.contains(&fitted));
        assert_eq!(fit_noise(&all, Some(1.0), Some(2.0)), (1.0, 2.0));
    }

    #[test]
    fn the_smoother_follows_a_steady_walk_and_leaves_gaps_unmeasured() {
        let times: Vec<f64> = (0..30).map(|f| f as f64 / 30.0).collect();
        let mut measured: Vec<Option<f64>> = times.iter().map(|t| Some(1000.0 * t)).collect();
        measured[12] = None;
        let smoothed = rts(&times, &measured, 1000.0, 10.0);
        assert_eq!(smoothed[12], None);
        // Within a millimetre of the line, against 10 mm of measurement
        // error: only the start's prior of no speed pulls at all.
        for (s, m) in smoothed.iter().zip(&measured) {
            if let (Some(s), Some(m)) = (s, m) {
                assert!((s - m).abs() < 1.0, "{s} against {m}");
            }
        }
    }
}
