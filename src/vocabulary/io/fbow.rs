//! fbow's binary vocabulary (`fbow::Vocabulary::toStream` / `fromStream`), import.
//!
//! Layout (x86-64 GCC struct layout, little-endian; fbow has no version field and is not
//! portable across ABIs):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | `u64` magic 55824124 |
//! | 8 | 50 | `char desc_name[50]` (2 bytes of padding follow) |
//! | 60 | 4 | `u32 alignment` |
//! | 64 | 4 | `u32 nblocks` (4 bytes of padding follow) |
//! | 72 | 8 | `u64 desc_size_wp`: bytes per descriptor slot, padding included |
//! | 80 | 8 | `u64 block_size_wp`: bytes per block, padding included |
//! | 88 | 8 | `u64 feature_off`: where a block's descriptors start |
//! | 96 | 8 | `u64 child_off`: where a block's child entries start |
//! | 104 | 8 | `u64 total_size`: bytes of the block array |
//! | 112 | 4 | `i32 desc_type` (OpenCV depth: 0 = `CV_8U`) |
//! | 116 | 4 | `i32 desc_size` (bytes) |
//! | 120 | 4 | `u32 k` (4 bytes of padding follow) |
//! | 128 | total_size | `nblocks` blocks of `block_size_wp` bytes |
//!
//! (The struct itself is 120 bytes from offset 8.) One block per internal node, block 0 the
//! root: `u16 N` (children), `u16 isLeaf` (always written as 1 by fbow's `setLeaf`, so
//! ignored), `u32 parent block`; N descriptors at `feature_off + i·desc_size_wp`; N child
//! entries `{u32 id, f32 weight}` at `child_off + 8·i`, where `id` with the most
//! significant bit set is a leaf (the low 31 bits its fbow word id, the weight its word
//! weight) and otherwise the index of the child's block.
//!
//! **Import** checks the parameters (ORB only: `desc_type` 0, `desc_size` 32; offsets and
//! sizes consistent, `total_size = nblocks · block_size_wp`, the file exactly that long),
//! then walks the blocks from the root, each reached exactly once (no cycles, no shared or
//! orphaned blocks), N in 1..=k. Node ids are assigned as DBoW2 assigns them (the children
//! of a node get consecutive ids, then each child's subtree in order, depth first), L is the
//! depth of the deepest leaf, and **word ids are renumbered** in DBoW2's leaf order (fbow's
//! own ids are internal to fbow). fbow stores no weighting or scoring: the vocabulary gets
//! DBoW2's defaults, TF-IDF and L1 (change the scoring with
//! [`Vocabulary::set_scoring`]). Weights are `f32` in the file.

use super::super::tree::{Link, Tree};
use super::super::{Vocabulary, WeightingType, MAX_DEPTH};
use super::format::FBOW_MAGIC;
use crate::error::{Error, Result};
use crate::features::Descriptor;
use crate::scoring::ScoringType;

/// Magic and params struct.
pub const HEADER_LEN: usize = 128;

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes(b[at..at + 2].try_into().expect("2"))
}
fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4"))
}
fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8"))
}

