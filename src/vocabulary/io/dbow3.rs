//! DBoW3's binary vocabulary (`DBoW3::Vocabulary::toStream` / `fromStream`, written by
//! `save(filename, binary_compressed)` for a name not ending in `.yml`/`.yml.gz`), import.
//!
//! Layout, little-endian:
//!
//! ```text
//! u64 magic = 88877711233
//! u8  compressed (a C++ bool)
//! u32 nnodes                       (root included)
//! payload, either raw or (compressed = 1) QuickLZ-compressed:
//!   i32 k, i32 L, i32 scoring, i32 weighting
//!   (nnodes − 1) × node, in DBoW3's stack traversal order (each node's children together):
//!     u32 nodeId, u32 parentId, f64 weight,
//!     i32 cols, i32 rows, i32 cvType, cols · elemSize(cvType) descriptor bytes
//!   u32 nwords, then nwords × (u32 wordId, u32 nodeId)
//! ```
//!
//! For ORB a node is 60 bytes (cols = 32, rows = 1, cvType = 0 = `CV_8U`). Other descriptor
//! types are recognised and refused as unsupported (thermal-vpr's tree holds 32-byte binary
//! descriptors). A compressed file (DBoW3's default `save`) holds the payload as QuickLZ
//! packets ([`decompress`], with the `quicklz` crate). Counts are checked against the
//! remaining bytes before anything is allocated, the file must end after the word list, and
//! the tree goes through the same validation as the other imports (`builder`).

use super::super::Vocabulary;
use super::builder::{self, Loc, NodeRecord, Params};
use super::container::MAX_DECOMPRESSED;
use super::format::DBOW3_MAGIC;
use crate::error::{Error, Result};
use crate::features::Descriptor;

/// magic + compressed flag + node count.
const HEADER_LEN: usize = 13;
/// Fixed part of a node record before the descriptor bytes.
const NODE_FIXED: usize = 28;
/// An ORB node record.
const ORB_NODE: usize = NODE_FIXED + 32;

/// A little-endian reader over a byte slice that names offsets in errors.
struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
    src: &'a str,
}

impl Reader<'_> {
    fn take(&mut self, n: usize, what: &str) -> Result<&[u8]> {
        if self.b.len() - self.pos < n {
            return Err(Error::format_at(
                self.src,
                format!("byte {}", self.pos),
                format!("file ends inside {what} (truncated)"),
            ));
        }
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u32(&mut self, what: &str) -> Result<u32> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().expect("4"),
        ))
    }
    fn i32(&mut self, what: &str) -> Result<i32> {
        Ok(self.u32(what)? as i32)
    }
    fn f64(&mut self, what: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(
            self.take(8, what)?.try_into().expect("8"),
        ))
    }
    fn remaining(&self) -> usize {
        self.b.len() - self.pos
    }
}

/// Payload bytes per QuickLZ packet in DBoW3's compressed files (its `chunkSize`; its reader
/// decompresses each packet into a buffer of this size, so no valid file has larger ones).
const CHUNK: u32 = 10_000;

/// The uncompressed file image of a compressed DBoW3 file (`bytes`, flag 1, `nnodes` nodes in
/// its header): the 13-byte header, then the payload DBoW3's `toStream` compressed. After
/// the header come a `u32` packet count and that many QuickLZ 1.5.0 packets (levels 1 and 3 are read; DBoW3's
/// bundled `quicklz.h` uses level 1, without a streaming buffer, so every packet stands
/// alone), each holding at most [`CHUNK`] payload bytes; a packet's length is in its own
/// header (byte 0 bit 1: a 9-byte header with `u32` compressed and decompressed sizes, else
/// a 3-byte one with `u8` sizes). The file must end after the last packet.
fn decompress(bytes: &[u8], nnodes: u64, src: &str) -> Result<Vec<u8>> {
    let bad = |at: usize, why: String| Error::format_at(src, format!("byte {at}"), why);
    let mut r = Reader {
        b: bytes,
        pos: HEADER_LEN,
        src,
    };
    let packets = r.u32("the packet count")? as usize;
    // Every packet takes at least a 3-byte header.
    if packets > r.remaining() / 3 {
        return Err(bad(
            HEADER_LEN,
            format!(
                "{packets} QuickLZ packets cannot fit in the {} bytes left (truncated?)",
                r.remaining()
            ),
        ));
    }
    // The payload an ORB vocabulary of the header's node count takes at most (parameters,
    // the node records, the word list of at most one word per node): a file that
    // decompresses to more is no such vocabulary, so memory stays bounded by what the header
    // claims (and by 4 GiB, as any decompression here).
    let most = (HEADER_LEN as u64 + 20 + nnodes.saturating_sub(1) * (ORB_NODE as u64 + 8))
        .min(MAX_DECOMPRESSED);
    let mut plain = Vec::with_capacity(bytes.len().min(most as usize));
    plain.extend_from_slice(&bytes[..HEADER_LEN]);
    for k in 0..packets {
        let at = r.pos;
        let flags = r.take(1, "a QuickLZ packet header")?[0];
        let len = if flags & 2 != 0 {
            let head = r.take(8, "a QuickLZ packet header")?;
            u32::from_le_bytes(head[..4].try_into().expect("4")) as usize
        } else {
            r.take(2, "a QuickLZ packet header")?[0] as usize
        };
        r.pos = at;
        let packet = r.take(len, &format!("QuickLZ packet {k} of {packets}"))?;
        let chunk = quicklz::decompress(&mut std::io::Cursor::new(packet), CHUNK).map_err(|e| {
            bad(
                at,
                format!("QuickLZ packet {k} of {packets} does not decompress: {e}"),
            )
        })?;
        if (plain.len() + chunk.len()) as u64 > most {
            return Err(bad(
                at,
                format!(
                    "the QuickLZ packets decompress to more than the {most} bytes a vocabulary \
                     of {nnodes} nodes takes"
                ),
            ));
        }
        plain.extend_from_slice(&chunk);
    }
    if r.remaining() != 0 {
        return Err(bad(
            r.pos,
            format!("{} bytes after the last QuickLZ packet", r.remaining()),
        ));
    }
    Ok(plain)
}

