//! The native vocabulary file: the flat tree arrays behind a fixed header and before a
//! checksum, all little-endian.
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `"TVPRVOC\0"` |
//! | 8 | 4 | format version, `u32` = 1 |
//! | 12 | 4 | header length, `u32` = 64 |
//! | 16 | 1 | k (branching factor, 1..=255) |
//! | 17 | 1 | L (depth, 1..=32) |
//! | 18 | 1 | weighting, DBoW2 code 0..=3 |
//! | 19 | 1 | scoring, DBoW2 code 0..=5 |
//! | 20 | 4 | N = number of nodes, root included, `u32` |
//! | 24 | 4 | W = number of words, `u32` |
//! | 28 | 4 | reserved, 0 |
//! | 32 | 8 | total file length in bytes, `u64` |
//! | 40 | 24 | reserved, 0 |
//! | 64 | 32·N | node descriptors by node id (root: zeros); 32-byte aligned |
//! | 64 + 32·N | 8·N | node links: `u32 target, u32 children` (internal: first child id and child count; leaf: word id and 0) |
//! | 64 + 40·N | 8·W | word weights, IEEE-754 `f64` bits |
//! | 64 + 40·N + 8·W | 8 | XXH3-64 (seed 0) of every preceding byte |
//!
//! The arrays are exactly the in-memory tree (see the `tree` module), so
//! [`Vocabulary::load`] is one read per array straight into its final allocation, one
//! checksum pass and one O(N) validation, with no per-node allocation and no parsing; and
//! [`Vocabulary::load_mapped`] uses the arrays where they lie in a read-only memory map (the
//! sections are 32- and 8-byte aligned for that), so it costs the checksum and the validation
//! only. The checksum is XXH3-64 (`twox-hash`, which picks its AVX2, SSE2 or NEON code at run
//! time), chosen for speed: it runs near memory speed on one core (6–13 GB/s measured here
//! for an SSE2-only build; AVX2 roughly doubles it), so a 4.5 MB k10L5 file is hashed in well
//! under a millisecond, and its 64 bits make an accidental match of a corrupted file
//! negligible (CRC32 has 32).
//!
//! Hostile files: the header is checked first (magic, version, codes, ranges, reserved
//! zeros), and the counts must give exactly the file's length before anything is allocated,
//! so no allocation exceeds the file size; then the checksum; then the structure
//! (`Tree::new`: child ranges in bounds and forward, one parent per node, 1..=k children,
//! depth ≤ L, words in leaf order) and the weights (finite). Every failure is an
//! [`Error::Format`] with the byte offset where known.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use std::hash::Hasher;

use twox_hash::XxHash3_64;

use super::super::storage::Shared;
use super::super::tree::{Link, Tree};
use super::super::{Vocabulary, WeightingType, MAX_DEPTH};
use crate::error::{Error, Result};
use crate::features::Descriptor;
use crate::scoring::ScoringType;

/// The first 8 bytes of a native vocabulary file.
pub const MAGIC: [u8; 8] = *b"TVPRVOC\0";

/// The format version written and read.
pub const VERSION: u32 = 1;

/// Length of the header in bytes.
pub const HEADER_LEN: usize = 64;

const CHECKSUM_LEN: usize = 8;

/// The decoded header.
struct Header {
    k: u32,
    depth: u32,
    weighting: WeightingType,
    scoring: ScoringType,
    nodes: usize,
    words: usize,
}