/// Parses an fbow image; `src` names it in errors.
pub(crate) fn parse(bytes: &[u8], src: &str) -> Result<Vocabulary> {
    let bad = |at: u64, why: String| Error::format_at(src, format!("byte {at}"), why);
    if bytes.len() < HEADER_LEN {
        return Err(Error::format(
            src,
            format!(
                "{} bytes, too short for an fbow vocabulary's {HEADER_LEN}-byte header (truncated?)",
                bytes.len()
            ),
        ));
    }
    if u64_at(bytes, 0) != FBOW_MAGIC {
        return Err(bad(0, "not an fbow vocabulary (bad magic)".into()));
    }
    let nblocks = u32_at(bytes, 64) as u64;
    let desc_wp = u64_at(bytes, 72);
    let block_size = u64_at(bytes, 80);
    let feature_off = u64_at(bytes, 88);
    let child_off = u64_at(bytes, 96);
    let total = u64_at(bytes, 104);
    let desc_type = u32_at(bytes, 112) as i32;
    let desc_size = u32_at(bytes, 116) as i32;
    let k = u32_at(bytes, 120);
    if desc_type != 0 || desc_size != 32 {
        return Err(bad(
            112,
            format!(
                "fbow vocabulary of {desc_size}-byte descriptors of OpenCV type {desc_type}: \
                 thermal-vpr supports 32-byte ORB descriptors (CV_8U = 0) only"
            ),
        ));
    }
    if !(1..=super::super::MAX_K).contains(&k) {
        return Err(bad(
            120,
            format!(
                "branching factor k = {k} outside 1..={}",
                super::super::MAX_K
            ),
        ));
    }
    let k64 = k as u64;
    let layout_ok = desc_wp >= 32
        && feature_off >= 8
        && feature_off
            .checked_add(desc_wp.saturating_mul(k64))
            .is_some_and(|e| e <= child_off)
        && child_off
            .checked_add(8 * k64)
            .is_some_and(|e| e <= block_size);
    if !layout_ok {
        return Err(bad(
            72,
            format!(
                "inconsistent block layout: descriptor slot {desc_wp} B, block {block_size} B, \
                 descriptors at {feature_off}, children at {child_off}, k = {k}"
            ),
        ));
    }
    if nblocks.checked_mul(block_size) != Some(total) || nblocks == 0 {
        return Err(bad(
            64,
            format!("{nblocks} blocks of {block_size} bytes do not make total_size {total}"),
        ));
    }
    let body = (bytes.len() - HEADER_LEN) as u64;
    if body != total {
        return Err(bad(
            104,
            format!(
                "header states {total} bytes of blocks, the file has {body} after the header ({})",
                if body < total {
                    "truncated"
                } else {
                    "extra bytes"
                }
            ),
        ));
    }
    let data = &bytes[HEADER_LEN..];
    let (bs, fo, co, dw) = (
        block_size as usize,
        feature_off as usize,
        child_off as usize,
        desc_wp as usize,
    );
    let block_at = |b: usize| (HEADER_LEN + b * bs) as u64;

    // Walk: DBoW2 numbering (children of a node consecutive, then each child's subtree).
    // Bounded: every block is visited once and holds at most k children.
    let nb = nblocks as usize;
    let mut visited = vec![false; nb];
    let mut descriptors = vec![Descriptor::default()];
    let mut links = vec![Link::default()];
    let mut level: Vec<u8> = vec![0];
    let mut leaf_weight: Vec<f32> = vec![0.0];
    let mut depth = 0u32;
    // (node id, block index) still to expand, as a stack in DBoW2's recursion order.
    let mut stack: Vec<(usize, usize)> = vec![(0, 0)];
    visited[0] = true;
    while let Some((node, block)) = stack.pop() {
        let blk = &data[block * bs..(block + 1) * bs];
        let n = u16_at(blk, 0) as u32;
        if n == 0 || n > k {
            return Err(bad(
                block_at(block),
                format!("block {block} has {n} children, expected 1..={k}"),
            ));
        }
        let first = links.len();
        links[node] = Link::internal(first as u32, n);
        let lvl = level[node] as u32 + 1;
        if lvl > MAX_DEPTH {
            return Err(bad(
                block_at(block),
                format!("tree deeper than {MAX_DEPTH}"),
            ));
        }
        let mut pending = Vec::new();
        for i in 0..n as usize {
            let mut d = [0u8; 32];
            d.copy_from_slice(&blk[fo + i * dw..fo + i * dw + 32]);
            let id = u32_at(blk, co + 8 * i);
            let w = f32::from_le_bytes(blk[co + 8 * i + 4..co + 8 * i + 8].try_into().expect("4"));
            let child = links.len();
            descriptors.push(Descriptor(d));
            level.push(lvl as u8);
            links.push(Link::default());
            if id & 0x8000_0000 != 0 {
                if !w.is_finite() {
                    return Err(bad(
                        block_at(block) + (co + 8 * i + 4) as u64,
                        format!("word weight {w} is not finite"),
                    ));
                }
                leaf_weight.push(w);
                depth = depth.max(lvl);
            } else {
                leaf_weight.push(f32::NAN);
                let cb = id as usize;
                if cb >= nb || visited[cb] {
                    return Err(bad(
                        block_at(block) + (co + 8 * i) as u64,
                        format!(
                            "block {block} child {i} names block {cb}, {}",
                            if cb >= nb {
                                format!("beyond the {nb} blocks")
                            } else {
                                "already reached from another node (not a tree)".into()
                            }
                        ),
                    ));
                }
                visited[cb] = true;
                pending.push((child, cb));
            }
        }
        // DBoW2 recurses into the first child first: push in reverse.
        stack.extend(pending.into_iter().rev());
    }
    if let Some(orphan) = visited.iter().position(|&v| !v) {
        return Err(bad(
            block_at(orphan),
            format!("block {orphan} is not reached from the root"),
        ));
    }
    let mut weights = Vec::new();
    for (id, l) in links.iter_mut().enumerate() {
        if l.children == 0 && id != 0 {
            *l = Link::leaf(weights.len() as u32);
            weights.push(leaf_weight[id] as f64);
        }
    }
    let tree = Tree::new(k, depth.max(1), descriptors, links)
        .map_err(|why| Error::format(src, format!("invalid tree: {why}")))?;
    Vocabulary::from_tree(tree, weights, WeightingType::TfIdf, ScoringType::L1)
        .map_err(|why| Error::format(src, why))
}
