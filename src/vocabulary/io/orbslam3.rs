//! ORB-SLAM3's binary vocabulary (`TemplatedVocabulary::saveToBinaryFile` and
//! `loadFromBinaryFile` of ORB-SLAM3's DBoW2 fork), import and export.
//!
//! Layout, host byte order (little-endian on every platform ORB-SLAM3 runs on; we read and
//! write little-endian):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | `u32 nb_nodes`: number of nodes, root included |
//! | 4 | 4 | `u32 size_node` = 41, the bytes per record |
//! | 8 | 4 | `i32 k` |
//! | 12 | 4 | `i32 L` |
//! | 16 | 4 | `i32 scoring`, DBoW2 code 0..=5 |
//! | 20 | 4 | `i32 weighting`, DBoW2 code 0..=3 |
//! | 24 | 41·(nb_nodes − 1) | one record per non-root node in node-id order: `u32 parent`, 32 descriptor bytes, `f32 weight`, `u8 is_leaf` (a C++ `bool`) |
//!
//! Node ids are implicit (record n, 1-based, is node n); word ids go to `is_leaf` records in
//! order, as in `ORBvoc.txt`. **Import** checks the header's ranges (k ≤ 255, 1 ≤ L ≤ 32,
//! the codes), that the file is exactly the length `nb_nodes` gives (ORB-SLAM3's loader reads
//! `while (!eof)`, so it processes one stale record past the end; like the `ORBvoc.txt`
//! importer we do not create that phantom node), and the tree as the builder does (parents
//! before children, siblings consecutive, `is_leaf` agreeing with the children). A
//! `size_node` other than 41 means another descriptor than 32-byte ORB and is refused as
//! unsupported.
//!
//! **Export** writes exactly this layout. The weights are `f32` in this format, so native →
//! `.bin` rounds each word weight to the nearest `f32`; `.bin` → native → `.bin` is exact.

use std::path::Path;

use super::super::Vocabulary;
use super::builder::{self, Loc, NodeRecord, Params};
use crate::error::{Error, Result};
use crate::features::Descriptor;

/// Header length in bytes.
pub const HEADER_LEN: usize = 24;
/// Bytes per node record: `u32` parent, 32-byte descriptor, `f32` weight, `u8` is_leaf.
pub const RECORD_LEN: usize = 41;

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

/// Parses an ORB-SLAM3 `.bin` image; `src` names it in errors.
pub(crate) fn parse(bytes: &[u8], src: &str) -> Result<Vocabulary> {
    let bad = |at: usize, why: String| Error::format_at(src, format!("byte {at}"), why);
    if bytes.len() < HEADER_LEN {
        return Err(Error::format(
            src,
            format!(
                "{} bytes, too short for an ORB-SLAM3 binary vocabulary's {HEADER_LEN}-byte header (truncated?)",
                bytes.len()
            ),
        ));
    }
    let nb_nodes = u32_at(bytes, 0) as u64;
    let size_node = u32_at(bytes, 4);
    if size_node as usize != RECORD_LEN {
        return Err(bad(
            4,
            format!(
                "ORB-SLAM3 binary vocabulary with {size_node}-byte node records: thermal-vpr \
                 supports 32-byte ORB descriptors only (records of {RECORD_LEN} bytes)"
            ),
        ));
    }
    let p = Params {
        k: u32_at(bytes, 8) as i32 as i64,
        depth: u32_at(bytes, 12) as i32 as i64,
        scoring: u32_at(bytes, 16) as i32 as i64,
        weighting: u32_at(bytes, 20) as i32 as i64,
    };
    let (k, depth, scoring, weighting) = builder::params(&p, src, "byte 8")?;
    if nb_nodes < 2 {
        return Err(bad(
            0,
            format!("{nb_nodes} nodes: the vocabulary has no words"),
        ));
    }
    let expected = HEADER_LEN as u64 + (nb_nodes - 1) * RECORD_LEN as u64;
    if expected != bytes.len() as u64 {
        return Err(bad(
            0,
            format!(
                "{nb_nodes} nodes need {expected} bytes, the file has {} ({})",
                bytes.len(),
                if (bytes.len() as u64) < expected {
                    "truncated"
                } else {
                    "extra bytes after the last node"
                }
            ),
        ));
    }
    // Bounded: the length check above ties the count to the input's size.
    let records: Vec<NodeRecord> = bytes[HEADER_LEN..]
        .chunks_exact(RECORD_LEN)
        .enumerate()
        .map(|(i, r)| {
            let mut d = [0u8; 32];
            d.copy_from_slice(&r[4..36]);
            NodeRecord {
                id: i as u64 + 1,
                parent: u32_at(r, 0) as u64,
                descriptor: Descriptor(d),
                weight: f32::from_le_bytes(r[36..40].try_into().expect("4 bytes")) as f64,
                is_leaf: Some(r[40] != 0),
                at: (HEADER_LEN + i * RECORD_LEN) as u64,
            }
        })
        .collect();
    if let Some(r) = records
        .iter()
        .zip(bytes[HEADER_LEN..].chunks_exact(RECORD_LEN))
        .find(|(_, b)| b[40] > 1)
    {
        return Err(bad(
            r.0.at as usize + 40,
            format!("node {}'s is_leaf byte is {}, not 0 or 1", r.0.id, r.1[40]),
        ));
    }
    builder::build(k, depth, scoring, weighting, &records, None, Loc::Byte, src)
}

impl Vocabulary {
    /// The vocabulary as an ORB-SLAM3 binary file (module docs of [`orbslam3`](self));
    /// word weights are rounded to `f32`, as the format stores them.
    pub fn to_orbslam3_bin_bytes(&self) -> Vec<u8> {
        let tree = self.tree();
        let n = tree.node_count();
        let mut out = Vec::with_capacity(HEADER_LEN + (n - 1) * RECORD_LEN);
        for v in [n as u32, RECORD_LEN as u32, self.k(), self.depth()] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&(self.scoring().code() as u32).to_le_bytes());
        out.extend_from_slice(&(self.weighting().code() as u32).to_le_bytes());
        let parents = tree.parents();
        for (id, &parent) in parents.iter().enumerate().skip(1) {
            let link = tree.links()[id];
            let leaf = link.children == 0;
            out.extend_from_slice(&parent.to_le_bytes());
            out.extend_from_slice(&tree.descriptors()[id].0);
            let w = if leaf {
                self.weights()[link.target as usize] as f32
            } else {
                0.0
            };
            out.extend_from_slice(&w.to_le_bytes());
            out.push(leaf as u8);
        }
        out
    }

    /// Exports the vocabulary as an ORB-SLAM3 binary file, atomically (`crate::atomic`).
    pub fn export_orbslam3_bin(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::atomic::write_bytes_atomic(path.as_ref(), &self.to_orbslam3_bin_bytes())
    }
}
