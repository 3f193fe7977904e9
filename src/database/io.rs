//! The database file format (version 3): little-endian, checksummed, every length checked
//! against the bytes actually present before anything is allocated.
//!
//! ```text
//! offset  size  field
//!      0     8  magic            89 'T' 'V' 'P' 'R' 'D' 'B' 0A   (PNG-style: catches 7-bit
//!                                                                 and newline-converting copies)
//!      8     4  version          u32 = 3
//!     12     1  scoring          DBoW2 code: 0 L1, 1 L2, 2 χ², 3 KL, 4 Bhattacharyya, 5 Dot
//!     13     1  direct index     0 none, 1 levels
//!     14     2  reserved         0
//!     16     4  di levels        u32 (0 without direct index)
//!     20     4  word count       u32 ≥ 1
//!     24     4  next id          u32: the id the next added entry gets (2³² − 1: full)
//!     28     4  entry count      u32
//!     32     8  vocabulary fingerprint  u64, given by the caller on save, checked on load
//!     40     8  payload length   u64 = file length − 56
//!     48     …  entry count records, in strictly increasing id (< next id):
//!                 u32 id, u32 n (words), u32 m (feature-vector nodes, 0xFFFF_FFFF = none)
//!                 n × u32 word ids (strictly increasing, < word count)
//!                 n × f64 values (in (0, 1e30], see `MAX_VALUE`)
//!                 if m ≠ none: m × u32 node ids (strictly increasing),
//!                              m × u32 feature counts (≥ 1),
//!                              Σcounts × u32 feature indices (non-decreasing per node)
//!        8  manifest length  u64 = j
//!        j  manifest         UTF-8 JSON (see [`manifest`](super::manifest)): pipeline spec
//!                            and entry labels, each label's id a live entry
//!    end−8   8  XXH3-64 (seed 0, crate twox-hash) of every byte before it
//! ```
//!
//! Version 3 added the manifest, which before lived in a `<db>.json` sidecar written after the
//! database: a kill between the two renames left a database beside another's labels, and a
//! mismatched sidecar was accepted. Versions 1 (a trailing CRC-32) and 2 (no manifest) are
//! refused as unsupported versions (no released tool wrote them); rebuild such a database
//! with `tvpr index`.
//!
//! The posting lists are not stored: they are rebuilt from the entries on load (two passes:
//! count per word, then fill lists allocated to their exact size), which keeps the file
//! free of redundant data that would need cross-checking. Loading allocates O(file size):
//! every count is checked against the remaining bytes first, and the inverted index is keyed
//! by the words present, never sized by the word count.

use std::hash::Hasher;
use std::io::Write;
use std::path::Path;

use super::manifest::{Manifest, ManifestJson, MANIFEST_VERSION};
use super::{Database, DirectIndex, Entry, EntryId, MAX_VALUE};
use crate::bow::{BowVector, FeatureVector};
use crate::envelope::Envelope;
use crate::error::{Error, Result};
use crate::scoring::ScoringType;
use twox_hash::XxHash3_64;

/// The first 8 bytes of a database file.
pub(crate) const MAGIC: [u8; 8] = *b"\x89TVPRDB\n";
/// The format version written by this build (and the only one it reads).
pub(crate) const VERSION: u32 = 3;
/// Length of the fixed header.
pub(crate) const HEADER_LEN: usize = 48;
/// Length of the trailing checksum (XXH3-64).
pub(crate) const CHECKSUM_LEN: usize = 8;

/// Magic, version, header and checksum sizes, and where the payload length is (byte 40).
const ENVELOPE: Envelope = Envelope {
    magic: MAGIC,
    what: "database file",
    versioned: "database format",
    version: VERSION,
    header_len: HEADER_LEN,
    payload_len_at: 40,
    checksum_len: CHECKSUM_LEN,
};
/// Feature-vector node count marking an entry without feature vector.
const NO_FEATURES: u32 = u32::MAX;
/// Bytes of an entry record with no word and no feature vector.
const MIN_RECORD_LEN: u64 = 12;

