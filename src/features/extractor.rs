//! The feature-extraction stage: an 8-bit image in, keypoints and descriptors out.

use super::{Descriptor, KeyPoint};
use crate::error::Result;
use crate::frame::GrayImage;

/// Keypoints with their descriptors, index-aligned (`descriptors[i]` describes
/// `keypoints[i]`).
///
/// With the `serde` feature: serialised as a struct of the two lists; deserialising refuses
/// lists of different lengths.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Features {
    /// The keypoints.
    pub keypoints: Vec<KeyPoint>,
    /// One descriptor per keypoint.
    pub descriptors: Vec<Descriptor>,
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Features {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        /// The serialised form (the derived one of `Features`), before it is checked.
        #[derive(serde::Deserialize)]
        #[serde(rename = "Features", deny_unknown_fields)]
        struct Raw {
            keypoints: Vec<KeyPoint>,
            descriptors: Vec<Descriptor>,
        }
        let Raw {
            keypoints,
            descriptors,
        } = Raw::deserialize(deserializer)?;
        if keypoints.len() != descriptors.len() {
            return Err(serde::de::Error::custom(format!(
                "Features: {} keypoints but {} descriptors",
                keypoints.len(),
                descriptors.len()
            )));
        }
        Ok(Features {
            keypoints,
            descriptors,
        })
    }
}

impl Features {
    /// Number of features.
    pub fn len(&self) -> usize {
        self.keypoints.len()
    }

    /// True when nothing was found (a flat or tiny image).
    pub fn is_empty(&self) -> bool {
        self.keypoints.is_empty()
    }
}

/// A feature extractor. Implementations are `Send + Sync` so that one extractor serves many
/// threads; an image with nothing to find gives an empty [`Features`], not an error.
pub trait Extractor: Send + Sync {
    /// A short name for reports ("native-orb", "opencv-orb").
    fn name(&self) -> &str;

    /// Detects keypoints and computes their descriptors.
    fn extract(&self, image: &GrayImage) -> Result<Features>;
}
