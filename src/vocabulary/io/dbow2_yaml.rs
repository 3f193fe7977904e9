//! DBoW2's YAML vocabulary (`TemplatedVocabulary::save(cv::FileStorage&)` / `load`, files
//! `.yml` or, gzip-compressed by OpenCV, `.yml.gz`), import.
//!
//! The layout OpenCV's `FileStorage` writes for DBoW2:
//!
//! ```text
//! %YAML:1.0
//! ---
//! vocabulary:
//!    k: 10
//!    L: 3
//!    scoringType: 0
//!    weightingType: 0
//!    nodes:
//!       - { nodeId:1, parentId:0, weight:0.,
//!           descriptor:"61 87 … 177 " }
//!    words:
//!       - { wordId:0, nodeId:21 }
//! ```
//!
//! The root is not stored; nodes come in DBoW2's stack-traversal order (each node's children
//! together, in id order) with explicit ids, weights as full-precision reals (`0.`,
//! `7.3854327201843262e-01`). A DBoW2 *database* file holds the same `vocabulary:` mapping
//! followed by a top-level `database:` mapping, which is ignored. DBoW3's YAML has the same
//! shape and writes descriptors as `"dbw3 <cvType> <cols> b0 b1 …"`; both forms are read
//! (DBoW3's only for `CV_8U` = 0 and 32 columns).
//!
//! **Why a dedicated parser.** The file is OpenCV's YAML 1.0 dialect: a `%YAML:1.0`
//! directive (YAML 1.2 parsers reject the colon form), flow mappings without a space after
//! the colon (`nodeId:1`, which YAML proper reads as one plain scalar), and OpenCV's line
//! wrapping of long flow mappings. The maintained Rust YAML crates parse YAML proper and
//! would need the text rewritten first, and they build a generic tree per node (an ORBvoc-
//! size file has a million nodes). The subset is small, so this module reads exactly it:
//!
//! - a `%YAML` directive line, an optional `---` line, `#` comments and blank lines;
//! - a top-level `vocabulary:` block (other top-level blocks are skipped) whose indented
//!   keys are `k`, `L`, `scoringType`, `weightingType` (integers) and `nodes`, `words`
//!   (block sequences of flow mappings `- { key:value, … }`, which may span lines; an empty
//!   sequence may be written `[]`); each key exactly once; unknown keys are refused;
//! - mapping values: integers, reals (Rust's correctly rounded `f64` parser; OpenCV's
//!   `.Inf`/`.Nan` are refused as not finite), double-quoted strings without escapes.
//!
//! Every error names the line. The tree then goes through the same validation as every
//! import (`builder`): ids 1..N each once, parents listed before children, siblings
//! consecutive ids, words in DBoW2's leaf order.

use super::super::Vocabulary;
use super::builder::{self, Loc, NodeRecord, Params};
use crate::error::{Error, Result};
use crate::features::Descriptor;

struct Parser<'a> {
    b: &'a [u8],
    pos: usize,
    line: usize,
    src: &'a str,
}

fn show(tok: &[u8]) -> String {
    let t = &tok[..tok.len().min(40)];
    format!("\"{}\"", t.escape_ascii())
}

