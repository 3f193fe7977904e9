//! The vocabulary file formats thermal-vpr reads and writes, and how a file's format is told
//! from its content.
//!
//! | format | reads | writes | recognised by |
//! |---|---|---|---|
//! | [`Native`](VocabularyFormat::Native) | yes | yes | magic `TVPRVOC\0` |
//! | [`OrbvocText`](VocabularyFormat::OrbvocText) | yes | yes | first line: four decimal integers `k L scoring weighting` |
//! | [`OrbSlam3Bin`](VocabularyFormat::OrbSlam3Bin) | yes | yes | 24-byte header whose `size_node` (bytes 4..8) is 41, with k, L, scoring, weighting in range |
//! | [`Dbow2Yaml`](VocabularyFormat::Dbow2Yaml) | yes | no | `%YAML` directive (OpenCV `FileStorage`) |
//! | [`Dbow3`](VocabularyFormat::Dbow3) | yes | no | `u64` magic 88877711233 |
//! | [`Fbow`](VocabularyFormat::Fbow) | yes | no | `u64` magic 55824124 |
//!
//! All binary magics are read little-endian (the peer libraries write host order; x86 and ARM
//! hosts are little-endian). gzip (`1f 8b`) and tar (`ustar` at byte 257) wrappers are
//! removed before detection, see [`container`](super::container). Detection never looks at
//! the file name: an extension says nothing reliable about the content (ORB-SLAM itself
//! picks its loader by suffix, which is how a gzip file named `.txt` gets read as text).

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use crate::error::Error;

/// A vocabulary file format (see the module docs for how each is recognised).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum VocabularyFormat {
    /// thermal-vpr's binary format ([`native`](super::native)).
    Native,
    /// ORB-SLAM's `ORBvoc.txt` text, DBoW2's `saveToTextFile` ([`orbvoc`](super::orbvoc)).
    OrbvocText,
    /// ORB-SLAM3's binary vocabulary, `saveToBinaryFile` ([`orbslam3`](super::orbslam3)).
    OrbSlam3Bin,
    /// DBoW2's OpenCV `FileStorage` YAML (`.yml`, `.yml.gz`) ([`dbow2_yaml`](super::dbow2_yaml)).
    Dbow2Yaml,
    /// DBoW3's binary vocabulary ([`dbow3`](super::dbow3)).
    Dbow3,
    /// fbow's binary vocabulary ([`fbow`](super::fbow)).
    Fbow,
}

/// The magic of a DBoW3 binary file (`u64`, little-endian).
pub(crate) const DBOW3_MAGIC: u64 = 88_877_711_233;
/// The magic of an fbow file (`u64`, little-endian).
pub(crate) const FBOW_MAGIC: u64 = 55_824_124;
/// The magic of a thermal-vpr database file (see `database::io`).
pub(crate) const DATABASE_MAGIC: [u8; 8] = *b"\x89TVPRDB\n";

impl VocabularyFormat {
    /// Every format, in the order detection tries them.
    pub const ALL: [VocabularyFormat; 6] = [
        Self::Native,
        Self::OrbvocText,
        Self::OrbSlam3Bin,
        Self::Dbow2Yaml,
        Self::Dbow3,
        Self::Fbow,
    ];

