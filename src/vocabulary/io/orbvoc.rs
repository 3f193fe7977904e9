//! ORB-SLAM's `ORBvoc.txt` text vocabulary (DBoW2 fork, `TemplatedVocabulary::saveToTextFile`
//! and `loadFromTextFile`), import and export.
//!
//! Layout:
//!
//! ```text
//! k L  scoring weighting                  (ORB-SLAM writes two spaces after L)
//! parent is_leaf b0 b1 … b31  weight      (one line per node except the root, node order)
//! ```
//!
//! The node id is implicit: the n-th node line (1-based) is node n, the root is node 0.
//! Parents precede their children, and DBoW2 writes the children of a node consecutively.
//! Word ids are given to `is_leaf = 1` lines in file order, which is our leaf order, so node
//! ids, word ids and weights survive import and export unchanged.
//!
//! **Import** accepts what ORB-SLAM's loader accepts and validates what it does not:
//!
//! - header: four integers with ORB-SLAM's limits 0 ≤ k ≤ 20, 1 ≤ L ≤ 10, 0 ≤ scoring ≤ 5,
//!   0 ≤ weighting ≤ 3, nothing else on the line;
//! - node lines: exactly 35 fields separated by spaces or tabs (a trailing `\r` is accepted);
//!   the parent must be an earlier internal node, `is_leaf` 0 or 1, exactly 32 descriptor bytes
//!   each 0..=255, a finite weight, 0 on internal nodes; the children of a node must be
//!   consecutive lines (true of every file DBoW2 writes; our tree stores siblings contiguously
//!   and keeps DBoW2's node ids, so a file that interleaves siblings is refused rather than
//!   renumbered); at most k children per node; depth at most L; every `is_leaf = 0` node needs
//!   a child and an `is_leaf = 1` node may have none;
//! - **blank trailing lines are skipped.** ORB-SLAM's loader reads with `while (!eof)
//!   getline`, so the final newline that its own writer emits yields one phantom node (a copy
//!   of the previous line's fields with weight 0): an ORBvoc with 85,405 words loads in
//!   ORB-SLAM with 85,406. Like DBoW3 and kornia-bow we do not create it; a blank line
//!   followed by more nodes is an error.
//!
//! Integers are parsed by hand; weights with `str::parse::<f64>`, which rounds correctly, so
//! a weight reads as the same `f64` as C++'s `>>` gives ORB-SLAM.
//!
//! **Export** writes ORB-SLAM's layout byte for byte, except the weights: ORB-SLAM's writer
//! uses the stream's default 6 significant digits (`5.66988`), which loses precision; we
//! write Rust's shortest round-trip decimal (`5.669881465433911`), which ORB-SLAM's `>>` reads
//! just as well, so native → txt → native reproduces every weight exactly. Like ORB-SLAM's,
//! every line (the last one too) ends with a newline.

use std::io::{Read, Write};
use std::path::Path;

use super::super::tree::{Link, Tree};
use super::super::{Vocabulary, WeightingType};
use crate::error::{Error, Result};
use crate::features::Descriptor;
use crate::scoring::ScoringType;

/// ORB-SLAM loader limits.
const MAX_K: i64 = 20;
const MAX_L: i64 = 10;

/// Shortest possible node line: 35 one-character fields and 34 separators.
const MIN_NODE_LINE: usize = 69;

#[inline]
fn is_space(c: u8) -> bool {
    matches!(c, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

/// Whitespace-separated fields of one line.
#[derive(Clone)]
struct Fields<'a> {
    line: &'a [u8],
    pos: usize,
}

impl<'a> Fields<'a> {
    #[inline]
    fn next(&mut self) -> Option<&'a [u8]> {
        let l = self.line;
        let mut p = self.pos;
        while p < l.len() && is_space(l[p]) {
            p += 1;
        }
        if p == l.len() {
            self.pos = p;
            return None;
        }
        let start = p;
        while p < l.len() && !is_space(l[p]) {
            p += 1;
        }
        self.pos = p;
        Some(&l[start..p])
    }

    fn count_rest(&mut self) -> usize {
        let mut n = 0;
        while self.next().is_some() {
            n += 1;
        }
        n
    }
}

/// A non-negative decimal integer of at most 10 digits.
#[inline]
fn parse_uint(tok: &[u8]) -> Option<u64> {
    if tok.is_empty() || tok.len() > 10 {
        return None;
    }
    let mut v = 0u64;
    for &c in tok {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        v = v * 10 + d as u64;
    }
    Some(v)
}