impl<'a> Parser<'a> {
    fn err(&self, why: impl Into<String>) -> Error {
        Error::format_at(self.src, format!("line {}", self.line), why)
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.pos).copied()
    }

    /// Spaces and tabs on the current line.
    fn skip_spaces(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\r')) {
            self.pos += 1;
        }
    }

    /// Skips spaces, and a comment to the end of the line; then requires the line's end.
    fn end_of_line(&mut self) -> Result<()> {
        self.skip_spaces();
        if self.peek() == Some(b'#') {
            while !matches!(self.peek(), None | Some(b'\n')) {
                self.pos += 1;
            }
        }
        match self.peek() {
            None => Ok(()),
            Some(b'\n') => {
                self.pos += 1;
                self.line += 1;
                Ok(())
            }
            Some(_) => {
                let rest = self.rest_of_line();
                Err(self.err(format!("unexpected {} at the end of the line", show(rest))))
            }
        }
    }

    fn rest_of_line(&self) -> &'a [u8] {
        let b: &'a [u8] = self.b;
        let end = b[self.pos..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(b.len(), |p| self.pos + p);
        &b[self.pos..end]
    }

    /// Skips blank and comment-only lines; returns the indentation of the next content line
    /// (positioned at its first non-space byte), or `None` at the end of input.
    fn next_content_line(&mut self) -> Option<usize> {
        loop {
            let start = self.pos;
            while matches!(self.peek(), Some(b' ' | b'\t')) {
                self.pos += 1;
            }
            match self.peek() {
                None => return None,
                Some(b'\n') => {
                    self.pos += 1;
                    self.line += 1;
                }
                Some(b'\r') if self.b.get(self.pos + 1) == Some(&b'\n') => {
                    self.pos += 2;
                    self.line += 1;
                }
                Some(b'#') => {
                    while !matches!(self.peek(), None | Some(b'\n')) {
                        self.pos += 1;
                    }
                }
                Some(_) => return Some(self.pos - start),
            }
        }
    }

    /// Skips whitespace including newlines (inside a flow mapping).
    fn skip_ws(&mut self) {
        while let Some(c) = self.peek() {
            match c {
                b' ' | b'\t' | b'\r' => self.pos += 1,
                b'\n' => {
                    self.pos += 1;
                    self.line += 1;
                }
                _ => break,
            }
        }
    }

    /// A key: letters, digits, `_`, then `:`.
    fn key(&mut self) -> Result<&'a [u8]> {
        let b: &'a [u8] = self.b;
        let start = self.pos;
        while matches!(self.peek(), Some(c) if c.is_ascii_alphanumeric() || c == b'_') {
            self.pos += 1;
        }
        let k = &b[start..self.pos];
        if k.is_empty() || self.peek() != Some(b':') {
            let rest = self.rest_of_line();
            return Err(self.err(format!("expected \"key:\", found {}", show(rest))));
        }
        self.pos += 1;
        Ok(k)
    }

    /// A flow-mapping value: a double-quoted string (its content) or a plain scalar up to
    /// `,`, `}` or the end of the line.
    fn value(&mut self) -> Result<&'a [u8]> {
        let b: &'a [u8] = self.b;
        self.skip_spaces();
        if self.peek() == Some(b'"') {
            let start = self.pos + 1;
            let Some(len) = b[start..].iter().position(|&c| c == b'"' || c == b'\n') else {
                return Err(self.err("unterminated string"));
            };
            if b[start + len] != b'"' {
                return Err(self.err("string not closed on its line"));
            }
            self.pos = start + len + 1;
            return Ok(&b[start..start + len]);
        }
        let start = self.pos;
        while !matches!(
            self.peek(),
            None | Some(b',' | b'}' | b'\n' | b' ' | b'\t' | b'\r')
        ) {
            self.pos += 1;
        }
        Ok(&b[start..self.pos])
    }

    /// A flow mapping `{ key:value, … }` starting at `{`, as (key, value) pairs.
    fn flow_map(&mut self, out: &mut Vec<(&'a [u8], &'a [u8])>) -> Result<()> {
        out.clear();
        if self.peek() != Some(b'{') {
            let rest = self.rest_of_line();
            return Err(self.err(format!(
                "expected a flow mapping \"{{ key:value, … }}\", found {}",
                show(rest)
            )));
        }
        self.pos += 1;
        loop {
            self.skip_ws();
            if self.peek() == Some(b'}') {
                self.pos += 1;
                return Ok(());
            }
            if self.peek().is_none() {
                return Err(self.err("file ends inside a mapping (truncated)"));
            }
            let k = self.key()?;
            let v = self.value()?;
            out.push((k, v));
            self.skip_ws();
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b'}') => {}
                None => return Err(self.err("file ends inside a mapping (truncated)")),
                Some(_) => {
                    let rest = self.rest_of_line();
                    return Err(self.err(format!("expected \",\" or \"}}\", found {}", show(rest))));
                }
            }
        }
    }

    /// The items of a block sequence at indentation greater than `parent_indent`, each
    /// handed to `item` with its line.
    fn sequence(
        &mut self,
        parent_indent: usize,
        mut item: impl FnMut(&[(&'a [u8], &'a [u8])], usize) -> Result<()>,
    ) -> Result<()> {
        let mut pairs = Vec::new();
        loop {
            match self.next_content_line() {
                Some(ind) if ind >= parent_indent && self.peek() == Some(b'-') => {
                    self.pos += 1;
                    self.skip_spaces();
                    let line = self.line;
                    self.flow_map(&mut pairs)?;
                    self.end_of_line()?;
                    item(&pairs, line)?;
                }
                Some(_) => {
                    // Not an item: leave the whole line for the caller.
                    self.pos = self.b[..self.pos]
                        .iter()
                        .rposition(|&c| c == b'\n')
                        .map_or(0, |p| p + 1);
                    return Ok(());
                }
                None => return Ok(()),
            }
        }
    }
}

fn int(v: &[u8]) -> Option<i64> {
    let s = std::str::from_utf8(v).ok()?;
    if s.is_empty() || s.len() > 20 {
        return None;
    }
    s.parse().ok()
}