/// File length implied by the counts.
fn expected_len(nodes: u64, words: u64) -> u64 {
    HEADER_LEN as u64 + 40 * nodes + 8 * words + CHECKSUM_LEN as u64
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

/// Checks the trailing XXH3-64 of a whole file image (at least `CHECKSUM_LEN` bytes) and
/// returns the length of the body before it; [`Error::Checksum`] when they differ.
fn check_checksum(bytes: &[u8], src: &str) -> Result<usize> {
    let body = bytes.len() - CHECKSUM_LEN;
    let stored = u64::from_le_bytes(bytes[body..].try_into().expect("8 bytes"));
    let computed = XxHash3_64::oneshot(&bytes[..body]);
    if computed != stored {
        return Err(Error::Checksum {
            source_name: src.to_string(),
            at: body as u64,
            stored,
            computed,
        });
    }
    Ok(body)
}

fn parse_header(h: &[u8], actual_len: u64, src: &str) -> Result<Header> {
    let bad = |at: usize, why: String| Error::format_at(src, format!("byte {at}"), why);
    if h[..8] != MAGIC {
        return Err(bad(0, "not a thermal-vpr vocabulary (bad magic)".into()));
    }
    let version = u32_at(h, 8);
    if version != VERSION {
        return Err(bad(
            8,
            format!("unsupported format version {version} (this build reads {VERSION})"),
        ));
    }
    let header_len = u32_at(h, 12);
    if header_len as usize != HEADER_LEN {
        return Err(bad(
            12,
            format!("header length {header_len}, expected {HEADER_LEN}"),
        ));
    }
    let (k, depth) = (h[16] as u32, h[17] as u32);
    if k == 0 {
        return Err(bad(16, "branching factor k = 0".into()));
    }
    if !(1..=MAX_DEPTH).contains(&depth) {
        return Err(bad(
            17,
            format!("depth L = {depth} outside 1..={MAX_DEPTH}"),
        ));
    }
    let weighting = WeightingType::from_code(h[18])
        .ok_or_else(|| bad(18, format!("unknown weighting code {}", h[18])))?;
    let scoring = ScoringType::from_code(h[19])
        .ok_or_else(|| bad(19, format!("unknown scoring code {}", h[19])))?;
    let (nodes, words) = (u32_at(h, 20) as u64, u32_at(h, 24) as u64);
    if u32_at(h, 28) != 0 || h[40..64].iter().any(|&b| b != 0) {
        return Err(bad(28, "reserved header bytes are not zero".into()));
    }
    let stated_len = u64::from_le_bytes(h[32..40].try_into().expect("8 bytes"));
    if stated_len != actual_len {
        return Err(bad(
            32,
            format!("header states {stated_len} bytes but the file has {actual_len} (truncated or extended)"),
        ));
    }
    if words == 0 || words >= nodes {
        return Err(bad(
            20,
            format!("{nodes} nodes and {words} words (need 1 ≤ words < nodes)"),
        ));
    }
    let expected = expected_len(nodes, words);
    if expected != actual_len {
        return Err(bad(
            20,
            format!(
                "{nodes} nodes and {words} words need {expected} bytes, the file has {actual_len}"
            ),
        ));
    }
    Ok(Header {
        k,
        depth,
        weighting,
        scoring,
        nodes: nodes as usize,
        words: words as usize,
    })
}

fn header_bytes(voc: &Vocabulary) -> [u8; HEADER_LEN] {
    let mut h = [0u8; HEADER_LEN];
    h[..8].copy_from_slice(&MAGIC);
    h[8..12].copy_from_slice(&VERSION.to_le_bytes());
    h[12..16].copy_from_slice(&(HEADER_LEN as u32).to_le_bytes());
    h[16] = voc.k() as u8;
    h[17] = voc.depth() as u8;
    h[18] = voc.weighting().code();
    h[19] = voc.scoring().code();
    h[20..24].copy_from_slice(&(voc.node_count() as u32).to_le_bytes());
    h[24..28].copy_from_slice(&(voc.word_count() as u32).to_le_bytes());
    let len = expected_len(voc.node_count() as u64, voc.word_count() as u64);
    h[32..40].copy_from_slice(&len.to_le_bytes());
    h
}

/// Appends `links` as little-endian bytes.
fn push_links(out: &mut Vec<u8>, links: &[Link]) {
    if cfg!(target_endian = "little") {
        out.extend_from_slice(bytemuck::cast_slice(links));
    } else {
        for l in links {
            out.extend_from_slice(&l.target.to_le_bytes());
            out.extend_from_slice(&l.children.to_le_bytes());
        }
    }
}

/// Appends `weights` as little-endian IEEE-754 bits.
fn push_weights(out: &mut Vec<u8>, weights: &[f64]) {
    if cfg!(target_endian = "little") {
        out.extend_from_slice(bytemuck::cast_slice(weights));
    } else {
        for w in weights {
            out.extend_from_slice(&w.to_bits().to_le_bytes());
        }
    }
}

/// Converts arrays read as little-endian bytes to host order (a no-op on little-endian hosts).
fn links_weights_from_le(links: &mut [Link], weights: &mut [f64]) {
    if cfg!(target_endian = "big") {
        for l in links.iter_mut() {
            l.target = u32::from_le(l.target);
            l.children = u32::from_le(l.children);
        }
        for w in weights.iter_mut() {
            *w = f64::from_bits(u64::from_le(w.to_bits()));
        }
    }
}

fn build(
    h: Header,
    descriptors: Shared<Descriptor>,
    links: Shared<Link>,
    weights: Shared<f64>,
    src: &str,
) -> Result<Vocabulary> {
    if descriptors.as_slice()[0] != Descriptor::default() {
        return Err(Error::format_at(
            src,
            format!("byte {HEADER_LEN}"),
            "root descriptor is not zero",
        ));
    }
    let tree = Tree::new(h.k, h.depth, descriptors, links)
        .map_err(|why| Error::format(src, format!("invalid tree: {why}")))?;
    if tree.word_count() as usize != h.words {
        return Err(Error::format_at(
            src,
            "byte 24",
            format!(
                "header states {} words, the tree has {} leaves",
                h.words,
                tree.word_count()
            ),
        ));
    }
    Vocabulary::from_tree(tree, weights, h.weighting, h.scoring)
        .map_err(|why| Error::format(src, why))
}

/// XXH3-64 of the vocabulary's canonical content (see [`Vocabulary::fingerprint`]).
pub(crate) fn fingerprint(voc: &Vocabulary) -> u64 {
    let mut h = XxHash3_64::new();
    h.write(b"thermal-vpr vocabulary fingerprint v1");
    h.write(&[
        voc.k() as u8,
        voc.depth() as u8,
        voc.weighting().code(),
        voc.scoring().code(),
    ]);
    h.write(&(voc.node_count() as u64).to_le_bytes());
    h.write(&(voc.word_count() as u64).to_le_bytes());
    h.write(bytemuck::cast_slice(voc.tree().descriptors()));
    let mut buf = Vec::new();
    push_links(&mut buf, voc.tree().links());
    push_weights(&mut buf, voc.weights());
    h.write(&buf);
    h.finish()
}

impl Vocabulary {
    /// The vocabulary in the native format (module docs of [`native`](self)).
    pub fn to_bytes(&self) -> Vec<u8> {
        let len = expected_len(self.node_count() as u64, self.word_count() as u64) as usize;
        let mut out = Vec::with_capacity(len);
        out.extend_from_slice(&header_bytes(self));
        out.extend_from_slice(bytemuck::cast_slice(self.tree().descriptors()));
        push_links(&mut out, self.tree().links());
        push_weights(&mut out, self.weights());
        let sum = XxHash3_64::oneshot(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        debug_assert_eq!(out.len(), len);
        out
    }

    /// Reads a vocabulary in the native format from memory; any defect is an
    /// [`Error::Format`] naming `"<memory>"`.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        Self::from_bytes_named(bytes, "<memory>")
    }

    pub(crate) fn from_bytes_named(bytes: &[u8], src: &str) -> Result<Self> {
        if bytes.len() < HEADER_LEN + CHECKSUM_LEN {
            return Err(Error::format(
                src,
                format!(
                    "{} bytes, too short for a vocabulary (truncated?)",
                    bytes.len()
                ),
            ));
        }
        let h = parse_header(&bytes[..HEADER_LEN], bytes.len() as u64, src)?;
        let body = check_checksum(bytes, src)?;
        let d_end = HEADER_LEN + 32 * h.nodes;
        let l_end = d_end + 8 * h.nodes;
        let mut descriptors: Vec<Descriptor> = bytemuck::zeroed_vec(h.nodes);
        bytemuck::cast_slice_mut::<Descriptor, u8>(&mut descriptors)
            .copy_from_slice(&bytes[HEADER_LEN..d_end]);
        let mut links: Vec<Link> = bytemuck::zeroed_vec(h.nodes);
        bytemuck::cast_slice_mut::<Link, u8>(&mut links).copy_from_slice(&bytes[d_end..l_end]);
        let mut weights: Vec<f64> = bytemuck::zeroed_vec(h.words);
        bytemuck::cast_slice_mut::<f64, u8>(&mut weights).copy_from_slice(&bytes[l_end..body]);
        links_weights_from_le(&mut links, &mut weights);
        build(h, descriptors.into(), links.into(), weights.into(), src)
    }

    /// Loads a native vocabulary file: one read per array into its final place, the checksum,
    /// then validation (module docs of [`native`](self)).
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let src = path.display().to_string();
        let io = |e| Error::io(path, e);
        let mut file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        if len < (HEADER_LEN + CHECKSUM_LEN) as u64 {
            return Err(Error::format(
                &src,
                format!("{len} bytes, too short for a vocabulary (truncated?)"),
            ));
        }
        let mut header = [0u8; HEADER_LEN];
        file.read_exact(&mut header).map_err(io)?;
        let h = parse_header(&header, len, &src)?;
        let truncated = |e: std::io::Error| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                Error::format(&src, "file shrank while being read")
            } else {
                Error::io(path, e)
            }
        };
        let mut descriptors: Vec<Descriptor> = bytemuck::zeroed_vec(h.nodes);
        file.read_exact(bytemuck::cast_slice_mut(&mut descriptors))
            .map_err(truncated)?;
        let mut links: Vec<Link> = bytemuck::zeroed_vec(h.nodes);
        file.read_exact(bytemuck::cast_slice_mut(&mut links))
            .map_err(truncated)?;
        let mut weights: Vec<f64> = bytemuck::zeroed_vec(h.words);
        file.read_exact(bytemuck::cast_slice_mut(&mut weights))
            .map_err(truncated)?;
        let mut stored = [0u8; CHECKSUM_LEN];
        file.read_exact(&mut stored).map_err(truncated)?;
        let mut hasher = XxHash3_64::new();
        hasher.write(&header);
        hasher.write(bytemuck::cast_slice(&descriptors));
        hasher.write(bytemuck::cast_slice(&links));
        hasher.write(bytemuck::cast_slice(&weights));
        let (computed, stored) = (hasher.finish(), u64::from_le_bytes(stored));
        if computed != stored {
            return Err(Error::Checksum {
                source_name: src.to_string(),
                at: len - CHECKSUM_LEN as u64,
                stored,
                computed,
            });
        }
        links_weights_from_le(&mut links, &mut weights);
        build(h, descriptors.into(), links.into(), weights.into(), &src)
    }

    /// Loads a native vocabulary file by mapping it into memory read-only: the arrays are used
    /// where they lie in the map, so the load costs the checksum pass and the validation pass
    /// and no copy (the map is shared by clones and released with the last one). Same format,
    /// checks and errors as [`load`](Self::load). On a big-endian host this falls back to
    /// reading and converting.
    ///
    /// # Safety
    ///
    /// The file must not be modified or truncated by anyone while the vocabulary (or a clone)
    /// is alive: the contents are validated once, at load time, and a later change to the
    /// mapped pages would be seen by the hot path unchecked (a truncation makes the next
    /// access fault with `SIGBUS`). This is the usual contract of memory-mapped files
    /// (`memmap2::Mmap::map`); use [`load`](Self::load) when it cannot be guaranteed.
    pub unsafe fn load_mapped(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        if cfg!(target_endian = "big") {
            return Self::load(path);
        }
        let src = path.display().to_string();
        let io = |e| Error::io(path, e);
        let file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        if len < (HEADER_LEN + CHECKSUM_LEN) as u64 {
            return Err(Error::format(
                &src,
                format!("{len} bytes, too short for a vocabulary (truncated?)"),
            ));
        }
        // SAFETY: the caller guarantees the file is not changed while mapped.
        let map = unsafe { memmap2::MmapOptions::new().populate().map(&file) }.map_err(io)?;
        let map = std::sync::Arc::new(map);
        let h = parse_header(&map[..HEADER_LEN], map.len() as u64, &src)?;
        let body = check_checksum(&map, &src)?;
        let d_end = HEADER_LEN + 32 * h.nodes;
        let l_end = d_end + 8 * h.nodes;
        let misaligned = || Error::format(&src, "map is not aligned for the arrays");
        let descriptors = Shared::mapped(&map, HEADER_LEN..d_end).ok_or_else(misaligned)?;
        let links = Shared::mapped(&map, d_end..l_end).ok_or_else(misaligned)?;
        let weights = Shared::mapped(&map, l_end..body).ok_or_else(misaligned)?;
        build(h, descriptors, links, weights, &src)
    }

    /// Saves in the native format, atomically (`crate::atomic`).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::atomic::write_bytes_atomic(path.as_ref(), &self.to_bytes())
    }
}