impl Database {
    /// Saves the database to `path` atomically (temporary file, sync, rename) in the format described
    /// in [`io`](self), recording `vocabulary_fingerprint` (any value identifying the
    /// vocabulary the vectors came from; [`Database::load`] can check it). Streams the file:
    /// no copy of the database is built in memory.
    pub fn save(&self, path: impl AsRef<Path>, vocabulary_fingerprint: u64) -> Result<()> {
        let path = path.as_ref();
        let manifest = self.manifest_bytes();
        crate::atomic::write_atomic(path, |w| {
            let mut out = HashWriter {
                inner: w,
                hasher: XxHash3_64::new(),
            };
            self.write_body(&mut out, vocabulary_fingerprint, &manifest)
                .map_err(|e| Error::io(path, e))?;
            let sum = out.hasher.finish();
            out.inner
                .write_all(&sum.to_le_bytes())
                .map_err(|e| Error::io(path, e))
        })
    }

    /// The file image [`save`](Self::save) writes, in memory.
    pub fn to_bytes(&self, vocabulary_fingerprint: u64) -> Vec<u8> {
        let manifest = self.manifest_bytes();
        let mut bytes = Vec::with_capacity(self.file_len(&manifest));
        self.write_body(&mut bytes, vocabulary_fingerprint, &manifest)
            .expect("writing to a Vec cannot fail");
        let sum = XxHash3_64::oneshot(&bytes);
        bytes.extend_from_slice(&sum.to_le_bytes());
        bytes
    }