/// A decimal integer with an optional sign (as C++ `>> int` reads the header).
fn parse_int(tok: &[u8]) -> Option<i64> {
    match tok.first()? {
        b'-' => parse_uint(&tok[1..]).map(|v| -(v as i64)),
        b'+' => parse_uint(&tok[1..]).map(|v| v as i64),
        _ => parse_uint(tok).map(|v| v as i64),
    }
}

/// A descriptor byte: 1 to 3 digits, 0..=255.
#[inline]
fn parse_byte(tok: &[u8]) -> Option<u8> {
    match *tok {
        [a] => {
            let a = a.wrapping_sub(b'0');
            (a <= 9).then_some(a)
        }
        [a, b] => {
            let (a, b) = (a.wrapping_sub(b'0'), b.wrapping_sub(b'0'));
            (a <= 9 && b <= 9).then(|| a * 10 + b)
        }
        [a, b, c] => {
            let (a, b, c) = (
                a.wrapping_sub(b'0') as u32,
                b.wrapping_sub(b'0') as u32,
                c.wrapping_sub(b'0') as u32,
            );
            let v = a * 100 + b * 10 + c;
            (a <= 9 && b <= 9 && c <= 9 && v <= 255).then_some(v as u8)
        }
        _ => None,
    }
}

/// A token for messages, non-printable bytes escaped (`\x8b`), at most 40 bytes.
fn show(tok: &[u8]) -> String {
    format!("\"{}\"", tok[..tok.len().min(40)].escape_ascii())
}