    /// The short name used on the command line and by [`FromStr`]: `native`, `orbvoc`,
    /// `orbslam3-bin`, `dbow2-yaml`, `dbow3`, `fbow`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Native => "native",
            Self::OrbvocText => "orbvoc",
            Self::OrbSlam3Bin => "orbslam3-bin",
            Self::Dbow2Yaml => "dbow2-yaml",
            Self::Dbow3 => "dbow3",
            Self::Fbow => "fbow",
        }
    }

    /// A description for messages ("ORB-SLAM3 binary (.bin)", ...).
    pub fn description(self) -> &'static str {
        match self {
            Self::Native => "thermal-vpr native (.tvv)",
            Self::OrbvocText => "ORBvoc.txt text (.txt)",
            Self::OrbSlam3Bin => "ORB-SLAM3 binary (.bin)",
            Self::Dbow2Yaml => "DBoW2 YAML (.yml, .yml.gz)",
            Self::Dbow3 => "DBoW3 binary (.dbow3)",
            Self::Fbow => "fbow binary (.fbow)",
        }
    }

    /// Whether thermal-vpr writes this format (native, ORBvoc.txt, ORB-SLAM3 binary); the
    /// others are import only.
    pub fn is_writable(self) -> bool {
        matches!(self, Self::Native | Self::OrbvocText | Self::OrbSlam3Bin)
    }

    /// The format to write for an output path's extension, where it is unambiguous: `.txt`
    /// (ORBvoc text), `.bin` (ORB-SLAM3 binary), `.tvv` (native), in any case; `None`
    /// otherwise. Used for writing only: reading detects the content.
    pub fn from_extension(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "txt" => Some(Self::OrbvocText),
            "bin" => Some(Self::OrbSlam3Bin),
            "tvv" => Some(Self::Native),
            _ => None,
        }
    }

    /// The format of uncompressed vocabulary content, from its first bytes (module docs), or
    /// `None` when it matches none. gzip and tar content is `None`: [`Vocabulary::load_any`](
    /// crate::Vocabulary::load_any) and [`from_bytes_any`](crate::Vocabulary::from_bytes_any)
    /// unwrap those first.
    pub fn detect(bytes: &[u8]) -> Option<Self> {
        detect(bytes)
    }
}

impl fmt::Display for VocabularyFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for VocabularyFormat {
    type Err = Error;

    /// Parses a [`name`](Self::name) (any case; `txt` and `orbvoc.txt` also mean ORBvoc
    /// text, `bin` and `orbslam3` ORB-SLAM3 binary, `yaml`, `yml` and `dbow2` DBoW2 YAML).
    fn from_str(s: &str) -> Result<Self, Error> {
        let l = s.to_ascii_lowercase();
        Ok(match l.as_str() {
            "native" | "tvv" => Self::Native,
            "orbvoc" | "orbvoc.txt" | "txt" => Self::OrbvocText,
            "orbslam3-bin" | "orbslam3" | "bin" => Self::OrbSlam3Bin,
            "dbow2-yaml" | "dbow2" | "yaml" | "yml" => Self::Dbow2Yaml,
            "dbow3" => Self::Dbow3,
            "fbow" => Self::Fbow,
            _ => {
                return Err(Error::param(
                    "format",
                    format!(
                        "unknown vocabulary format {s:?}; expected one of {}",
                        names()
                    ),
                ))
            }
        })
    }
}

/// `native, orbvoc, ...` for messages.
pub(crate) fn names() -> String {
    VocabularyFormat::ALL
        .iter()
        .map(|f| f.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// What the first bytes of a file say it is, containers and non-vocabularies included.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sniff {
    /// A vocabulary format.
    Vocabulary(VocabularyFormat),
    /// gzip (`1f 8b`).
    Gzip,
    /// A tar archive (`ustar` at byte 257).
    Tar,
    /// A thermal-vpr database.
    Database,
    /// Something recognised that thermal-vpr cannot read (the reason).
    Unsupported(&'static str),
    /// Nothing recognised.
    Unknown,
}

fn u64_le(b: &[u8]) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(..8)?.try_into().ok()?))
}

