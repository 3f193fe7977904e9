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
#![warn(missing_docs)]

pub mod atomic;
pub mod bow;
pub mod database;
pub mod dataset;
mod envelope;
pub mod error;
pub mod eval;
pub mod features;
pub mod frame;
pub mod loop_closure;
mod prefetch;
pub mod preprocess;
mod rng;
pub mod scoring;
pub mod synth;
pub mod vocabulary;

pub use database::{Database, DirectIndex, EntryId, QueryResult};
pub use error::{Error, Result};
pub use features::{Descriptor, Extractor, Features, KeyPoint};
pub use frame::{GrayImage, ThermalFrame};
pub use preprocess::Preprocessor;
pub use vocabulary::Vocabulary;
