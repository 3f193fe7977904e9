//! The one entry point for reading a vocabulary in any format, and for writing one in any
//! writable format.
//!
//! Reading ([`Vocabulary::load_any`], [`Vocabulary::from_bytes_any`], and the `_as` forms
//! that take an explicit [`VocabularyFormat`]):
//!
//! 1. gzip and tar layers are removed, whatever the file is called ([`container`]);
//! 2. the format is detected from the content ([`VocabularyFormat::detect`]), or taken from
//!    the caller, never from the file name;
//! 3. the format's importer parses and validates it.
//!
//! A native file (not compressed) goes straight to [`Vocabulary::load`], which reads the
//! arrays into place. Errors name the path given (and the archive member, if any); content
//! that is no vocabulary gets an error listing the formats tried and the first bytes in hex
//! (never the raw bytes); a thermal-vpr database is named as such; recognised but
//! unsupported content (a zip archive, non-ORB descriptors) says so.
//!
//! Writing ([`Vocabulary::save_any`], [`Vocabulary::save_as`], [`Vocabulary::to_bytes_as`]):
//! native, `ORBvoc.txt` text or ORB-SLAM3 binary, chosen by the caller or by an unambiguous
//! extension (`.tvv`, `.txt`, `.bin`); any other extension is an error listing the choices.

use std::io::Read;
use std::path::Path;

use super::super::Vocabulary;
use super::container;
use super::format::{sniff, Sniff, VocabularyFormat};
use crate::error::{Error, Result};

/// The first bytes of `b` in hex, for messages.
fn first_bytes(b: &[u8]) -> String {
    if b.is_empty() {
        return "it is empty".into();
    }
    let hex: Vec<String> = b.iter().take(8).map(|c| format!("{c:02x}")).collect();
    format!("it starts with bytes {}", hex.join(" "))
}

/// "native (.tvv), ORBvoc.txt text (.txt), …" for messages.
fn tried() -> String {
    let mut v: Vec<&str> = VocabularyFormat::ALL
        .iter()
        .map(|f| f.description())
        .collect();
    v.push("and gzip/tar wrappers of these");
    v.join(", ")
}

fn parse_as(bytes: &[u8], format: VocabularyFormat, src: &str) -> Result<Vocabulary> {
    use VocabularyFormat as F;
    match format {
        F::Native => Vocabulary::from_bytes_named(bytes, src),
        F::OrbvocText => super::orbvoc::parse(bytes, src),
        F::OrbSlam3Bin => super::orbslam3::parse(bytes, src),
        F::Dbow2Yaml => super::dbow2_yaml::parse(bytes, src),
        F::Dbow3 => super::dbow3::parse(bytes, src),
        F::Fbow => super::fbow::parse(bytes, src),
    }
}

/// Detects (or takes) the format of `bytes` and parses them; `src` names the input.
fn decode(bytes: Vec<u8>, format: Option<VocabularyFormat>, src: &str) -> Result<Vocabulary> {
    let un = container::unwrap(bytes, src)?;
    let name = if un.layers.is_empty() {
        src.to_string()
    } else {
        format!("{src} ({})", un.layers.join(" > "))
    };
    let bytes = un.bytes;
    let found = sniff(&bytes);
    if let Some(f) = format {
        return parse_as(&bytes, f, &name).map_err(|e| match (e, found) {
            (
                Error::Format {
                    source_name,
                    location,
                    reason,
                },
                Sniff::Vocabulary(g),
            ) if g != f => Error::Format {
                source_name,
                location,
                reason: format!(
                    "{reason} (read as {}, as asked; its content looks like {})",
                    f.description(),
                    g.description()
                ),
            },
            (
                Error::Format {
                    source_name,
                    location,
                    reason,
                },
                Sniff::Database,
            ) => Error::Format {
                source_name,
                location,
                reason: format!("{reason} (this is a thermal-vpr database, not a vocabulary)"),
            },
            (e, _) => e,
        });
    }
    match found {
        Sniff::Vocabulary(f) => parse_as(&bytes, f, &name),
        Sniff::Database => Err(Error::format(
            &name,
            "this is a thermal-vpr database, not a vocabulary (give the vocabulary the \
             database was built with)",
        )),
        Sniff::Unsupported(what) => Err(Error::format(
            &name,
            format!("recognised as {what}, which thermal-vpr does not read"),
        )),
        Sniff::Gzip | Sniff::Tar | Sniff::Unknown => Err(Error::format(
            &name,
            format!(
                "not a vocabulary format thermal-vpr recognises ({}); tried {}. If you know \
                 its format, name it (tvpr --format, Vocabulary::load_as)",
                first_bytes(&bytes),
                tried()
            ),
        )),
    }
}