/// Parses an `ORBvoc.txt` image; `src` names it in errors.
pub(crate) fn parse(bytes: &[u8], src: &str) -> Result<Vocabulary> {
    let at = |line: usize, why: String| Error::format_at(src, format!("line {line}"), why);
    let mut lines = bytes.split(|&c| c == b'\n');
    let header = lines.next().unwrap_or(&[]);
    let mut f = Fields {
        line: header,
        pos: 0,
    };
    let mut head = [0i64; 4];
    let names = ["k", "L", "scoring", "weighting"];
    for (slot, name) in head.iter_mut().zip(names) {
        let tok = f.next().ok_or_else(|| {
            at(
                1,
                format!("header lacks {name} (expected \"k L scoring weighting\")"),
            )
        })?;
        *slot = parse_int(tok)
            .ok_or_else(|| at(1, format!("header {name} {} is not an integer", show(tok))))?;
    }
    if f.next().is_some() {
        return Err(at(1, "header has more than 4 fields".into()));
    }
    let [k, depth, scoring, weighting] = head;
    if !(0..=MAX_K).contains(&k) || !(1..=MAX_L).contains(&depth) {
        return Err(at(
            1,
            format!(
                "k = {k}, L = {depth} outside ORB-SLAM's limits 0 ≤ k ≤ {MAX_K}, 1 ≤ L ≤ {MAX_L}"
            ),
        ));
    }
    let scoring = ScoringType::from_code(scoring as u8)
        .filter(|_| (0..=5).contains(&scoring))
        .ok_or_else(|| at(1, format!("scoring code {scoring} outside 0..=5")))?;
    let weighting = WeightingType::from_code(weighting as u8)
        .filter(|_| (0..=3).contains(&weighting))
        .ok_or_else(|| at(1, format!("weighting code {weighting} outside 0..=3")))?;
    let (k, depth) = (k as u32, depth as u32);

    // Bounded by what the input can hold.
    let cap = bytes.len() / MIN_NODE_LINE + 2;
    let mut descriptors = Vec::with_capacity(cap);
    let mut links: Vec<Link> = Vec::with_capacity(cap);
    let mut is_leaf: Vec<bool> = Vec::with_capacity(cap);
    let mut level: Vec<u8> = Vec::with_capacity(cap);
    let mut weights: Vec<f64> = Vec::with_capacity(cap / 2);
    descriptors.push(Descriptor::default());
    links.push(Link::default());
    is_leaf.push(false);
    level.push(0);
    let mut blank_since: Option<usize> = None;

    for (i, line) in lines.enumerate() {
        let line_no = i + 2;
        let mut f = Fields { line, pos: 0 };
        let Some(first) = f.next() else {
            blank_since.get_or_insert(line_no);
            continue;
        };
        if let Some(b) = blank_since {
            return Err(at(b, "blank line before further nodes".into()));
        }
        let id = links.len();
        if id >= u32::MAX as usize {
            return Err(at(line_no, "too many nodes for 32-bit node ids".into()));
        }
        let parent = parse_uint(first).ok_or_else(|| {
            at(
                line_no,
                format!("parent id {} is not a non-negative integer", show(first)),
            )
        })?;
        if parent >= id as u64 {
            return Err(at(
                line_no,
                format!("node {id} names parent {parent}, which is not an earlier node"),
            ));
        }
        let parent = parent as usize;
        if is_leaf[parent] {
            return Err(at(
                line_no,
                format!("node {id}'s parent {parent} is a leaf"),
            ));
        }
        let leaf_tok = f
            .next()
            .ok_or_else(|| at(line_no, "missing is_leaf field".into()))?;
        let leaf = match leaf_tok {
            b"0" => false,
            b"1" => true,
            other => {
                return Err(at(
                    line_no,
                    format!("is_leaf {} is not 0 or 1", show(other)),
                ))
            }
        };
        let mut d = [0u8; 32];
        for (j, byte) in d.iter_mut().enumerate() {
            let tok = f.next().ok_or_else(|| {
                at(
                    line_no,
                    format!("descriptor has {j} bytes, expected 32 followed by the weight"),
                )
            })?;
            *byte = match parse_byte(tok) {
                Some(b) => b,
                None if f.clone().next().is_none() => {
                    return Err(at(
                        line_no,
                        format!("descriptor has {j} bytes, expected 32 followed by the weight"),
                    ));
                }
                None => {
                    return Err(at(
                        line_no,
                        format!(
                            "descriptor byte {j} = {} is not an integer in 0..=255",
                            show(tok)
                        ),
                    ));
                }
            };
        }
        let wtok = f.next().ok_or_else(|| {
            at(
                line_no,
                "descriptor has 32 bytes but the weight is missing (31-byte descriptor?)".into(),
            )
        })?;
        let extra = f.count_rest();
        if extra > 0 {
            return Err(at(
                line_no,
                format!("{extra} fields after the weight: the descriptor is longer than 32 bytes"),
            ));
        }
        let weight: f64 = std::str::from_utf8(wtok)
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| at(line_no, format!("weight {} is not a number", show(wtok))))?;
        if !weight.is_finite() {
            return Err(at(line_no, format!("weight {weight} is not finite")));
        }
        if !leaf && weight != 0.0 {
            return Err(at(
                line_no,
                format!("internal node {id} has weight {weight}, expected 0"),
            ));
        }
        let p = &mut links[parent];
        if p.children == 0 {
            p.target = id as u32;
        } else if p.target + p.children != id as u32 {
            return Err(at(
                line_no,
                format!("node {id} is a child of {parent}, whose other children end at node {}: siblings must be consecutive", p.target + p.children - 1),
            ));
        }
        if p.children >= k {
            return Err(at(
                line_no,
                format!("node {parent} gets more than k = {k} children"),
            ));
        }
        p.children += 1;
        let lvl = level[parent] + 1;
        if lvl as u32 > depth {
            return Err(at(
                line_no,
                format!("node {id} at depth {lvl}, deeper than L = {depth}"),
            ));
        }
        descriptors.push(Descriptor(d));
        is_leaf.push(leaf);
        level.push(lvl);
        if leaf {
            links.push(Link::leaf(weights.len() as u32));
            weights.push(weight);
        } else {
            links.push(Link::default());
        }
    }
    if let Some(id) = (0..links.len()).find(|&n| !is_leaf[n] && links[n].children == 0) {
        return Err(if id == 0 {
            Error::format(src, "no nodes: the vocabulary has no words")
        } else {
            at(
                id + 1,
                format!("internal node {id} (is_leaf = 0) has no children"),
            )
        });
    }
    let tree = Tree::new(k, depth, descriptors, links)
        .map_err(|why| Error::format(src, format!("invalid tree: {why}")))?;
    Vocabulary::from_tree(tree, weights, weighting, scoring).map_err(|why| Error::format(src, why))
}

/// Decimal text of 0..=255 followed by a space.
fn byte_strings() -> Vec<Vec<u8>> {
    (0..=255u32).map(|b| format!("{b} ").into_bytes()).collect()
}

