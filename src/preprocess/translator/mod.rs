//! The learned translator preprocessor: a night-to-day image-to-image generator (MUNIT-type
//! with a style code, or CycleGAN-type without) exported to ONNX and run with ONNX Runtime
//! through ort (feature `onnx`).
//!
//! The recipe, from raw counts to the 8-bit image the features are extracted from:
//!
//! 1. per-image min-max of the counts to `[-1, 1]`, antialiased bilinear resize to the model's
//!    `H × W`, replicated to 3 channels if the model takes 3 ([`frame_to_input`]; identical to
//!    the training side's preprocessing);
//! 2. one model run, with the style code `s` `[1, D, 1, 1]` for MUNIT-type models (from a
//!    styles file, a seed, a name or the default: [`resolve_style`]);
//! 3. `(y + 1)/2`, optional per-image min-max stretch (MUNIT's `test.py`, on by default),
//!    ×255 and rounding, channel mean, resize back to the frame's size
//!    ([`output_to_gray`]); a non-finite output is an error naming the model.
//!
//! Modes ([`TranslatorMode`](crate::preprocess::TranslatorMode)): *symmetric* translates query
//! and database frames with one style, *asymmetric* only the queries (the database gets
//! min-max AGC); `Translator::pair` gives the [`PreprocessorPair`](crate::preprocess::PreprocessorPair)
//! for the evaluation.
//!
//! ONNX Runtime is loaded at run time (ort's `load-dynamic`): see [`LibrarySearch`] for where
//! it is looked for and `OnnxRuntime` for the once-per-process initialisation. The model
//! interface checks are in [`ModelInfo`].
//!
//! Translations are cached on disk when a cache folder is given ([`TranslationCache`], keyed
//! by the model, the style and the frame).
//!
//! The parts that do not need ONNX Runtime (locating it, styles, the tensor mapping, model
//! interface checks, options, the cache) are compiled without the `onnx` feature too.

mod cache;
mod device;
mod locate;
mod mapping;
mod model;
mod options;
mod resample;
#[cfg(feature = "onnx")]
mod runtime;
mod style;
#[cfg(feature = "onnx")]
mod translate;

pub use cache::{frame_key, translator_key, TranslationCache, TRANSLATION_REVISION};
pub use device::{ExecutionDevice, DEVICE_ENV};
pub use locate::{
    locate_onnxruntime, LibrarySearch, LibrarySource, LocatedLibrary, PythonLookup, FETCHED_DIR,
    ONNXRUNTIME_VERSION,
};
pub use mapping::{frame_to_input, output_to_gray, InputLayout, OutputMapping};
pub use model::{ModelInfo, ModelKind, TensorDesc};
pub use options::TranslatorOptions;
pub use resample::resize_plane;
#[cfg(feature = "onnx")]
pub use runtime::OnnxRuntime;
pub use style::{resolve_style, seeded_style, StyleBook};
#[cfg(feature = "onnx")]
pub use translate::{OutputTensor, Translator};
