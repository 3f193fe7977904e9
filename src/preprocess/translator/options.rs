//! Settings of the learned translator that are not part of its textual spec.

use std::path::PathBuf;

use super::device::ExecutionDevice;

/// How a translator is loaded and run. The model, the mode and the style come from the spec
/// (`translator:MODEL[:symmetric|:asymmetric][:style=...]`); everything else is here.
///
/// This type exists with and without the `onnx` feature, so that
/// [`PreprocessSpec::build`](crate::preprocess::PreprocessSpec::build) has one signature.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TranslatorOptions {
    /// The ONNX Runtime shared library (a file, or a folder holding it). `None` searches the
    /// environment, the fetched copy and the Python package (see
    /// [`LibrarySearch`](super::LibrarySearch)).
    pub onnxruntime: Option<PathBuf>,
    /// ONNX Runtime intra-op threads for one model run (default 2). Inter-op parallelism is
    /// off (one thread), as the graphs are a single chain.
    pub threads: usize,
    /// Min-max stretch each translated image before quantising it to 8 bits, as MUNIT's
    /// `test.py` does through `save_image(normalize=True)` (default on).
    pub stretch: bool,
    /// A folder where translated frames are cached, keyed by the model, the style and the
    /// frame ([`TranslationCache`](super::TranslationCache)); `None`: no cache.
    pub cache_dir: Option<PathBuf>,
    /// Where the model runs (default: the CPU). See [`ExecutionDevice`].
    pub device: ExecutionDevice,
}

impl Default for TranslatorOptions {
    fn default() -> Self {
        Self {
            onnxruntime: None,
            threads: 2,
            stretch: true,
            cache_dir: None,
            device: ExecutionDevice::Cpu,
        }
    }
}
