//! The argument groups more than one subcommand takes, each mapping onto a
//! library type: calibration options, detection options, the method's
//! [`sweeppose_core::Options`], synthetic scenes; and the parsers of their
//! values.

mod calibration;
mod detections;
mod method;
pub mod parse;
mod scene;

pub use calibration::{CalibrationArgs, RigArgs};
pub use detections::DetectionArgs;
pub use method::{MethodArgs, TrackArgs, checkpoint_reader, flag_error, load_model, pipeline};
pub use scene::{SceneArgs, scene_set};

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, Parser};
    use sweeppose_io::calibration::CalibrationOptions;

    /// The shared argument groups alone, to parse their defaults.
    #[derive(Parser)]
    struct Shared {
        #[command(flatten)]
        calib: CalibrationArgs,
        #[command(flatten)]
        input: DetectionArgs,
        #[command(flatten)]
        tracking: TrackArgs,
    }

    #[test]
    fn the_groups_defaults_are_the_librarys() {
        let args = Shared::try_parse_from(["x"]).unwrap();
        assert_eq!(args.calib.options(), CalibrationOptions::default());
        assert_eq!(args.input.options(), sweeppose_io::detections::DetectionOptions::default());
        let options = args.tracking.apply(sweeppose_core::Options::default());
        assert_eq!(options, sweeppose_core::Options::default());
        let help = Shared::command().render_long_help().to_string();
        for shown in ["[default: auto]", "[default: m]", "[default: 500]", "[default: 0.005]"] {
            assert!(help.contains(shown), "{shown} in:\n{help}");
        }
        let smoothed = Shared::try_parse_from(["x", "--track", "--smooth"]).unwrap();
        let options = smoothed.tracking.apply(sweeppose_core::Options::default());
        let want = sweeppose_core::TrackerConfig {
            smoothing: Some(sweeppose_core::track::OneEuroConfig::default()),
            ..Default::default()
        };
        assert_eq!(options.tracker(), Some(want));
    }
}