fn i32_le(b: &[u8], at: usize) -> Option<i32> {
    Some(i32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// The tar `ustar` magic at byte 257 (POSIX `ustar\0` or GNU `ustar  \0`).
pub(crate) fn is_tar(b: &[u8]) -> bool {
    b.get(257..262) == Some(b"ustar")
}

/// Whether the first line is four decimal integers (the `ORBvoc.txt` header).
fn orbvoc_header(b: &[u8]) -> bool {
    let line = b.split(|&c| c == b'\n').next().unwrap_or(&[]);
    if line.len() > 64 {
        return false;
    }
    let fields: Vec<&[u8]> = line
        .split(|c| matches!(c, b' ' | b'\t' | b'\r'))
        .filter(|f| !f.is_empty())
        .collect();
    fields.len() == 4
        && fields.iter().all(|f| {
            let d = f.strip_prefix(b"-").unwrap_or(f);
            !d.is_empty() && d.iter().all(u8::is_ascii_digit)
        })
}

/// The ORB-SLAM3 binary header: `size_node` 41 and k, L, scoring, weighting in range.
fn orbslam3_header(b: &[u8]) -> bool {
    let (Some(size), Some(k), Some(l), Some(s), Some(w)) = (
        i32_le(b, 4),
        i32_le(b, 8),
        i32_le(b, 12),
        i32_le(b, 16),
        i32_le(b, 20),
    ) else {
        return false;
    };
    size == 41
        && (0..=255).contains(&k)
        && (0..=32).contains(&l)
        && (0..=6).contains(&s)
        && (0..=3).contains(&w)
}

/// Classifies content by its first bytes.
pub(crate) fn sniff(b: &[u8]) -> Sniff {
    use VocabularyFormat as F;
    if b.starts_with(&super::native::MAGIC) {
        return Sniff::Vocabulary(F::Native);
    }
    if b.starts_with(&DATABASE_MAGIC) {
        return Sniff::Database;
    }
    if b.starts_with(&[0x1f, 0x8b]) {
        return Sniff::Gzip;
    }
    if is_tar(b) {
        return Sniff::Tar;
    }
    match u64_le(b) {
        Some(DBOW3_MAGIC) => return Sniff::Vocabulary(F::Dbow3),
        Some(FBOW_MAGIC) => return Sniff::Vocabulary(F::Fbow),
        _ => {}
    }
    let text = b.strip_prefix(b"\xef\xbb\xbf").unwrap_or(b);
    if text.starts_with(b"%YAML") {
        return Sniff::Vocabulary(F::Dbow2Yaml);
    }
    if orbvoc_header(text) {
        return Sniff::Vocabulary(F::OrbvocText);
    }
    if orbslam3_header(b) {
        return Sniff::Vocabulary(F::OrbSlam3Bin);
    }
    if b.starts_with(b"PK\x03\x04") || b.starts_with(b"PK\x05\x06") {
        return Sniff::Unsupported(
            "a zip archive (unzip it first; gzip and tar.gz are read directly)",
        );
    }
    if b.starts_with(b"BZh") {
        return Sniff::Unsupported("bzip2-compressed (decompress it first; gzip is read directly)");
    }
    if b.starts_with(&[0xfd, b'7', b'z', b'X', b'Z', 0]) {
        return Sniff::Unsupported("xz-compressed (decompress it first; gzip is read directly)");
    }
    if b.starts_with(&[0x28, 0xb5, 0x2f, 0xfd]) {
        return Sniff::Unsupported("zstd-compressed (decompress it first; gzip is read directly)");
    }
    if b.starts_with(b"7z\xbc\xaf\x27\x1c") {
        return Sniff::Unsupported("a 7-zip archive (extract it first; tar.gz is read directly)");
    }
    if text.starts_with(b"<?xml") || text.starts_with(b"<opencv_storage") {
        return Sniff::Unsupported(
            "OpenCV FileStorage XML (DBoW2 can save as XML; save it as .yml or .yml.gz instead)",
        );
    }
    Sniff::Unknown
}

/// [`VocabularyFormat::detect`].
pub(crate) fn detect(b: &[u8]) -> Option<VocabularyFormat> {
    match sniff(b) {
        Sniff::Vocabulary(f) => Some(f),
        _ => None,
    }
}
