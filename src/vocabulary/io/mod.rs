//! Vocabulary files.
//!
//! | format | module | read | write |
//! |---|---|---|---|
//! | thermal-vpr native, laid out like the in-memory tree (a few bulk reads, one checksum pass, one validation pass) | [`native`] | yes | yes |
//! | ORB-SLAM's `ORBvoc.txt` text (DBoW2 `saveToTextFile` / `loadFromTextFile`) | [`orbvoc`] | yes | yes |
//! | ORB-SLAM3's binary `.bin` (`saveToBinaryFile` / `loadFromBinaryFile`) | [`orbslam3`] | yes | yes |
//! | DBoW2's OpenCV YAML `.yml` / `.yml.gz` (DBoW3's YAML too) | [`dbow2_yaml`] | yes | no |
//! | DBoW3's binary, plain or QuickLZ-compressed | [`dbow3`] | yes | no |
//! | fbow's binary | [`fbow`] | yes | no |
//!
//! [`Vocabulary::load_any`](crate::Vocabulary::load_any) reads them all, telling the format
//! from the content ([`format`](mod@format)) after removing gzip and tar wrappers ([`container`]);
//! [`Vocabulary::save_any`](crate::Vocabulary::save_any) writes by an unambiguous extension
//! (see [`any`]).
//!
//! Every loader treats its input as hostile: counts are checked against the input's size
//! before anything is allocated, decompression is capped, the structure is validated before
//! use, and every defect is a typed [`Error::Format`](crate::Error::Format) naming the file
//! and a byte offset or line.

pub mod any;
pub(crate) mod builder;
pub mod container;
pub mod dbow2_yaml;
pub mod dbow3;
pub mod fbow;
pub mod format;
pub mod native;
pub mod orbslam3;
pub mod orbvoc;

pub use format::VocabularyFormat;

/// The format of uncompressed vocabulary content, from its first bytes
/// ([`VocabularyFormat::detect`]).
pub fn detect(bytes: &[u8]) -> Option<VocabularyFormat> {
    format::detect(bytes)
}