fn real(v: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(v).ok()?;
    if s.is_empty()
        || s.len() > 40
        || !s
            .bytes()
            .all(|c| c.is_ascii_digit() || b"+-.eE".contains(&c))
    {
        return None;
    }
    s.parse().ok()
}

/// 32 descriptor bytes from DBoW2's `"b0 b1 … b31 "` or DBoW3's `"dbw3 0 32 b0 … b31"`.
fn descriptor(v: &[u8]) -> std::result::Result<Descriptor, String> {
    let mut toks = v
        .split(|c| matches!(c, b' ' | b'\t'))
        .filter(|t| !t.is_empty())
        .peekable();
    if toks.peek() == Some(&&b"dbw3"[..]) {
        toks.next();
        let ty = toks.next().and_then(int);
        let cols = toks.next().and_then(int);
        if ty != Some(0) || cols != Some(32) {
            return Err(format!(
                "DBoW3 descriptor of type {} with {} columns: thermal-vpr supports 32-byte ORB \
                 descriptors (CV_8U = 0, 32 columns) only",
                ty.map_or("?".into(), |t| t.to_string()),
                cols.map_or("?".into(), |c| c.to_string())
            ));
        }
    }
    let mut d = [0u8; 32];
    let mut n = 0;
    for t in toks {
        let b = int(t).filter(|b| (0..=255).contains(b)).ok_or_else(|| {
            format!(
                "descriptor byte {n} = {} is not an integer in 0..=255",
                show(t)
            )
        })?;
        if n == 32 {
            return Err("descriptor has more than 32 bytes (not ORB)".into());
        }
        d[n] = b as u8;
        n += 1;
    }
    if n != 32 {
        return Err(format!("descriptor has {n} bytes, expected 32 (ORB)"));
    }
    Ok(Descriptor(d))
}

/// Parses a DBoW2 YAML image; `src` names it in errors.
pub(crate) fn parse(bytes: &[u8], src: &str) -> Result<Vocabulary> {
    let text = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let mut p = Parser {
        b: text,
        pos: 0,
        line: 1,
        src,
    };
    if !text.starts_with(b"%YAML") {
        return Err(p.err("not a YAML file: the first line is not a %YAML directive (OpenCV writes \"%YAML:1.0\")"));
    }
    p.pos = p.rest_of_line().len();
    p.end_of_line()?;
    // Find the top-level `vocabulary:` key.
    loop {
        match p.next_content_line() {
            None => {
                return Err(
                    p.err("no top-level \"vocabulary:\" mapping (is this a DBoW2 vocabulary?)")
                )
            }
            Some(0) => {
                let rest = p.rest_of_line();
                if rest.starts_with(b"---") || rest.starts_with(b"...") {
                    p.pos += rest.len();
                    p.end_of_line()?;
                    continue;
                }
                let k = p.key()?;
                if k == b"vocabulary" {
                    p.end_of_line()?;
                    break;
                }
                // Another top-level entry: skip its line (its indented block follows).
                p.pos += p.rest_of_line().len();
                p.end_of_line()?;
            }
            Some(_) => {
                p.pos += p.rest_of_line().len();
                p.end_of_line()?;
            }
        }
    }
    let vocab_line = p.line - 1;
    let mut scalars: [Option<(i64, usize)>; 4] = [None; 4];
    let names = ["k", "L", "scoringType", "weightingType"];
    let mut records: Option<Vec<NodeRecord>> = None;
    let mut words: Option<Vec<(u64, u64, u64)>> = None;
    // The node and word lists grow one parsed item at a time, so with the input.
    while let Some(indent) = p.next_content_line() {
        if indent == 0 {
            break;
        }
        let line = p.line;
        let key = p.key()?;
        if let Some(i) = names.iter().position(|n| n.as_bytes() == key) {
            if scalars[i].is_some() {
                return Err(p.err(format!("{} given twice", names[i])));
            }
            let v = p.value()?;
            let n = int(v)
                .ok_or_else(|| p.err(format!("{} {} is not an integer", names[i], show(v))))?;
            scalars[i] = Some((n, line));
            p.end_of_line()?;
        } else if key == b"nodes" || key == b"words" {
            let is_nodes = key == b"nodes";
            if (is_nodes && records.is_some()) || (!is_nodes && words.is_some()) {
                return Err(p.err(format!("{} given twice", String::from_utf8_lossy(key))));
            }
            p.skip_spaces();
            let empty = p.rest_of_line().starts_with(b"[]");
            if empty {
                p.pos += 2;
            }
            p.end_of_line()?;
            if is_nodes {
                let mut recs = Vec::new();
                if !empty {
                    p.sequence(indent, |pairs, line| {
                        recs.push(node(pairs, line, src)?);
                        Ok(())
                    })?;
                }
                records = Some(recs);
            } else {
                let mut ws = Vec::new();
                if !empty {
                    p.sequence(indent, |pairs, line| {
                        ws.push(word(pairs, line, src)?);
                        Ok(())
                    })?;
                }
                words = Some(ws);
            }
        } else {
            return Err(Error::format_at(
                src,
                format!("line {line}"),
                format!(
                    "unexpected key {} in the vocabulary (expected k, L, scoringType, weightingType, nodes, words)",
                    show(key)
                ),
            ));
        }
    }
    let at_vocab = format!("line {vocab_line}");
    let mut vals = [0i64; 4];
    for (i, s) in scalars.iter().enumerate() {
        vals[i] = s
            .ok_or_else(|| {
                Error::format_at(src, &at_vocab, format!("the vocabulary lacks {}", names[i]))
            })?
            .0;
    }
    let params = Params {
        k: vals[0],
        depth: vals[1],
        scoring: vals[2],
        weighting: vals[3],
    };
    let first_line = scalars
        .iter()
        .flatten()
        .map(|s| s.1)
        .min()
        .unwrap_or(vocab_line);
    let (k, depth, scoring, weighting) =
        builder::params(&params, src, &format!("line {first_line}"))?;
    let records =
        records.ok_or_else(|| Error::format_at(src, &at_vocab, "the vocabulary lacks nodes"))?;
    let words =
        words.ok_or_else(|| Error::format_at(src, &at_vocab, "the vocabulary lacks words"))?;
    builder::build(
        k,
        depth,
        scoring,
        weighting,
        &records,
        Some(&words),
        Loc::Line,
        src,
    )
}

