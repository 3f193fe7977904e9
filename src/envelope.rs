//! The envelope shared by thermal-vpr's checksummed binary files (keyframe databases and
//! loop-detector states): an 8-byte magic at byte 0, a little-endian `u32` format version at
//! byte 8, a little-endian `u64` payload length at a format-specific offset of a fixed-size
//! header, the payload, then a checksum of every byte before it.
//!
//! [`Envelope::open`] checks, in this order and before anything else is read: that the file
//! holds at least a header and a checksum, the magic, the version, and that the payload length
//! field equals what the file holds (so every later length is bounded by the file size). The
//! checksum itself is the format's own (its module compares it), because the formats differ in
//! its kind.

use crate::error::{Error, Result};

/// The fixed layout of one format's envelope.
pub(crate) struct Envelope {
    /// The file's first 8 bytes.
    pub magic: [u8; 8],
    /// What the file is, for "not a thermal-vpr … (bad magic)".
    pub what: &'static str,
    /// What is versioned, for "unsupported … version N".
    pub versioned: &'static str,
    /// The format version this build reads.
    pub version: u32,
    /// Bytes of the header (magic, version, format fields, payload length).
    pub header_len: usize,
    /// Offset of the `u64` payload length in the header.
    pub payload_len_at: usize,
    /// Bytes of the trailing checksum.
    pub checksum_len: usize,
}

impl Envelope {
    /// Checks the envelope of `bytes` (see the module docs) and returns the body: every byte
    /// before the checksum, header included. Errors are [`Error::Format`] naming `name` and the
    /// byte at fault.
    pub fn open<'a>(&self, bytes: &'a [u8], name: &str) -> Result<&'a [u8]> {
        let fail = |at: usize, reason: String| Error::format_at(name, format!("byte {at}"), reason);
        let bad_magic = || {
            let hint = identify(bytes)
                .map(|what| format!(": it is {what}"))
                .unwrap_or_default();
            fail(
                0,
                format!("not a thermal-vpr {} (bad magic){hint}", self.what),
            )
        };
        let minimum = self.header_len + self.checksum_len;
        if bytes.len() < minimum {
            if bytes.len() >= 8 && bytes[..8] != self.magic {
                return Err(bad_magic());
            }
            return Err(fail(
                bytes.len(),
                format!(
                    "file of {} bytes is shorter than the {minimum} bytes of header and checksum",
                    bytes.len()
                ),
            ));
        }
        if bytes[..8] != self.magic {
            return Err(bad_magic());
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != self.version {
            return Err(fail(
                8,
                format!(
                    "unsupported {} version {version} (this build reads {})",
                    self.versioned, self.version
                ),
            ));
        }
        let at = self.payload_len_at;
        let payload = u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
        let actual = (bytes.len() - minimum) as u64;
        if payload != actual {
            return Err(fail(
                at,
                format!(
                    "payload length {payload} but the file holds {actual} bytes of payload \
                     (truncated or padded)"
                ),
            ));
        }
        Ok(&bytes[..bytes.len() - self.checksum_len])
    }
}

/// What a file that is not the one expected looks like, from its first bytes, for the hint of
/// a "bad magic" error: another thermal-vpr file, an archive to unpack, an image, a text
/// vocabulary. `None` when nothing is recognised.
pub(crate) fn identify(bytes: &[u8]) -> Option<&'static str> {
    const KNOWN: [(&[u8], &str); 9] = [
        (b"\x89TVPRDB\n", "a thermal-vpr keyframe database"),
        (b"\x89TVPRLC\n", "a thermal-vpr loop-detector state"),
        (b"TVPRVOC\0", "a thermal-vpr vocabulary"),
        (
            b"\x1f\x8b",
            "a gzip file (unpack it first, e.g. with gunzip or tar -xzf)",
        ),
        (b"PK\x03\x04", "a zip archive (unpack it first)"),
        (b"BZh", "a bzip2 file (unpack it first)"),
        (b"\xfd7zXZ\0", "an xz file (unpack it first)"),
        (b"\x89PNG\r\n\x1a\n", "a PNG image"),
        (b"%YAML", "a YAML file (a DBoW2 vocabulary?)"),
    ];
    if let Some(&(_, what)) = KNOWN.iter().find(|(magic, _)| bytes.starts_with(magic)) {
        return Some(what);
    }
    if bytes.starts_with(b"II*\0") || bytes.starts_with(b"MM\0*") {
        return Some("a TIFF image");
    }
    if bytes.len() >= 262 && &bytes[257..262] == b"ustar" {
        return Some("a tar archive (unpack it first, e.g. with tar -xf)");
    }
    // ORBvoc.txt starts with "k L scoring weighting" in ASCII digits.
    let head = &bytes[..bytes.len().min(64)];
    let line = head.split(|&b| b == b'\n').next().unwrap_or_default();
    let fields: Vec<&[u8]> = line
        .split(|&b| b == b' ')
        .filter(|f| !f.is_empty())
        .collect();
    if fields.len() == 4 && fields.iter().all(|f| f.iter().all(u8::is_ascii_digit)) {
        return Some("a vocabulary in ORBvoc.txt's text format");
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const E: Envelope = Envelope {
        magic: *b"TESTMAG\n",
        what: "test file",
        versioned: "test format",
        version: 3,
        header_len: 24,
        payload_len_at: 16,
        checksum_len: 4,
    };

    fn file(payload: &[u8]) -> Vec<u8> {
        let mut b = E.magic.to_vec();
        b.extend_from_slice(&3u32.to_le_bytes());
        b.extend_from_slice(&[0; 4]);
        b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        b.extend_from_slice(payload);
        b.extend_from_slice(&[0xAB; 4]);
        b
    }

    fn reason(bytes: &[u8]) -> String {
        E.open(bytes, "t").unwrap_err().to_string()
    }

    #[test]
    fn a_valid_envelope_gives_the_body() {
        let b = file(b"hello");
        assert_eq!(E.open(&b, "t").unwrap(), &b[..b.len() - 4]);
    }

    #[test]
    fn each_check_names_its_fault() {
        let b = file(b"hello");
        assert!(reason(&b[..10]).contains("shorter"));
        let mut m = b.clone();
        m[0] ^= 1;
        assert!(reason(&m).contains("bad magic"));
        assert!(reason(&m[..12]).contains("bad magic"));
        let mut v = b.clone();
        v[8] = 9;
        assert!(reason(&v).contains("unsupported test format version 9"));
        assert!(reason(&b[..b.len() - 1]).contains("truncated or padded"));
        let mut padded = b.clone();
        padded.push(0);
        assert!(reason(&padded).contains("truncated or padded"));
    }

    #[test]
    fn other_files_are_recognised_for_the_hint() {
        assert_eq!(identify(b"TVPRVOC\0rest"), Some("a thermal-vpr vocabulary"));
        assert!(identify(b"\x1f\x8b\x08\0").unwrap().contains("unpack"));
        assert!(identify(b"10 6  0 0\n0 0 252 188")
            .unwrap()
            .contains("ORBvoc"));
        let mut tar = vec![0u8; 600];
        tar[257..262].copy_from_slice(b"ustar");
        assert!(identify(&tar).unwrap().contains("tar archive"));
        assert_eq!(identify(b"hello world"), None);
        assert_eq!(identify(b""), None);
    }
}
