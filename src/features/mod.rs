//! Feature extraction: keypoints, 256-bit descriptors and the [`Extractor`] trait, with a
//! native pure-Rust ORB ([`orb`]) and, behind the `opencv` feature, OpenCV's ORB.

mod descriptor;
mod extractor;
pub(crate) mod hamming;
mod keypoint;
#[cfg(feature = "opencv")]
pub mod opencv;
pub mod orb;
pub(crate) mod simd;

pub use descriptor::{Descriptor, DESCRIPTOR_BYTES};
pub use extractor::{Extractor, Features};
pub use keypoint::KeyPoint;
pub use orb::{KeypointSelection, OrbExtractor, OrbParams, ScoreType};
