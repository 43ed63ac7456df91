//! From options to a pipeline: the model resolved (file, shipped name, fast
//! variant, checkpoint), the kernel (the one read of `SWEEPPOSE_KERNEL`), the
//! builder fed, after [`Options::check`].

use std::path::PathBuf;

use super::{CheckpointReader, KERNEL_ENV, Method, Options, OptionsError};
use crate::config::SweepConfig;
use crate::nets::shipped::{FastVariant, fast_variant_of, shipped_model};
use crate::nets::{Kernel, Model};
use crate::pipeline::Pipeline;
use crate::rig::Rig;
use crate::triangulate::TriangulationConfig;

impl Options {
    /// The model the options name, resolved: the fast variant where asked,
    /// a file, a shipped name, a checkpoint through `checkpoint`. `None` for
    /// the methods without one.
    ///
    /// # Errors
    /// As [`Options::pipeline_with`], for the model.
    pub fn load_model(
        &self,
        checkpoint: Option<CheckpointReader<'_>>,
    ) -> Result<Option<Model>, OptionsError> {
        let Some(path) = self.model_path()? else {
            return Ok(None);
        };
        if !path.exists()
            && let Some(model) = path.to_str().and_then(shipped_model)
        {
            return Ok(Some(model?));
        }
        if path.extension().is_some_and(|e| e == "ckpt") {
            let Some(read) = checkpoint else {
                return Err(OptionsError::Checkpoint { path });
            };
            return read(&path).map(Some).map_err(|source| OptionsError::Other { source });
        }
        if !path.exists() && path.components().count() == 1 && path.extension().is_none() {
            // A bare word that is no file: most likely a misspelt shipped name.
            return Err(OptionsError::NoModel { path });
        }
        Ok(Some(Model::load(&path)?))
    }

    /// The model file or shipped name the sweep will load (the fast variant
    /// with `fast`); `None` for learning-free and triangulation.
    ///
    /// # Errors
    /// `fast` for a model with no fast variant.
    pub fn model_path(&self) -> Result<Option<PathBuf>, OptionsError> {
        if self.method != Method::Sweep {
            return Ok(None);
        }
        let given = self.model.clone().unwrap_or_else(|| PathBuf::from("generic"));
        if !self.fast {
            return Ok(Some(given));
        }
        match fast_variant_of(&given) {
            Some(FastVariant::File(path)) => Ok(Some(path)),
            Some(FastVariant::Shipped(name)) => Ok(Some(name.into())),
            None => Err(OptionsError::NoFastVariant { model: given }),
        }
    }

    /// The method's name for tables: the model's path or name, or the method.
    pub fn method_name(&self) -> String {
        match self.model_path() {
            Ok(Some(p)) => p.display().to_string(),
            _ if self.method == Method::Triangulation => "triangulation (baseline)".into(),
            _ => self.method.name().into(),
        }
    }

    /// The engine's kernel: [`Options::kernel`], else `SWEEPPOSE_KERNEL`,
    /// else [`Kernel::best`].
    ///
    /// # Errors
    /// An unknown kernel name in the environment, or a kernel this CPU lacks.
    pub fn resolve_kernel(&self) -> Result<Kernel, OptionsError> {
        let (kernel, from, name) = match self.kernel {
            Some(k) => (k, "kernel", k.name().to_string()),
            None => match std::env::var(KERNEL_ENV) {
                Ok(name) => {
                    let name = name.trim().to_string();
                    let Some(k) = Kernel::from_name(&name) else {
                        return Err(OptionsError::UnknownKernel { from: KERNEL_ENV, name });
                    };
                    (k, KERNEL_ENV, name)
                }
                Err(_) => return Ok(Kernel::best()),
            },
        };
        if !kernel.is_available() {
            return Err(OptionsError::KernelUnavailable { from, name });
        }
        Ok(kernel)
    }

    /// The pipeline these options ask for on `rig`; `.ckpt` models are
    /// refused (see [`Options::pipeline_with`]).
    ///
    /// # Errors
    /// As [`Options::check`]; a model that cannot be read; a kernel this
    /// CPU lacks; a rig the method cannot run on ([`PipelineError`](crate::PipelineError)).
    pub fn pipeline(&self, rig: impl Into<std::sync::Arc<Rig>>) -> Result<Pipeline, OptionsError> {
        self.pipeline_with(rig, None)
    }

    /// [`Options::pipeline`], reading training checkpoints with `checkpoint`.
    ///
    /// # Errors
    /// As [`Options::pipeline`].
    pub fn pipeline_with(
        &self,
        rig: impl Into<std::sync::Arc<Rig>>,
        checkpoint: Option<CheckpointReader<'_>>,
    ) -> Result<Pipeline, OptionsError> {
        self.check()?;
        let rig: std::sync::Arc<Rig> = rig.into();
        let cameras = rig.len();
        let mut builder = Pipeline::builder(rig).kernel(self.resolve_kernel()?);
        builder = match self.method {
            Method::Sweep => {
                let model = self
                    .load_model(checkpoint)?
                    .ok_or(OptionsError::Needs { option: "method", needs: "a model" })?;
                builder.model(model)
            }
            Method::LearningFree => builder.learning_free(self.learning_free_config()),
            Method::Triangulation => builder.triangulation(TriangulationConfig::default()),
        };
        if let Some(range) = self.depth_range {
            builder = builder.depth_range_mm(range);
        }
        if let Some(t) = self.fusion_threshold {
            builder = builder.fusion_threshold_mm(t);
        }
        if let Some(m) = self.min_views {
            builder = builder.min_views(m);
        }
        if let Some(on) = self.refine {
            builder = builder.refine(on);
        }
        if let Some(k) = self.joint_views_on(cameras) {
            builder = builder.joint_views(k);
        }
        if let Some(k) = self.reference_views {
            builder = builder.reference_views(k);
        }
        if let Some(k) = self.target_views_on(cameras) {
            builder = builder.target_views(k);
        }
        if let Some(t) = self.tracker() {
            builder = builder.tracking(t);
        }
        if let Some(o) = self.offline_smoothing() {
            builder = builder.offline_smoothing(o);
        }
        Ok(builder.output_skeleton(self.output_skeleton).options(self.clone()).build()?)
    }

