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
//! descriptors), as are **compressed files**: DBoW3's QuickLZ payload is not implemented
//! here; re-save with `voc.save(name, false)` or as `.yml.gz`. Counts are checked against the
//! remaining bytes before anything is allocated, the file must end after the word list, and
//! the tree goes through the same validation as the other imports (`builder`).

use super::super::Vocabulary;
use super::builder::{self, Loc, NodeRecord, Params};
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
        return Err(bad(
            8,
            "a QuickLZ-compressed DBoW3 vocabulary (DBoW3's default `save`): not supported; \
             re-save it uncompressed with `voc.save(name, false)`, or as .yml.gz"
                .into(),
        ));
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
