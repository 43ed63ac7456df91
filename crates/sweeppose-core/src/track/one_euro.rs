//! The One-Euro filter (Casiez et al., CHI 2012) of one scalar: a low pass
//! whose cutoff rises with the signal's speed, so a joint at rest is
//! smoothed much and a moving one lags little. The tracker runs one per joint
//! and axis of each track (see [`super`]).

/// One-Euro filter settings; see the module doc of [`super`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OneEuroConfig {
    pub min_cutoff_hz: f64,
    /// Seconds per mm: cutoff = min_cutoff + beta × |speed in mm/s|.
    pub beta: f64,
    pub d_cutoff_hz: f64,
    /// Frame rate of the input, Hz.
    pub rate_hz: f64,
}

impl Default for OneEuroConfig {
    fn default() -> Self {
        OneEuroConfig { min_cutoff_hz: 1.0, beta: 0.005, d_cutoff_hz: 1.0, rate_hz: 30.0 }
    }
}

/// The smoothing factor of a first-order low pass with cutoff `cutoff_hz`
/// for a time step `dt_s`.
fn alpha(cutoff_hz: f64, dt_s: f64) -> f64 {
    let tau = 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz.max(1e-9));
    1.0 / (1.0 + tau / dt_s)
}

/// One scalar One-Euro filter.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct OneEuro {
    /// Time (s), filtered value and filtered speed of the last sample;
    /// `None` before the first.
    state: Option<(f64, f64, f64)>,
}

impl OneEuro {
    /// Filters the sample `x` taken at time `t_s`. Its own last time gives
    /// the step, so a joint missing for a while restarts with a long step.
    pub(super) fn filter(&mut self, x: f64, t_s: f64, c: &OneEuroConfig) -> f64 {
        let value = match self.state {
            Some((t0, prev, prev_speed)) if t_s > t0 => {
                let dt = t_s - t0;
                let speed = prev_speed + alpha(c.d_cutoff_hz, dt) * ((x - prev) / dt - prev_speed);
                let cutoff = c.min_cutoff_hz + c.beta * speed.abs();
                let value = prev + alpha(cutoff, dt) * (x - prev);
                self.state = Some((t_s, value, speed));
                return value;
            }
            _ => x,
        };
        self.state = Some((t_s, value, 0.0));
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_is_followed_without_overshoot_and_faster_with_more_beta() {
        let settle = |beta: f64| {
            let c = OneEuroConfig { beta, ..Default::default() };
            let mut f = OneEuro::default();
            assert_eq!(f.filter(0.0, 0.0, &c), 0.0, "the first sample passes as it is");
            let mut last = 0.0;
            for k in 1..=3 {
                let y = f.filter(100.0, k as f64 / 30.0, &c);
                assert!(y >= last && y <= 100.0, "step {k}: {y} after {last}");
                last = y;
            }
            last
        };
        let (slow, fast) = (settle(0.0), settle(0.05));
        // A tenth of a second in: a 1 Hz low pass is not half way yet.
        assert!(slow < 50.0 && fast > slow + 10.0, "beta 0: {slow}, beta 0.05: {fast}");
        // A sample no later than the last restarts the filter there.
        let c = OneEuroConfig::default();
        let mut f = OneEuro::default();
        f.filter(5.0, 1.0, &c);
        assert_eq!(f.filter(9.0, 1.0, &c), 9.0);
    }
}
