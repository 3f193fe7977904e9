//! [`PipelineSpec`]: a pipeline's front end (preprocessor, extractor, feature count, keypoint
//! selection) as plain values, the form the command line takes and a database's
//! [manifest](crate::database::Manifest) records, so that queries are described exactly as
//! the database's frames were.

use std::str::FromStr;
use std::sync::Arc;

use super::Pipeline;
use crate::error::{Error, Result};
use crate::features::orb::{OrbExtractor, OrbParams};
use crate::features::Extractor;
use crate::frame::ThermalFrame;
use crate::preprocess::{PreprocessSpec, ShinReference, TranslatorOptions};

/// Which ORB implementation describes the frames.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum ExtractorKind {
    /// thermal-vpr's pure-Rust ORB ([`OrbExtractor`]).
    #[default]
    Native,
    /// OpenCV's `cv::ORB` (the reference; needs the `opencv` feature).
    Opencv,
}

/// Which keypoint selection the ORB uses.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum SelectionMode {
    /// OpenCV's: one FAST threshold (20), the best corners by Harris score
    /// ([`OrbParams::opencv_defaults`]).
    Opencv,
    /// ORB-SLAM2's: FAST per grid cell with a fallback threshold (20, then 7) and a quadtree
    /// ([`OrbParams::orbslam_defaults`]); it suits low-contrast thermal frames.
    #[default]
    Orbslam,
}

impl FromStr for ExtractorKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "native" => Ok(Self::Native),
            "opencv" => Ok(Self::Opencv),
            _ => Err(Error::param(
                "extractor",
                format!("'{s}' is not an extractor (native, opencv)"),
            )),
        }
    }
}

impl FromStr for SelectionMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "opencv" => Ok(Self::Opencv),
            "orbslam" => Ok(Self::Orbslam),
            _ => Err(Error::param(
                "mode",
                format!("'{s}' is not a keypoint selection (opencv, orbslam)"),
            )),
        }
    }
}

/// A pipeline's front end as plain values: the preprocessor spec (see
/// [`PreprocessSpec`]), the ORB implementation, the number of features per frame and the
/// keypoint selection. The default is min-max AGC, the native ORB, 1000 features and
/// ORB-SLAM2's selection.
#[derive(Clone, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineSpec {
    /// The preprocessor spec, e.g. `minmax`, `clahe:2,8x8`, `translator:MODEL`.
    pub preprocess: String,
    /// The ORB implementation.
    pub extractor: ExtractorKind,
    /// Features per frame (≥ 1).
    pub features: usize,
    /// The keypoint selection.
    pub selection: SelectionMode,
}

impl Default for PipelineSpec {
    fn default() -> Self {
        Self {
            preprocess: "minmax".into(),
            extractor: ExtractorKind::Native,
            features: 1000,
            selection: SelectionMode::Orbslam,
        }
    }
}

impl PipelineSpec {
    /// Checks the spec without building anything: the preprocessor spec parses and the
    /// feature count is at least 1.
    pub fn validate(&self) -> Result<()> {
        self.preprocess.parse::<PreprocessSpec>()?;
        if self.features == 0 {
            return Err(Error::param("features", "must be at least 1"));
        }
        Ok(())
    }

    /// The ORB parameters: the selection's defaults with [`features`](Self::features).
    pub fn orb_params(&self) -> OrbParams {
        let base = match self.selection {
            SelectionMode::Opencv => OrbParams::opencv_defaults(),
            SelectionMode::Orbslam => OrbParams::orbslam_defaults(),
        };
        base.with_n_features(self.features)
    }

    /// True when the preprocessor takes its reference from a set of frames (`shin` without
    /// arguments: the pooled statistics of the database frames).
    pub fn needs_reference_frames(&self) -> Result<bool> {
        Ok(matches!(
            self.preprocess.parse::<PreprocessSpec>()?,
            PreprocessSpec::Shin(ShinReference::Database)
        ))
    }

    /// The extractor.
    ///
    /// Fails with [`Error::InvalidParameter`] for a bad feature count, or for the OpenCV ORB
    /// in a build without the `opencv` feature.
    pub fn build_extractor(&self) -> Result<Arc<dyn Extractor>> {
        if self.features == 0 {
            return Err(Error::param("features", "must be at least 1"));
        }
        let params = self.orb_params();
        match self.extractor {
            ExtractorKind::Native => Ok(Arc::new(OrbExtractor::new(params)?)),
            #[cfg(feature = "opencv")]
            ExtractorKind::Opencv => Ok(Arc::new(crate::features::opencv::OpenCvOrb::new(params)?)),
            #[cfg(not(feature = "opencv"))]
            ExtractorKind::Opencv => Err(Error::param(
                "extractor",
                "this build has no `opencv` feature (cargo build --features opencv)",
            )),
        }
    }

    /// The pipeline without a vocabulary (add one with [`Pipeline::with_vocabulary`]),
    /// recording this spec ([`Pipeline::spec`]).
    /// `reference` holds the frames a `shin` spec without arguments takes its statistics from
    /// (the database's); `translator` configures a `translator:` spec.
    pub fn build(
        &self,
        reference: &[&ThermalFrame],
        translator: &TranslatorOptions,
    ) -> Result<Pipeline> {
        let spec: PreprocessSpec = self.preprocess.parse()?;
        let preprocessors = spec.build(reference, translator)?;
        Ok(Pipeline::new(preprocessors, self.build_extractor()?).with_spec(self.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_minmax_native_orbslam_1000() {
        let s = PipelineSpec::default();
        s.validate().unwrap();
        assert_eq!(
            s.orb_params(),
            OrbParams::orbslam_defaults().with_n_features(1000)
        );
        assert!(!s.needs_reference_frames().unwrap());
    }

    #[test]
    fn bad_specs_are_refused() {
        let bad = PipelineSpec {
            preprocess: "nope".into(),
            ..Default::default()
        };
        assert!(bad.validate().is_err());
        let zero = PipelineSpec {
            features: 0,
            ..Default::default()
        };
        assert!(matches!(
            zero.validate(),
            Err(Error::InvalidParameter {
                name: "features",
                ..
            })
        ));
        assert!(zero.build_extractor().is_err());
        assert!("sift".parse::<ExtractorKind>().is_err());
        assert_eq!(
            "orbslam".parse::<SelectionMode>().unwrap(),
            SelectionMode::Orbslam
        );
    }

    #[test]
    fn json_round_trips_and_refuses_unknown_fields() {
        let s = PipelineSpec {
            preprocess: "clahe".into(),
            extractor: ExtractorKind::Opencv,
            features: 500,
            selection: SelectionMode::Opencv,
        };
        let j = serde_json::to_string(&s).unwrap();
        assert!(j.contains("\"opencv\""), "{j}");
        assert_eq!(serde_json::from_str::<PipelineSpec>(&j).unwrap(), s);
        let extra = j.replace('}', ",\"x\":1}");
        assert!(serde_json::from_str::<PipelineSpec>(&extra).is_err());
    }
}
