//! # thermal-vpr
//!
//! Place recognition on thermal-infrared (TIR) images, classical-first: ORB features and a
//! hierarchical DBoW2-style vocabulary tree with TF-IDF scoring, fed by thermal preprocessors
//! (min-max AGC, fixed-window rescale, the Shin affine transform, CLAHE, histogram
//! equalisation and an optional learned translator).
//!
//! The data path:
//!
//! ```text
//! ThermalFrame (u16 counts) ─▶ Preprocessor ─▶ GrayImage (u8) ─▶ Extractor ─▶ Features
//! ```
//!
//! Without default features only the core is built: [`frame`], [`preprocess`], [`features`],
//! [`vocabulary`], [`bow`], [`scoring`], [`database`] and [`loop_closure`]. The Cargo features
//! `dataset` (sequence readers and ground truth), `synth` (the synthetic thermal world) and
//! `eval` (the evaluation harness) add the modules of the same names on top of it; all three
//! are default.
#![warn(missing_docs)]

mod atomic;
pub mod bow;
pub mod database;
#[cfg(feature = "dataset")]
pub mod dataset;
mod envelope;
pub mod error;
#[cfg(feature = "eval")]
pub mod eval;
pub mod features;
pub mod frame;
pub mod loop_closure;
pub mod pipeline;
mod prefetch;
pub mod preprocess;
pub mod progress;
pub mod scoring;
mod stats;
#[cfg(feature = "synth")]
pub mod synth;
pub mod vocabulary;

pub use database::{Database, DirectIndex, EntryId, QueryResult};
pub use error::{Error, Result};
pub use features::{Descriptor, Extractor, Features, KeyPoint};
pub use frame::{GrayImage, ThermalFrame};
pub use pipeline::{Pipeline, PipelineSpec};
pub use preprocess::Preprocessor;
pub use progress::{NoProgress, Progress};
pub use vocabulary::Vocabulary;