fn field<'a>(pairs: &[(&[u8], &'a [u8])], name: &str, line: usize, src: &str) -> Result<&'a [u8]> {
    let mut found = pairs.iter().filter(|(k, _)| *k == name.as_bytes());
    let v = found.next().ok_or_else(|| {
        Error::format_at(src, format!("line {line}"), format!("item lacks {name}"))
    })?;
    if found.next().is_some() {
        return Err(Error::format_at(
            src,
            format!("line {line}"),
            format!("item has {name} twice"),
        ));
    }
    Ok(v.1)
}

fn uint_field(pairs: &[(&[u8], &[u8])], name: &str, line: usize, src: &str) -> Result<u64> {
    let v = field(pairs, name, line, src)?;
    int(v)
        .filter(|&n| (0..=u32::MAX as i64).contains(&n))
        .map(|n| n as u64)
        .ok_or_else(|| {
            Error::format_at(
                src,
                format!("line {line}"),
                format!("{name} {} is not a 32-bit non-negative integer", show(v)),
            )
        })
}

fn check_keys(pairs: &[(&[u8], &[u8])], allowed: &[&str], line: usize, src: &str) -> Result<()> {
    if let Some((k, _)) = pairs
        .iter()
        .find(|(k, _)| !allowed.iter().any(|a| a.as_bytes() == *k))
    {
        return Err(Error::format_at(
            src,
            format!("line {line}"),
            format!(
                "unexpected key {} (expected {})",
                show(k),
                allowed.join(", ")
            ),
        ));
    }
    Ok(())
}

fn node(pairs: &[(&[u8], &[u8])], line: usize, src: &str) -> Result<NodeRecord> {
    check_keys(
        pairs,
        &["nodeId", "parentId", "weight", "descriptor"],
        line,
        src,
    )?;
    let id = uint_field(pairs, "nodeId", line, src)?;
    let parent = uint_field(pairs, "parentId", line, src)?;
    let w = field(pairs, "weight", line, src)?;
    let weight = real(w).ok_or_else(|| {
        Error::format_at(
            src,
            format!("line {line}"),
            format!("weight {} is not a finite number", show(w)),
        )
    })?;
    let descriptor = descriptor(field(pairs, "descriptor", line, src)?)
        .map_err(|why| Error::format_at(src, format!("line {line}"), why))?;
    Ok(NodeRecord {
        id,
        parent,
        descriptor,
        weight,
        is_leaf: None,
        at: line as u64,
    })
}

fn word(pairs: &[(&[u8], &[u8])], line: usize, src: &str) -> Result<(u64, u64, u64)> {
    check_keys(pairs, &["wordId", "nodeId"], line, src)?;
    Ok((
        uint_field(pairs, "wordId", line, src)?,
        uint_field(pairs, "nodeId", line, src)?,
        line as u64,
    ))
}
