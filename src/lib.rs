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
//!     ─▶ Vocabulary ─▶ BowVector ─▶ Database ─▶ ranked entries (─▶ LoopDetector)
//! ```
//!
//! [`Pipeline`] runs the first stages as one object. End to end, from frames to a query:
//!
//! ```
//! use std::sync::Arc;
//! use thermal_vpr::preprocess::Role;
//! use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
//! use thermal_vpr::{NoProgress, PipelineSpec, ThermalFrame};
//!
//! # fn main() -> thermal_vpr::Result<()> {
//! // Raw 14-bit frames (here made up: 4×4-pixel blocks of hashed intensity; use
//! // `ThermalFrame::load("frame.png")` for files).
//! let frame = |seed: u64| {
//!     let (w, h) = (160, 128);
//!     let counts = (0..w * h)
//!         .map(|i| {
//!             let z = ((i % w) / 4 + 1000 * ((i / w) / 4)) as u64 ^ (seed << 40);
//!             let z = (z ^ (z >> 31)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
//!             3000 + ((z >> 40) % 2000) as u16
//!         })
//!         .collect();
//!     ThermalFrame::new(w as u32, h as u32, 14, counts)
//! };
//! let frames = (0..8).map(frame).collect::<thermal_vpr::Result<Vec<_>>>()?;
//!
//! // Min-max AGC, the native ORB (ORB-SLAM2 selection), 1000 features.
//! let pipeline = PipelineSpec::default().build(&[], &Default::default())?;
//!
//! // A vocabulary of 10³ words trained on the frames' descriptors.
//! let descriptors: Vec<_> = pipeline
//!     .features_all(&frames[..], Role::Database, &NoProgress)?
//!     .into_iter()
//!     .map(|f| f.descriptors)
//!     .collect();
//! let params = TrainParams { k: 10, depth: 3, ..TrainParams::default() };
//! let vocabulary = Arc::new(Vocabulary::train(&descriptors, &params, &NoProgress)?);
//!
//! // Index every frame (entry i is frame i), then query with one of them.
//! let pipeline = pipeline.with_vocabulary(vocabulary);
//! let database = pipeline.index(&frames[..], &NoProgress)?;
//! let best = pipeline.query(&database, &frames[5], 3)?;
//! assert_eq!(best[0].entry, 5);
//! # Ok(()) }
//! ```
//!
//! Without default features only the core is built: [`frame`], [`preprocess`], [`features`],
//! [`vocabulary`], [`bow`], [`scoring`], [`database`] and [`loop_closure`]. The Cargo features
//! `dataset` (sequence readers and ground truth), `synth` (the synthetic thermal world) and
//! `eval` (the evaluation harness) add the modules of the same names on top of it; all three
//! are default.
#![warn(missing_docs)]

pub mod atomic;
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
mod rng;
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
pub use vocabulary::{Vocabulary, VocabularyFormat};
