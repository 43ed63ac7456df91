//! What options may not say: values out of range, and options given where
//! they would be ignored (each refused by name).

use super::{Method, Options, OptionsError};

impl Options {
    /// Checks every option and every combination, without loading anything.
    ///
    /// # Errors
    /// The first option out of its range, or given where it would be ignored.
    pub fn check(&self) -> Result<(), OptionsError> {
        let not_used =
            |option, hint| Err(OptionsError::NotUsed { option, method: self.method, hint });
        let shape: [(&'static str, bool); 4] = [
            ("depth_planes", self.depth_planes.is_some()),
            ("relative_planes", self.relative_planes.is_some()),
            ("score_function", self.score_function.is_some()),
            ("sigmas", self.sigmas.is_some()),
        ];
        match self.method {
            Method::Sweep => {
                if let Some((option, _)) = shape.iter().find(|(_, set)| *set) {
                    return Err(OptionsError::FixedByModel { option });
                }
            }
            Method::LearningFree => {
                if self.model.is_some() {
                    return not_used("model", "");
                }
                if self.fast {
                    return not_used("fast", " (it swaps in a model's fast variant)");
                }
            }
            Method::Triangulation => {
                let sweep_only: [(&'static str, bool); 10] = [
                    ("model", self.model.is_some()),
                    ("fast", self.fast),
                    ("depth_range", self.depth_range.is_some()),
                    ("fusion_threshold", self.fusion_threshold.is_some()),
                    ("min_views", self.min_views.is_some()),
                    ("refine", self.refine.is_some()),
                    ("joint_views", self.joint_views.is_some()),
                    ("reference_views", self.reference_views.is_some()),
                    ("target_views", self.target_views.is_some()),
                    ("kernel", self.kernel.is_some()),
                ];
                if let Some((option, _)) = shape.iter().chain(&sweep_only).find(|(_, set)| *set) {
                    return not_used(option, " (it matches and triangulates; no sweep, no fusion)");
                }
            }
        }
        let positive = |option, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(OptionsError::Invalid {
                    option,
                    value: v.to_string(),
                    why: "must be a positive number",
                })
            }
        };
        let planes = |option, v: Option<usize>| match v {
            Some(d) if !(2..=1024).contains(&d) => Err(OptionsError::Invalid {
                option,
                value: d.to_string(),
                why: "must be in 2..=1024",
            }),
            _ => Ok(()),
        };
        planes("depth_planes", self.depth_planes)?;
        planes("relative_planes", self.relative_planes)?;
        if let Some([p, j]) = self.sigmas {
            positive("sigmas", p)?;
            positive("sigmas", j)?;
        }
        if let Some([lo, hi]) = self.depth_range
            && !(lo > 0.0 && hi > lo && hi.is_finite())
        {
            return Err(OptionsError::Invalid {
                option: "depth_range",
                value: format!("[{lo}, {hi}]"),
                why: "need 0 < lo < hi",
            });
        }
        if let Some(t) = self.fusion_threshold {
            positive("fusion_threshold", t)?;
        }
        if self.min_views == Some(0) {
            return Err(OptionsError::Invalid {
                option: "min_views",
                value: "0".into(),
                why: "must be at least 1",
            });
        }
        if let Some(k) = self.reference_views
            && k == 0
        {
            return Err(OptionsError::Invalid {
                option: "reference_views",
                value: "0".into(),
                why: "must be at least 1",
            });
        }
        if let Some(k) = self.joint_views
            && !(1..=64).contains(&k)
        {
            return Err(OptionsError::Invalid {
                option: "joint_views",
                value: k.to_string(),
                why: "must be in 1..=64",
            });
        }
        if let Some(k) = self.target_views
            && !(1..=64).contains(&k)
        {
            return Err(OptionsError::Invalid {
                option: "target_views",
                value: k.to_string(),
                why: "must be in 1..=64",
            });
        }
        positive("fps", self.fps)?;
        positive("track_max_distance", self.track_max_distance)?;
        if self.track_birth < 1 {
            return Err(OptionsError::Invalid {
                option: "track_birth",
                value: "0".into(),
                why: "must be at least 1",
            });
        }
        positive("smooth_min_cutoff", self.smooth_min_cutoff)?;
        positive("smooth_d_cutoff", self.smooth_d_cutoff)?;
        if !self.smooth_beta.is_finite() {
            return Err(OptionsError::Invalid {
                option: "smooth_beta",
                value: self.smooth_beta.to_string(),
                why: "must be a finite number",
            });
        }
        if let Some(a) = self.smooth_accel {
            positive("smooth_accel", a)?;
        }
        if let Some(n) = self.smooth_noise {
            positive("smooth_noise", n)?;
        }
        if !self.track {
            if self.smooth {
                return Err(OptionsError::Needs {
                    option: "smooth",
                    needs: "track (it smooths tracks)",
                });
            }
            if self.smooth_offline == Some(true) {
                return Err(OptionsError::Needs {
                    option: "smooth_offline",
                    needs: "track (it smooths tracks)",
                });
            }
        }
        if !self.offline_on() {
            let offline_only: [(&'static str, bool); 3] = [
                ("limb_lengths", self.limb_lengths),
                ("smooth_accel", self.smooth_accel.is_some()),
                ("smooth_noise", self.smooth_noise.is_some()),
            ];
            if let Some((option, _)) = offline_only.iter().find(|(_, set)| *set) {
                return Err(OptionsError::Needs {
                    option,
                    needs: "offline smoothing (track, and smooth_offline not off)",
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::shelf_rig;

    #[test]
    fn what_would_be_ignored_is_refused_by_name() {
        let tri = Options { method: Method::Triangulation, ..Options::default() };
        let free = Options { method: Method::LearningFree, ..Options::default() };
        let cases: Vec<(Options, &str)> = vec![
            (Options { fusion_threshold: Some(100.0), ..tri.clone() }, "fusion_threshold"),
            (Options { min_views: Some(2), ..tri.clone() }, "min_views"),
            (Options { refine: Some(true), ..tri.clone() }, "refine"),
            (Options { depth_range: Some([1000.0, 9000.0]), ..tri.clone() }, "depth_range"),
            (Options { joint_views: Some(2), ..tri.clone() }, "joint_views"),
            (Options { target_views: Some(4), ..tri.clone() }, "target_views"),
            (Options { model: Some("shelf".into()), ..tri.clone() }, "model"),
            (Options { depth_planes: Some(32), ..tri.clone() }, "depth_planes"),
            (Options { fast: true, ..free.clone() }, "fast"),
            (Options { model: Some("shelf".into()), ..free.clone() }, "model"),
            (Options { sigmas: Some([5.0, 5.0]), ..Options::default() }, "sigmas"),
            (Options { depth_planes: Some(32), ..Options::default() }, "depth_planes"),
            (Options { smooth: true, ..Options::default().per_frame() }, "smooth"),
            (
                Options { smooth_offline: Some(true), ..Options::default().per_frame() },
                "smooth_offline",
            ),
            (
                Options { limb_lengths: true, smooth_offline: Some(false), ..Options::default() },
                "limb_lengths",
            ),
            (
                Options { smooth_accel: Some(3000.0), ..Options::default().per_frame() },
                "smooth_accel",
            ),
            (Options { depth_planes: Some(1), ..free.clone() }, "depth_planes"),
            (Options { fusion_threshold: Some(-1.0), ..Options::default() }, "fusion_threshold"),
            (Options { joint_views: Some(0), ..Options::default() }, "joint_views"),
            (Options { target_views: Some(0), ..Options::default() }, "target_views"),
            (Options { target_views: Some(65), ..Options::default() }, "target_views"),
            (Options { fps: 0.0, ..Options::default() }, "fps"),
            (Options { track_birth: 0, ..Options::default() }, "track_birth"),
        ];
        for (options, name) in cases {
            let err = options.check().expect_err(name);
            assert!(err.to_string().starts_with(name), "{name}: {err}");
            assert!(options.pipeline(shelf_rig()).is_err(), "{name}");
        }
        // What is used goes through.
        for ok in [
            Options { fusion_threshold: Some(100.0), refine: Some(false), ..free.clone() },
            Options { depth_planes: Some(32), ..free },
            Options { limb_lengths: true, smooth_accel: Some(3000.0), ..Options::default() },
            tri,
        ] {
            ok.check().unwrap_or_else(|e| panic!("{ok:?}: {e}"));
        }
    }
}