    /// Loads a database saved by [`save`](Self::save). With `expected_fingerprint = Some(f)`,
    /// a file recording another vocabulary fingerprint is refused.
    ///
    /// Fails with [`Error::Io`] when the file cannot be read and [`Error::Format`] when it is
    /// not a valid database file (bad magic, unsupported version, wrong length, checksum
    /// mismatch, any field out of range, fingerprint mismatch); never panics, and allocates
    /// O(file size).
    pub fn load(path: impl AsRef<Path>, expected_fingerprint: Option<u64>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&bytes, &path.display().to_string(), expected_fingerprint)
    }

    /// [`load`](Self::load) through a read-only memory map of the file instead of a copy in
    /// memory: the file's pages stay in the page cache, which the kernel can reclaim, so
    /// the peak memory is the database's own (16 bytes per stored word plus the inverted
    /// index) rather than that plus the file (12 bytes per word). The file is still parsed
    /// and checked completely, and the posting lists rebuilt, so the time is `load`'s less
    /// the copy. Use it for databases of millions of entries.
    ///
    /// # Safety
    ///
    /// The file must not be modified or truncated by anyone while this call runs (the
    /// database keeps no reference to the map afterwards): a change to the mapped pages
    /// would be read unchecked, and a truncation makes the next access fault with `SIGBUS`.
    /// This is the usual contract of memory-mapped files (`memmap2::Mmap::map`); use
    /// [`load`](Self::load) when it cannot be guaranteed.
    pub unsafe fn load_mapped(
        path: impl AsRef<Path>,
        expected_fingerprint: Option<u64>,
    ) -> Result<Self> {
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        if file.metadata().map_err(|e| Error::io(path, e))?.len() == 0 {
            // An empty file cannot be mapped; `parse` reports it as truncated.
            return Self::parse(&[], &path.display().to_string(), expected_fingerprint);
        }
        // SAFETY: the caller guarantees that the file is not changed while it is mapped, and
        // the map is dropped before this function returns.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
        Self::parse(&map, &path.display().to_string(), expected_fingerprint)
    }

    /// [`load`](Self::load) from bytes in memory (errors name the source `<memory>`).
    pub fn from_bytes(bytes: &[u8], expected_fingerprint: Option<u64>) -> Result<Self> {
        Self::parse(bytes, "<memory>", expected_fingerprint)
    }

    /// The vocabulary fingerprint recorded in a database file image, after checking its
    /// magic, version, length and checksum (without parsing the entries).
    pub fn fingerprint_of(bytes: &[u8]) -> Result<u64> {
        let header = Header::read(bytes, "<memory>")?;
        Ok(header.fingerprint)
    }

    fn file_len(&self, manifest: &[u8]) -> usize {
        HEADER_LEN + self.payload_len(manifest) as usize + CHECKSUM_LEN
    }

    /// The manifest as stored (see [`manifest`](super::manifest)).
    fn manifest_bytes(&self) -> Vec<u8> {
        serde_json::to_vec(&ManifestJson::from(&self.manifest))
            .expect("a manifest of strings and numbers serialises")
    }

    fn payload_len(&self, manifest: &[u8]) -> u64 {
        8 + manifest.len() as u64
            + self
                .entries
                .iter()
                .flatten()
                .map(|e| {
                    let fv = e.features.as_ref().map_or(0, |f| {
                        8 * f.len() as u64
                            + 4 * f.entries().iter().map(|(_, l)| l.len() as u64).sum::<u64>()
                    });
                    MIN_RECORD_LEN + 12 * e.bow.len() as u64 + fv
                })
                .sum::<u64>()
    }

    fn write_body(
        &self,
        w: &mut impl Write,
        fingerprint: u64,
        manifest: &[u8],
    ) -> std::io::Result<()> {
        let (di_kind, di_levels) = match self.direct_index {
            DirectIndex::None => (0u8, 0u32),
            DirectIndex::Levels(l) => (1, l),
        };
        let mut header = [0u8; HEADER_LEN];
        header[0..8].copy_from_slice(&MAGIC);
        header[8..12].copy_from_slice(&VERSION.to_le_bytes());
        header[12] = self.scoring.code();
        header[13] = di_kind;
        header[16..20].copy_from_slice(&di_levels.to_le_bytes());
        header[20..24].copy_from_slice(&self.word_count.to_le_bytes());
        header[24..28].copy_from_slice(&self.next_id.to_le_bytes());
        header[28..32].copy_from_slice(&(self.live as u32).to_le_bytes());
        header[32..40].copy_from_slice(&fingerprint.to_le_bytes());
        header[40..48].copy_from_slice(&self.payload_len(manifest).to_le_bytes());
        w.write_all(&header)?;
        let mut buf = Vec::new();
        for (&id, entry) in self.slot_ids.iter().zip(&self.entries) {
            let Some(entry) = entry else { continue };
            buf.clear();
            let words = entry.bow.entries();
            let m = entry
                .features
                .as_ref()
                .map_or(NO_FEATURES, |f| f.len() as u32);
            for x in [id, words.len() as u32, m] {
                buf.extend_from_slice(&x.to_le_bytes());
            }
            for &(word, _) in words {
                buf.extend_from_slice(&word.to_le_bytes());
            }
            for &(_, value) in words {
                buf.extend_from_slice(&value.to_le_bytes());
            }
            if let Some(f) = &entry.features {
                for (node, _) in f.entries() {
                    buf.extend_from_slice(&node.to_le_bytes());
                }
                for (_, list) in f.entries() {
                    buf.extend_from_slice(&(list.len() as u32).to_le_bytes());
                }
                for (_, list) in f.entries() {
                    for &i in list {
                        buf.extend_from_slice(&i.to_le_bytes());
                    }
                }
            }
            w.write_all(&buf)?;
        }
        w.write_all(&(manifest.len() as u64).to_le_bytes())?;
        w.write_all(manifest)
    }

    fn parse(bytes: &[u8], name: &str, expected_fingerprint: Option<u64>) -> Result<Self> {
        let header = Header::read(bytes, name)?;
        if let Some(expected) = expected_fingerprint {
            if expected != header.fingerprint {
                return Err(Error::VocabularyMismatch {
                    source_name: name.to_string(),
                    found: header.fingerprint,
                    expected,
                });
            }
        }
        let mut r = Reader {
            bytes: &bytes[..bytes.len() - CHECKSUM_LEN],
            pos: HEADER_LEN,
            name,
        };
        let mut db = Database::new(header.scoring, header.word_count, header.direct_index)?;
        db.next_id = header.next_id;
        let n_entries = header.entry_count as usize;
        r.check_room(header.entry_count as u64, MIN_RECORD_LEN, "entry count")?;
        let mut records: Vec<(EntryId, Entry)> = Vec::with_capacity(n_entries);
        for _ in 0..n_entries {
            let at = r.pos;
            let id = r.u32()?;
            if records.last().is_some_and(|&(prev, _)| prev >= id) {
                return Err(r.error_at(at, format!("entry id {id} not above the previous one")));
            }
            if id >= header.next_id {
                return Err(r.error_at(
                    at,
                    format!("entry id {id} not below the next id {}", header.next_id),
                ));
            }
            let n = r.u32()?;
            let m = r.u32()?;
            let bow = r.bow(n, header.word_count)?;
            let features = if m == NO_FEATURES {
                None
            } else if !header.direct_index.is_enabled() {
                return Err(r.error_at(
                    at,
                    format!("entry {id} has a feature vector but the database has no direct index"),
                ));
            } else {
                Some(r.feature_vector(m)?)
            };
            records.push((id, Entry { bow, features }));
        }
        let manifest = r.manifest(&records)?;
        if r.pos != r.bytes.len() {
            return Err(r.error_at(
                r.pos,
                format!("{} bytes after the manifest", r.bytes.len() - r.pos),
            ));
        }
        db.append(records);
        db.manifest = manifest;
        Ok(db)
    }
}

