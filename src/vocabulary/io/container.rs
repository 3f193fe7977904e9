//! Compressed and archived vocabularies, read transparently: gzip (RFC 1952) and tar
//! (POSIX.1-1988 `ustar` / GNU / pax) wrappers are recognised by content, whatever the file
//! is called, and removed before the vocabulary format is detected.
//!
//! - **gzip**: magic `1f 8b` at byte 0. Every member of a multi-member stream is inflated
//!   (`flate2::read::MultiGzDecoder`, pure-Rust miniz_oxide backend), and the CRC-32 and
//!   length trailer of each member is checked by the decoder.
//! - **tar**: `ustar` at byte 257 of the first 512-byte header (both POSIX `ustar\0` and GNU
//!   `ustar  \0`). The archive must hold exactly one regular file other than metadata:
//!   directories, links, pax/GNU extended headers (handled by `tar`), and macOS resource
//!   forks (`._name`, `__MACOSX/`) are skipped. That file is the vocabulary (ORB-SLAM ships
//!   `ORBvoc.txt.tar.gz`, one member `ORBvoc.txt`); with several the archive is refused,
//!   naming them, as is an empty one.
//! - Layers nest (a `.tar.gz`, a tar holding a `.yml.gz`), at most [`MAX_LAYERS`] deep.
//!
//! **Decompression bombs.** Inflated output is capped at [`MAX_DECOMPRESSED`] bytes (4 GiB,
//! 28 times ORB-SLAM's 145 MB `ORBvoc.txt`); past it the file is refused with an
//! [`Error::Format`] saying so. Buffers grow only as inflated data actually arrives (no size
//! field of the input is trusted for an allocation: gzip's `ISIZE` is not used, and a tar
//! member's stated size is checked against the bytes the archive holds before reading).

use std::io::Read;

use super::format::{is_tar, sniff, Sniff};
use crate::error::{Error, Result};

/// The most bytes gzip decompression may produce (4 GiB), per layer.
pub const MAX_DECOMPRESSED: u64 = 4 << 30;

/// The most container layers (gzip or tar) unwrapped around one vocabulary.
pub const MAX_LAYERS: usize = 4;

/// What was unwrapped: the content, and a description of the layers for messages
/// ("gzip", "tar member ORBvoc.txt", ...).
pub(crate) struct Unwrapped {
    pub(crate) bytes: Vec<u8>,
    pub(crate) layers: Vec<String>,
}

/// Removes every gzip and tar layer around `bytes`; `src` names the file in errors.
pub(crate) fn unwrap(bytes: Vec<u8>, src: &str) -> Result<Unwrapped> {
    unwrap_with_cap(bytes, src, MAX_DECOMPRESSED)
}

/// [`unwrap`] with another decompression cap (tests).
pub(crate) fn unwrap_with_cap(mut bytes: Vec<u8>, src: &str, cap: u64) -> Result<Unwrapped> {
    let mut layers = Vec::new();
    loop {
        let kind = sniff(&bytes);
        if !matches!(kind, Sniff::Gzip | Sniff::Tar) {
            return Ok(Unwrapped { bytes, layers });
        }
        if layers.len() == MAX_LAYERS {
            return Err(Error::format(
                src,
                format!(
                    "more than {MAX_LAYERS} nested gzip/tar layers ({})",
                    layers.join(" > ")
                ),
            ));
        }
        let inside = describe(&layers);
        bytes = match kind {
            Sniff::Gzip => {
                layers.push("gzip".into());
                gunzip(&bytes, src, &inside, cap)?
            }
            _ => {
                let (name, member) = tar_member(&bytes, src, &inside)?;
                layers.push(format!("tar member {name:?}"));
                member
            }
        };
    }
}

/// " (inside gzip > tar member ...)" or "".
fn describe(layers: &[String]) -> String {
    if layers.is_empty() {
        String::new()
    } else {
        format!(" (inside {})", layers.join(" > "))
    }
}