impl Vocabulary {
    /// Loads a vocabulary in any format thermal-vpr reads, detected from the content (see
    /// [`io::any`](self) and [`VocabularyFormat`]); gzip and tar.gz files are read
    /// transparently.
    pub fn load_any(path: impl AsRef<Path>) -> Result<Self> {
        Self::load_as(path, None)
    }

    /// Loads a vocabulary in `format`, or, with `None`, in the format its content shows
    /// (as [`load_any`](Self::load_any)). gzip and tar wrappers are removed either way.
    pub fn load_as(path: impl AsRef<Path>, format: Option<VocabularyFormat>) -> Result<Self> {
        let path = path.as_ref();
        let src = path.display().to_string();
        let io = |e| Error::io(path, e);
        let mut file = std::fs::File::open(path).map_err(io)?;
        let mut head = [0u8; 8];
        let mut got = 0;
        while got < head.len() {
            match file.read(&mut head[got..]).map_err(io)? {
                0 => break,
                n => got += n,
            }
        }
        let native = head[..got] == super::native::MAGIC;
        if native && matches!(format, None | Some(VocabularyFormat::Native)) {
            drop(file);
            return Self::load(path);
        }
        let mut bytes = head[..got].to_vec();
        file.read_to_end(&mut bytes).map_err(io)?;
        decode(bytes, format, &src)
    }

    /// Reads a vocabulary in any format from memory (errors name `"<memory>"`); see
    /// [`load_any`](Self::load_any).
    pub fn from_bytes_any(bytes: &[u8]) -> Result<Self> {
        decode(bytes.to_vec(), None, "<memory>")
    }

    /// Reads a vocabulary in `format` (or detected, with `None`) from memory.
    pub fn from_bytes_as(bytes: &[u8], format: Option<VocabularyFormat>) -> Result<Self> {
        decode(bytes.to_vec(), format, "<memory>")
    }

    /// The vocabulary as a file image in `format`. Fails with
    /// [`Error::InvalidParameter`] for an import-only format (DBoW2 YAML, DBoW3, fbow), or
    /// for `ORBvoc.txt` beyond ORB-SLAM's k ≤ 20, L ≤ 10.
    pub fn to_bytes_as(&self, format: VocabularyFormat) -> Result<Vec<u8>> {
        use VocabularyFormat as F;
        match format {
            F::Native => Ok(self.to_bytes()),
            F::OrbvocText => {
                let mut out = Vec::new();
                self.write_orbvoc(&mut out)?;
                Ok(out)
            }
            F::OrbSlam3Bin => Ok(self.to_orbslam3_bin_bytes()),
            F::Dbow2Yaml | F::Dbow3 | F::Fbow => Err(Error::param(
                "format",
                format!(
                    "{} is read, not written, by thermal-vpr; write one of native, orbvoc, \
                     orbslam3-bin",
                    format.description()
                ),
            )),
        }
    }

    /// Saves in `format`, atomically (`crate::atomic`); fails as
    /// [`to_bytes_as`](Self::to_bytes_as).
    pub fn save_as(&self, path: impl AsRef<Path>, format: VocabularyFormat) -> Result<()> {
        let bytes = self.to_bytes_as(format)?;
        crate::atomic::write_bytes_atomic(path.as_ref(), &bytes)
    }

    /// Saves, atomically, in the format the extension names unambiguously
    /// ([`VocabularyFormat::from_extension`]): `.txt` `ORBvoc.txt` text, `.bin` ORB-SLAM3
    /// binary, `.tvv` native. Any other extension is an [`Error::InvalidParameter`] listing
    /// these (use [`save_as`](Self::save_as) to name the format).
    pub fn save_any(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let format = VocabularyFormat::from_extension(path).ok_or_else(|| {
            Error::param(
                "path",
                format!(
                    "{}: cannot tell the vocabulary format to write from the extension; use \
                     .tvv (native), .txt (ORBvoc.txt text) or .bin (ORB-SLAM3 binary), or \
                     name the format",
                    path.display()
                ),
            )
        })?;
        self.save_as(path, format)
    }
}