/// The validated fixed header.
struct Header {
    scoring: ScoringType,
    direct_index: DirectIndex,
    word_count: u32,
    next_id: u32,
    entry_count: u32,
    fingerprint: u64,
}

impl Header {
    /// Checks length, magic, version, payload length and checksum, then the header fields.
    fn read(bytes: &[u8], name: &str) -> Result<Self> {
        let fail = |at: usize, reason: String| Error::format_at(name, format!("byte {at}"), reason);
        let body = ENVELOPE.open(bytes, name)?;
        let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        let u64_at = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
        let stored = u64_at(body.len());
        let computed = XxHash3_64::oneshot(body);
        if stored != computed {
            return Err(Error::Checksum {
                source_name: name.to_string(),
                at: body.len() as u64,
                stored,
                computed,
            });
        }
        let scoring = ScoringType::from_code(bytes[12])
            .ok_or_else(|| fail(12, format!("unknown scoring code {}", bytes[12])))?;
        let levels = u32_at(16);
        let direct_index = match bytes[13] {
            0 if levels == 0 => DirectIndex::None,
            0 => {
                return Err(fail(
                    16,
                    format!("direct index levels {levels} without direct index"),
                ))
            }
            1 => DirectIndex::Levels(levels),
            k => return Err(fail(13, format!("unknown direct index kind {k}"))),
        };
        if bytes[14] != 0 || bytes[15] != 0 {
            return Err(fail(14, "reserved bytes are not zero".into()));
        }
        let word_count = u32_at(20);
        if word_count == 0 {
            return Err(fail(20, "word count 0".into()));
        }
        // 2³² − 1 is a full database's (every id below it used): it loads, and refuses to add.
        let next_id = u32_at(24);
        let entry_count = u32_at(28);
        if entry_count > next_id {
            return Err(fail(
                28,
                format!("{entry_count} entries but ids only reach {next_id}"),
            ));
        }
        Ok(Header {
            scoring,
            direct_index,
            word_count,
            next_id,
            entry_count,
            fingerprint: u64_at(32),
        })
    }
}

/// A cursor over the payload that turns every overrun into a typed error.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    name: &'a str,
}