impl Vocabulary {
    /// Imports an `ORBvoc.txt` file (module docs of [`orbvoc`](self)), also gzip- or
    /// tar.gz-compressed ([`container`](super::container)); as
    /// [`load_as`](Self::load_as)`(path, Some(VocabularyFormat::OrbvocText))`.
    pub fn import_orbvoc(path: impl AsRef<Path>) -> Result<Self> {
        Self::load_as(path, Some(super::VocabularyFormat::OrbvocText))
    }

    /// Parses `ORBvoc.txt` content held in memory (errors name `"<memory>"`).
    pub fn from_orbvoc_bytes(bytes: &[u8]) -> Result<Self> {
        parse(bytes, "<memory>")
    }

    /// Parses `ORBvoc.txt` content from a string.
    pub fn from_orbvoc_str(text: &str) -> Result<Self> {
        parse(text.as_bytes(), "<memory>")
    }

    /// Reads `ORBvoc.txt` content to its end and parses it.
    pub fn from_orbvoc_reader(mut reader: impl Read) -> Result<Self> {
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .map_err(|e| Error::io("<reader>", e))?;
        parse(&bytes, "<reader>")
    }

    /// The vocabulary as `ORBvoc.txt` bytes (module docs of [`orbvoc`](self)).
    pub fn to_orbvoc_bytes(&self) -> Vec<u8> {
        let tree = self.tree();
        let parents = tree.parents();
        let strings = byte_strings();
        let mut out = Vec::with_capacity(tree.node_count() * 130 + 32);
        let _ = writeln!(
            out,
            "{} {}  {} {}",
            self.k(),
            self.depth(),
            self.scoring().code(),
            self.weighting().code()
        );
        let mut num = itoa_buf();
        for (id, &parent) in parents.iter().enumerate().skip(1) {
            out.extend_from_slice(write_uint(&mut num, parent));
            let link = tree.links()[id];
            out.extend_from_slice(if link.children == 0 { b" 1 " } else { b" 0 " });
            for &b in &tree.descriptors()[id].0 {
                out.extend_from_slice(&strings[b as usize]);
            }
            out.push(b' ');
            if link.children == 0 {
                let _ = write!(out, "{}", self.weights()[link.target as usize]);
            } else {
                out.push(b'0');
            }
            out.push(b'\n');
        }
        out
    }

    /// The vocabulary as `ORBvoc.txt` text.
    pub fn to_orbvoc_string(&self) -> String {
        String::from_utf8(self.to_orbvoc_bytes()).expect("ASCII output")
    }

    /// Writes the vocabulary as `ORBvoc.txt` to `writer`. Fails with
    /// [`Error::InvalidParameter`] when k or L is beyond what ORB-SLAM's loader (and
    /// [`Vocabulary::import_orbvoc`]) accepts: k ≤ 20, L ≤ 10.
    pub fn write_orbvoc(&self, mut writer: impl Write) -> Result<()> {
        self.check_orbvoc_limits()?;
        writer
            .write_all(&self.to_orbvoc_bytes())
            .map_err(|e| Error::io("<writer>", e))
    }

    /// Exports the vocabulary as an `ORBvoc.txt` file, atomically (`crate::atomic`). Fails
    /// as [`write_orbvoc`](Self::write_orbvoc) for a k or L beyond ORB-SLAM's limits.
    pub fn export_orbvoc(&self, path: impl AsRef<Path>) -> Result<()> {
        self.check_orbvoc_limits()?;
        crate::atomic::write_bytes_atomic(path.as_ref(), &self.to_orbvoc_bytes())
    }

    fn check_orbvoc_limits(&self) -> Result<()> {
        let (k, depth) = (self.k() as i64, self.depth() as i64);
        if k > MAX_K || depth > MAX_L {
            return Err(Error::param(
                "vocabulary",
                format!(
                    "k = {k}, L = {depth}: ORBvoc.txt readers (ORB-SLAM's and ours) accept \
                     k ≤ {MAX_K} and L ≤ {MAX_L}; save it in the native format instead"
                ),
            ));
        }
        Ok(())
    }
}

fn itoa_buf() -> [u8; 10] {
    [0; 10]
}

/// Decimal digits of `v` in `buf`.
fn write_uint(buf: &mut [u8; 10], mut v: u32) -> &[u8] {
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            return &buf[i..];
        }
    }
}