    /// The learning-free sweep: [`SweepConfig::default`] with the shape
    /// options applied.
    fn learning_free_config(&self) -> SweepConfig {
        let mut config = SweepConfig::default();
        if let Some(d) = self.depth_planes {
            config.depth_planes = d;
        }
        if let Some(d) = self.relative_planes {
            config.relative_planes = d;
        }
        if let Some(f) = self.score_function {
            config.score_function = f;
        }
        if let Some([p, j]) = self.sigmas {
            config.pose_sigma = p;
            config.joint_sigma = j;
        }
        config
    }
}

#[cfg(test)]
mod tests {
    use super::super::OutputSkeleton;
    use super::*;
    use crate::temporal::OfflineSmoothing;
    use crate::test_support::shelf_rig;
    use crate::track::TrackerConfig;

    #[test]
    fn a_rig_of_many_cameras_runs_fewer_joint_and_target_views_unless_told() {
        use crate::options::{LARGE_RIG_CAMERAS, LARGE_RIG_JOINT_VIEWS, LARGE_RIG_TARGET_VIEWS};
        use rand::SeedableRng;
        let rig = |n: usize| {
            let config =
                crate::synth::rigs::RandomRigConfig { cameras: [n, n], ..Default::default() };
            crate::synth::rigs::random_rig(&config, &mut rand::rngs::StdRng::seed_from_u64(3))
        };
        let joint_views =
            |o: &Options, n: usize| o.pipeline(rig(n)).unwrap().config().unwrap().joint_views;
        let default = Options::default();
        assert_eq!(joint_views(&default, LARGE_RIG_CAMERAS), None);
        assert_eq!(joint_views(&default, LARGE_RIG_CAMERAS + 1), Some(LARGE_RIG_JOINT_VIEWS));
        let every = Options { joint_views: Some(64), ..Options::default() };
        assert_eq!(joint_views(&every, 12), Some(64));
        let three = Options { joint_views: Some(3), ..Options::default() };
        assert_eq!(joint_views(&three, 4), Some(3));
        let baseline = Options { method: crate::Method::Triangulation, ..Options::default() };
        assert_eq!(baseline.joint_views_on(31), None);
        // The seed cameras follow the same rule.
        let seeds =
            |o: &Options, n: usize| o.pipeline(rig(n)).unwrap().config().unwrap().target_views;
        assert_eq!(seeds(&default, LARGE_RIG_CAMERAS), None);
        assert_eq!(seeds(&default, LARGE_RIG_CAMERAS + 1), Some(LARGE_RIG_TARGET_VIEWS));
        let every = Options { target_views: Some(64), ..Options::default() };
        assert_eq!(seeds(&every, 12), Some(64));
        assert_eq!(baseline.target_views_on(31), None);
    }

    #[test]
    fn the_default_pipeline_is_the_generic_model_tracked_and_smoothed() {
        let pipe = Options::default().pipeline(shelf_rig()).unwrap();
        let generic = shipped_model("generic").unwrap().unwrap();
        let config = pipe.config().unwrap();
        assert_eq!(config.depth_planes, generic.config.depth_planes);
        assert_eq!(config.fusion, generic.config.fusion);
        assert_eq!(pipe.tracking(), Some(&TrackerConfig::default()));
        assert_eq!(pipe.offline_smoothing(), Some(&OfflineSmoothing::default()));
        assert_eq!(pipe.output_skeleton(), OutputSkeleton::Input);
        let per_frame = Options::default().per_frame().pipeline(shelf_rig()).unwrap();
        assert!(per_frame.tracking().is_none() && per_frame.offline_smoothing().is_none());
    }

    #[test]
    fn models_resolve_by_file_shipped_name_fast_variant_and_checkpoint() {
        let root = crate::test_support::repo_root();
        let file =
            Options { model: Some(root.join("models/shelf.safetensors")), ..Options::default() };
        assert_eq!(
            file.load_model(None).unwrap().unwrap().config,
            shipped_model("shelf").unwrap().unwrap().config
        );
        let fast = Options { model: Some("shelf".into()), fast: true, ..Options::default() };
        assert_eq!(fast.model_path().unwrap(), Some(PathBuf::from("shelf-fast")));
        let none =
            Options { model: Some("mine.safetensors".into()), fast: true, ..Options::default() };
        assert!(matches!(none.model_path(), Err(OptionsError::NoFastVariant { .. })));
        let typo = Options { model: Some("genric".into()), ..Options::default() };
        let err = typo.load_model(None).unwrap_err();
        assert!(err.to_string().contains("not a shipped model"), "{err}");
        let ckpt = Options { model: Some("run/step.ckpt".into()), ..Options::default() };
        assert!(matches!(ckpt.load_model(None), Err(OptionsError::Checkpoint { .. })));
        let read: CheckpointReader = &|_| Ok(shipped_model("campus").unwrap().unwrap());
        assert!(ckpt.load_model(Some(read)).unwrap().is_some());
        let free = Options { method: Method::LearningFree, ..Options::default() };
        assert!(free.load_model(None).unwrap().is_none());
    }
}