fn gunzip(bytes: &[u8], src: &str, inside: &str, cap: u64) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut dec = flate2::read::MultiGzDecoder::new(bytes).take(cap + 1);
    if let Err(e) = dec.read_to_end(&mut out) {
        let why = match e.kind() {
            std::io::ErrorKind::UnexpectedEof => "gzip stream ends early (truncated file)".into(),
            _ => format!("corrupt gzip stream ({e})"),
        };
        return Err(Error::format(
            src,
            format!("{why} after {} decompressed bytes{inside}", out.len()),
        ));
    }
    if out.len() as u64 > cap {
        return Err(Error::format(
            src,
            format!(
                "gzip content exceeds {cap} bytes when decompressed{inside}: refused as a \
                 possible decompression bomb (no vocabulary is that large; ORBvoc.txt is \
                 about 145 MB)"
            ),
        ));
    }
    Ok(out)
}

/// Whether a tar member is metadata rather than a candidate vocabulary.
fn is_metadata(name: &str) -> bool {
    let base = name.rsplit('/').next().unwrap_or(name);
    base.starts_with("._") || name.starts_with("__MACOSX/") || base.is_empty()
}

/// The one regular file of a tar archive: its name and content.
fn tar_member(bytes: &[u8], src: &str, inside: &str) -> Result<(String, Vec<u8>)> {
    debug_assert!(is_tar(bytes));
    let bad = |e: std::io::Error| Error::format(src, format!("corrupt tar archive{inside}: {e}"));
    let mut archive = tar::Archive::new(bytes);
    let mut found: Vec<(String, Vec<u8>)> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for entry in archive.entries().map_err(bad)? {
        let mut entry = entry.map_err(bad)?;
        let kind = entry.header().entry_type();
        if !(kind.is_file() || kind == tar::EntryType::Continuous) {
            continue;
        }
        let name = String::from_utf8_lossy(&entry.path_bytes()).into_owned();
        if is_metadata(&name) {
            continue;
        }
        let size = entry.size();
        // The archive is in memory: a member cannot hold more than its bytes.
        if size > bytes.len() as u64 {
            return Err(Error::format(
                src,
                format!(
                    "tar member {name:?} states {size} bytes, more than the archive's {}{inside} (truncated?)",
                    bytes.len()
                ),
            ));
        }
        names.push(name.clone());
        if found.is_empty() {
            let mut content = Vec::with_capacity(size as usize);
            entry.read_to_end(&mut content).map_err(bad)?;
            if (content.len() as u64) < size {
                return Err(Error::format(
                    src,
                    format!("tar member {name:?} is truncated{inside}"),
                ));
            }
            found.push((name, content));
        }
    }
    match names.len() {
        0 => Err(Error::format(
            src,
            format!("tar archive{inside} holds no file"),
        )),
        1 => Ok(found.pop().expect("one member")),
        _ => Err(Error::format(
            src,
            format!(
                "tar archive{inside} holds {} files ({}); expected one vocabulary file: \
                 extract the one you mean",
                names.len(),
                names
                    .iter()
                    .map(|n| format!("{n:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::*;

    fn gz(b: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        e.write_all(b).unwrap();
        e.finish().unwrap()
    }

    #[test]
    fn output_beyond_the_cap_is_refused() {
        // 1 MiB of zeros deflates to about a kilobyte.
        let bomb = gz(&vec![0u8; 1 << 20]);
        assert!(bomb.len() < 4096);
        let err = unwrap_with_cap(bomb.clone(), "bomb.gz", 1 << 16)
            .err()
            .expect("refused");
        let m = err.to_string();
        assert!(
            m.contains("bomb.gz") && m.contains("decompression bomb"),
            "{m}"
        );
        let ok = unwrap_with_cap(bomb, "bomb.gz", 1 << 20).expect("at the cap");
        assert_eq!(ok.bytes.len(), 1 << 20);
        assert_eq!(ok.layers, ["gzip"]);
    }

    #[test]
    fn nesting_is_bounded() {
        let mut b = b"x".to_vec();
        for _ in 0..=MAX_LAYERS {
            b = gz(&b);
        }
        let m = unwrap(b, "deep.gz").err().expect("refused").to_string();
        assert!(m.contains("nested"), "{m}");
    }
}
