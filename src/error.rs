//! The one error type of the crate.
//!
//! Every fallible public function returns [`Result`]. Library code never panics on user input:
//! corrupt or truncated files, empty or flat images, images without features, descriptors of the
//! wrong length and non-finite model outputs all come back as one of these variants, naming the
//! file or the parameter at fault.

use std::path::{Path, PathBuf};

/// Errors returned by thermal-vpr.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An operating-system error while reading or writing `path`.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// An image file that could not be decoded (unreadable, truncated, corrupt).
    #[error("{}: cannot decode image: {reason}", path.display())]
    ImageDecode {
        /// The image file.
        path: PathBuf,
        /// What the decoder reported.
        reason: String,
    },

    /// An image file that decodes but holds something thermal-vpr does not accept
    /// (colour, floating point, more than 16 bits, ...).
    #[error("{}: unsupported image: {reason}", path.display())]
    UnsupportedImage {
        /// The image file.
        path: PathBuf,
        /// Why it is not accepted.
        reason: String,
    },

    /// An in-memory image whose size or contents cannot be used (zero size, buffer length
    /// not matching width × height, smaller than an algorithm's minimum).
    #[error("invalid image: {0}")]
    InvalidImage(String),

    /// A parameter outside its documented range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter's name as it appears in the API or on the command line.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },

    /// A descriptor of the wrong length (ORB descriptors are 32 bytes).
    #[error("descriptor length {got} bytes, expected {expected}")]
    DescriptorLength {
        /// The length required.
        expected: usize,
        /// The length given.
        got: usize,
    },

    /// A file of ours or of a peer library (vocabulary, database, pose CSV, ...) that is
    /// malformed: bad magic, unsupported version, truncation, an out-of-range field (a checksum
    /// mismatch is [`Error::Checksum`]). `source` names the file (or "<memory>" for a byte
    /// slice); `location` is a line or byte offset where one is known.
    #[error("{source_name}{}: {reason}", location.as_ref().map(|l| format!(" ({l})")).unwrap_or_default())]
    Format {
        /// The file (or "<memory>").
        source_name: String,
        /// "line 12", "byte 4096", ... where known.
        location: Option<String>,
        /// What is wrong.
        reason: String,
    },

    /// A checksummed file (vocabulary, database, loop-detector state) whose stored checksum
    /// does not match its bytes: the file is corrupt (a torn copy, a flipped bit). Nothing of it
    /// was used.
    #[error("{source_name} (byte {at}): checksum mismatch (stored {stored:#x}, computed {computed:#x}): the file is corrupt")]
    Checksum {
        /// The file (or "<memory>").
        source_name: String,
        /// Byte offset of the stored checksum.
        at: u64,
        /// The checksum the file stores.
        stored: u64,
        /// The checksum of its bytes.
        computed: u64,
    },

    /// A file built on another vocabulary than the one given (a database or a loop-detector
    /// state records the [`Vocabulary::fingerprint`](crate::Vocabulary::fingerprint) of the
    /// vocabulary its vectors came from): its word ids would mean other words.
    #[error("{source_name}: vocabulary fingerprint mismatch: the file was built with {found:#018x}, the vocabulary given is {expected:#018x} (use the vocabulary it was built with, or build it again over this one)")]
    VocabularyMismatch {
        /// The file (or "<memory>").
        source_name: String,
        /// The fingerprint the file records.
        found: u64,
        /// The fingerprint of the vocabulary given.
        expected: u64,
    },

    /// A dataset folder that lacks a file or sequence, or whose files disagree.
    #[error("dataset {}: {reason}", path.display())]
    Dataset {
        /// The file or folder concerned.
        path: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },

    /// A learned model that cannot be loaded or run, or that produced non-finite output.
    #[error("model {}: {reason}", path.display())]
    Model {
        /// The model file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },

    /// ONNX Runtime, the shared library the `onnx` feature loads at run time, could not be
    /// found or loaded. The message says where it looked and how to get the library.
    #[error("ONNX Runtime: {0}")]
    OnnxRuntime(String),

    /// An output path that names one of the inputs (the same file, links followed; see
    /// [`atomic::ensure_not_input`](crate::atomic::ensure_not_input)): writing it would
    /// destroy the input. Nothing was written.
    #[error("{}: is the same file as the input {}; refusing to overwrite an input", output.display(), input.display())]
    OutputIsInput {
        /// The output path given.
        output: PathBuf,
        /// The input it is the same file as.
        input: PathBuf,
    },

    /// An operation that needs data and got none (no images to train on, an empty
    /// vocabulary, a database with no entries where one is required, ...).
    #[error("empty input: {0}")]
    Empty(String),
}

/// Shorthand for `std::result::Result<T, thermal_vpr::Error>`.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// An [`Error::InvalidParameter`].
    pub fn param(name: &'static str, reason: impl Into<String>) -> Self {
        Error::InvalidParameter {
            name,
            reason: reason.into(),
        }
    }

    /// An [`Error::Format`] without a location.
    pub fn format(source_name: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Format {
            source_name: source_name.into(),
            location: None,
            reason: reason.into(),
        }
    }

    /// An [`Error::Format`] at a location ("line 3", "byte 120").
    pub fn format_at(
        source_name: impl Into<String>,
        location: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Error::Format {
            source_name: source_name.into(),
            location: Some(location.into()),
            reason: reason.into(),
        }
    }
}