/// Parses a DBoW3 binary image; `src` names it in errors.
pub(crate) fn parse(bytes: &[u8], src: &str) -> Result<Vocabulary> {
    let bad = |at: usize, why: String| Error::format_at(src, format!("byte {at}"), why);
    let mut r = Reader {
        b: bytes,
        pos: 0,
        src,
    };
    let magic = u64::from_le_bytes(r.take(8, "the magic")?.try_into().expect("8"));
    if magic != DBOW3_MAGIC {
        return Err(bad(0, "not a DBoW3 binary vocabulary (bad magic)".into()));
    }
    let compressed = r.take(1, "the header")?[0];
    let nnodes = r.u32("the header")? as usize;
    if compressed > 1 {
        return Err(bad(8, format!("compressed flag {compressed}, not 0 or 1")));
    }
    if compressed == 1 {
        let mut plain = decompress(bytes, nnodes as u64, src)?;
        plain[8] = 0;
        return parse(&plain, &format!("{src} (decompressed)"));
    }
    debug_assert_eq!(r.pos, HEADER_LEN);
    let at = r.pos;
    let p = Params {
        k: r.i32("the parameters")? as i64,
        depth: r.i32("the parameters")? as i64,
        scoring: r.i32("the parameters")? as i64,
        weighting: r.i32("the parameters")? as i64,
    };
    let (k, depth, scoring, weighting) = builder::params(&p, src, format!("byte {at}").as_str())?;
    if nnodes < 2 {
        return Err(bad(
            9,
            format!("{nnodes} nodes: the vocabulary has no words"),
        ));
    }
    let records_n = nnodes - 1;
    // Bounded: every record takes at least ORB_NODE bytes, plus the word count after them.
    if (records_n as u64) * ORB_NODE as u64 + 4 > r.remaining() as u64 {
        return Err(bad(
            9,
            format!(
                "{nnodes} nodes need at least {} bytes after the header, the file has {} (truncated?)",
                records_n as u64 * ORB_NODE as u64 + 4,
                r.remaining()
            ),
        ));
    }
    let mut records = Vec::with_capacity(records_n);
    for _ in 0..records_n {
        let start = r.pos;
        let id = r.u32("a node")? as u64;
        let parent = r.u32("a node")? as u64;
        let weight = r.f64("a node")?;
        let cols = r.i32("a node")?;
        let rows = r.i32("a node")?;
        let cv_type = r.i32("a node")?;
        if cv_type != 0 || cols != 32 {
            return Err(bad(
                start + 16,
                format!(
                    "node {id} has a descriptor of {cols} columns of OpenCV type {cv_type}: \
                     thermal-vpr supports 32-byte ORB descriptors (32 columns of CV_8U = 0) only"
                ),
            ));
        }
        if rows != 1 {
            return Err(bad(
                start + 20,
                format!("node {id} has a descriptor of {rows} rows, expected 1"),
            ));
        }
        let mut d = [0u8; 32];
        d.copy_from_slice(r.take(32, "a node's descriptor")?);
        records.push(NodeRecord {
            id,
            parent,
            descriptor: Descriptor(d),
            weight,
            is_leaf: None,
            at: start as u64,
        });
    }
    let words_at = r.pos;
    let nwords = r.u32("the word count")? as usize;
    if (nwords as u64) * 8 != r.remaining() as u64 {
        return Err(bad(
            words_at,
            format!(
                "{nwords} words need {} bytes, {} remain ({})",
                nwords as u64 * 8,
                r.remaining(),
                if (nwords as u64) * 8 > r.remaining() as u64 {
                    "truncated"
                } else {
                    "extra bytes after the words"
                }
            ),
        ));
    }
    let mut words = Vec::with_capacity(nwords);
    for _ in 0..nwords {
        let at = r.pos as u64;
        let w = r.u32("a word")? as u64;
        let n = r.u32("a word")? as u64;
        words.push((w, n, at));
    }
    builder::build(
        k,
        depth,
        scoring,
        weighting,
        &records,
        Some(&words),
        Loc::Byte,
        src,
    )
}