impl Reader<'_> {
    fn error_at(&self, at: usize, reason: String) -> Error {
        Error::format_at(self.name, format!("byte {at}"), reason)
    }

    /// Fails unless `count` items of `size` bytes fit in the remaining bytes.
    fn check_room(&self, count: u64, size: u64, what: &str) -> Result<()> {
        let remaining = (self.bytes.len() - self.pos) as u64;
        match count.checked_mul(size) {
            Some(need) if need <= remaining => Ok(()),
            _ => Err(self.error_at(
                self.pos,
                format!("{what} {count} needs more than the {remaining} bytes left"),
            )),
        }
    }

    fn take(&mut self, n: usize) -> Result<&[u8]> {
        if self.bytes.len() - self.pos < n {
            return Err(self.error_at(self.pos, "unexpected end of data".into()));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// The manifest after the entries: its length, then JSON whose labels name entries of
    /// `records` (sorted by id).
    fn manifest(&mut self, records: &[(EntryId, Entry)]) -> Result<Manifest> {
        let len = u64::from_le_bytes(self.take(8)?.try_into().unwrap());
        self.check_room(len, 1, "manifest length")?;
        let json_at = self.pos;
        let raw = self.take(len as usize)?;
        let json: ManifestJson = serde_json::from_slice(raw)
            .map_err(|e| self.error_at(json_at, format!("manifest is not valid: {e}")))?;
        if json.version != MANIFEST_VERSION {
            return Err(self.error_at(
                json_at,
                format!(
                    "unsupported manifest version {} (this build reads {MANIFEST_VERSION})",
                    json.version
                ),
            ));
        }
        if let Some(spec) = &json.pipeline {
            spec.validate().map_err(|e| {
                self.error_at(json_at, format!("manifest pipeline is not valid: {e}"))
            })?;
        }
        let mut labels = std::collections::BTreeMap::new();
        for (id, label) in json.labels {
            if labels.last_key_value().is_some_and(|(&prev, _)| prev >= id) {
                return Err(self.error_at(
                    json_at,
                    format!("manifest label ids not strictly increasing at {id}"),
                ));
            }
            if records.binary_search_by_key(&id, |(e, _)| *e).is_err() {
                return Err(self.error_at(
                    json_at,
                    format!("manifest labels entry {id}, which the database does not hold"),
                ));
            }
            labels.insert(id, label);
        }
        Ok(Manifest {
            pipeline: json.pipeline,
            labels,
        })
    }

    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }

    /// `count` little-endian u32s (room already checked or checked here).
    fn u32s(&mut self, count: u64, what: &str) -> Result<Vec<u32>> {
        self.check_room(count, 4, what)?;
        let raw = self.take(4 * count as usize)?;
        Ok(raw
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }

    fn bow(&mut self, n: u32, word_count: u32) -> Result<BowVector> {
        let at = self.pos;
        self.check_room(n as u64, 12, "word count of entry")?;
        let words = self.u32s(n as u64, "word count of entry")?;
        let values = self.take(8 * n as usize)?;
        let mut pairs = Vec::with_capacity(n as usize);
        for (k, (&word, raw)) in words.iter().zip(values.chunks_exact(8)).enumerate() {
            let value = f64::from_le_bytes(raw.try_into().unwrap());
            if word >= word_count {
                return Err(self.error_at(
                    at + 4 * k,
                    format!("word id {word} not below the word count {word_count}"),
                ));
            }
            if k > 0 && words[k - 1] >= word {
                return Err(self.error_at(at + 4 * k, "word ids not strictly increasing".into()));
            }
            if !(value > 0.0 && value <= MAX_VALUE) {
                return Err(self.error_at(
                    at + 4 * n as usize + 8 * k,
                    format!("word {word} has value {value}; values must be in (0, {MAX_VALUE:e}]"),
                ));
            }
            pairs.push((word, value));
        }
        // Sorted and validated above, so from_sorted cannot refuse it.
        BowVector::from_sorted(pairs)
            .ok_or_else(|| self.error_at(at, "word ids not strictly increasing".into()))
    }

    fn feature_vector(&mut self, m: u32) -> Result<FeatureVector> {
        let at = self.pos;
        self.check_room(m as u64, 8, "node count of feature vector")?;
        let nodes = self.u32s(m as u64, "node count of feature vector")?;
        let counts = self.u32s(m as u64, "node count of feature vector")?;
        if let Some(k) = (1..nodes.len()).find(|&k| nodes[k - 1] >= nodes[k]) {
            return Err(self.error_at(
                at + 4 * k,
                "feature-vector nodes not strictly increasing".into(),
            ));
        }
        if let Some(k) = counts.iter().position(|&c| c == 0) {
            return Err(self.error_at(
                at + 4 * (m as usize + k),
                "feature-vector node with no feature".into(),
            ));
        }
        let total: u64 = counts.iter().map(|&c| c as u64).sum();
        self.check_room(total, 4, "feature count of feature vector")?;
        let features_at = self.pos;
        let features = self.u32s(total, "feature count of feature vector")?;
        let mut pairs = Vec::with_capacity(total as usize);
        let mut k = 0;
        for (&node, &c) in nodes.iter().zip(&counts) {
            let list = &features[k..k + c as usize];
            if let Some(j) = (1..list.len()).find(|&j| list[j - 1] >= list[j]) {
                return Err(self.error_at(
                    features_at + 4 * (k + j),
                    format!("features of node {node} not strictly increasing"),
                ));
            }
            pairs.extend(list.iter().map(|&f| (node, f)));
            k += c as usize;
        }
        let features = FeatureVector::from_pairs(pairs);
        // What is left of the invariant: a feature under two nodes.
        features
            .check()
            .map_err(|reason| self.error_at(features_at, format!("feature vector: {reason}")))?;
        Ok(features)
    }
}

/// A writer that feeds everything written through XXH3-64.
struct HashWriter<W> {
    inner: W,
    hasher: XxHash3_64,
}

impl<W: Write> Write for HashWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.write(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}
