//! Preprocessors: raw thermal counts in, an 8-bit image out.
//!
//! Every preprocessor implements [`Preprocessor`] and documents its exact formula:
//! [`Rescale`] (min-max AGC, percentile clipping, fixed window), [`ShinAffine`],
//! [`Clahe`] and [`HistogramEqualisation`]. All of them give a defined output for a flat frame
//! (max == min): never NaN, never a division by zero. [`PreprocessSpec`] parses the textual
//! form the command line uses (`minmax`, `percentile:1,99`, `shin`, `clahe`, `translator:...`,
//! ...) and builds a [`PreprocessorPair`], one preprocessor per [`Role`] (query or database):
//! the same one for both sides except for the asymmetric translator. The learned
//! [`translator`] (feature `onnx`) runs an ONNX generator with ONNX Runtime.

mod clahe;
mod histeq;
mod rescale;
mod role;
mod shin;
mod spec;
pub mod translator;

pub use clahe::Clahe;
pub use histeq::HistogramEqualisation;
pub use rescale::Rescale;
pub use role::{PreprocessorPair, Role};
pub use shin::{AffineEstimator, ReferenceStats, ShinAffine};
pub use spec::{PreprocessSpec, ShinReference, StyleChoice, TranslatorMode};
pub use translator::{ExecutionDevice, TranslatorOptions};

use crate::error::Result;
use crate::frame::{GrayImage, ThermalFrame};

/// Turns a raw thermal frame into an 8-bit grey image.
///
/// Implementations are `Send + Sync` and deterministic: the same frame always gives the same
/// image, so datasets can be processed in parallel.
pub trait Preprocessor: Send + Sync {
    /// A short name for reports and file names ("minmax", "percentile:1,99", "clahe", ...).
    fn name(&self) -> String;

    /// Converts one frame.
    fn apply(&self, frame: &ThermalFrame) -> Result<GrayImage>;
}
