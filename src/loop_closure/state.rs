//! Saving and loading a [`LoopDetector`]'s whole state (version 1): the parameters, the
//! database, the keyframes with their covisibility edges and the strategy's temporal state,
//! so that a loaded detector continues exactly as the saved one would have.
//!
//! Little-endian, checksummed; every count is checked against the bytes actually present
//! before anything is allocated, and every cross-reference (entries, edges, groups, direct
//! index) is validated before the detector is built, so a hostile file is refused with
//! [`Error::Format`] and never panics.
//!
//! ```text
//! offset  size  field
//!      0     8  magic         89 'T' 'V' 'P' 'R' 'L' 'C' 0A
//!      8     4  version       u32 = 1
//!     12     4  reserved      0
//!     16     8  vocabulary fingerprint (`Vocabulary::fingerprint`), checked on load
//!     24     8  payload length = file length − 36
//!     32     …  payload:
//!               u32 p, p bytes: the parameters as JSON (`LoopDetectorParams`, serde)
//!               u64 d, d bytes: the database file image (`Database::to_bytes`, its own
//!                  magic, checksum and the same fingerprint)
//!               u8 flags (bit 0: last id, bit 1: last timestamp, bit 2: last detected
//!                  entry present; other bits 0), u64 last id, f64 last timestamp,
//!                  u32 last detected entry (0 when absent)
//!               u32 k keyframes, in increasing entry, each:
//!                  u64 id, f64 timestamp, u32 entry, u32 n features,
//!                  n × (f32 x, f32 y, f32 angle), n × 32 bytes descriptor,
//!                  u32 t (n with the covisibility strategy, 0 with islands),
//!                  t × u32 feature tracks (distinct, below the next track id),
//!                  u32 m edges, m × (u32 neighbour entry, u32 weight), neighbours below the
//!                  keyframe's own entry, increasing (each undirected edge once)
//!               u8 strategy (0 islands, 1 covisibility), matching the parameters:
//!                  islands: u8 window present; if 1: u32 consistent entries,
//!                     u32 last query entry, u32 first, u32 last, f64 score,
//!                     u32 best entry, f64 best score
//!                  covisibility: u32 last loop entry, u32 next track id, u32 g groups,
//!                     each: u32 counter, u32 s, s × u32 member entries (increasing,
//!                     present)
//!  end−4     4  CRC-32 (IEEE, crate crc32fast) of every byte before it
//! ```

use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use super::covisibility::{ConsistentGroup, CovisibilityState};
use super::islands::{Island, IslandState, TemporalWindow};
use super::keyframe::{KeyframeStore, StoredKeyframe};
use super::tracks::Tracks;
use super::{levels_up, LoopDetector, LoopDetectorParams, Strategy, StrategyState};
use crate::database::{Database, DirectIndex, EntryId};
use crate::envelope::Envelope;
use crate::error::{Error, Result};
use crate::features::Descriptor;
use crate::vocabulary::Vocabulary;

/// The first 8 bytes of a loop-detector state file.
pub const MAGIC: [u8; 8] = *b"\x89TVPRLC\n";
/// The format version written by this build (and the only one it reads).
pub const VERSION: u32 = 1;
/// Length of the fixed header.
pub const HEADER_LEN: usize = 32;
/// Length of the trailing checksum.
pub const CHECKSUM_LEN: usize = 4;

/// Magic, version, header and checksum sizes, and where the payload length is (byte 24).
const ENVELOPE: Envelope = Envelope {
    magic: MAGIC,
    what: "loop-detector state",
    versioned: "loop-detector state",
    version: VERSION,
    header_len: HEADER_LEN,
    payload_len_at: 24,
    checksum_len: CHECKSUM_LEN,
};
/// Bytes of a keyframe record without features or edges.
const MIN_RECORD_LEN: u64 = 8 + 8 + 4 + 4 + 4 + 4;
/// Bytes per feature of a keyframe record.
const FEATURE_LEN: u64 = 12 + 32;

struct CrcWriter<W: Write> {
    inner: W,
    hasher: crc32fast::Hasher,
}

impl<W: Write> Write for CrcWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl LoopDetector {
    /// Saves the detector's state to `path` atomically (temporary file, sync, rename) in the
    /// format described in [`state`](self). The database image is built in memory; the
    /// keyframes are streamed.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let db = self.database.to_bytes(self.vocabulary.fingerprint());
        crate::atomic::write_atomic(path, |w| {
            let mut out = CrcWriter {
                inner: w,
                hasher: crc32fast::Hasher::new(),
            };
            self.write_body(&mut out, &db)
                .map_err(|e| Error::io(path, e))?;
            let crc = out.hasher.finalize();
            out.inner
                .write_all(&crc.to_le_bytes())
                .map_err(|e| Error::io(path, e))
        })
    }

    /// The file image [`save`](Self::save) writes, in memory.
    pub fn to_bytes(&self) -> Vec<u8> {
        let db = self.database.to_bytes(self.vocabulary.fingerprint());
        let mut out = CrcWriter {
            inner: Vec::new(),
            hasher: crc32fast::Hasher::new(),
        };
        self.write_body(&mut out, &db)
            .expect("writing to a Vec cannot fail");
        let crc = out.hasher.finalize();
        let mut bytes = out.inner;
        bytes.extend_from_slice(&crc.to_le_bytes());
        bytes
    }

    /// Loads a state saved by [`save`](Self::save) for use with `vocabulary`, which must be
    /// the one the detector was built with (its fingerprint is checked).
    ///
    /// Fails with [`Error::Io`] when the file cannot be read and [`Error::Format`] when it is
    /// not a valid state file or was saved with another vocabulary; never panics, and
    /// allocates O(file size).
    pub fn load(path: impl AsRef<Path>, vocabulary: Arc<Vocabulary>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        parse(&bytes, &path.display().to_string(), vocabulary)
    }

    /// [`load`](Self::load) from bytes in memory (errors name the source `<memory>`).
    pub fn from_bytes(bytes: &[u8], vocabulary: Arc<Vocabulary>) -> Result<Self> {
        parse(bytes, "<memory>", vocabulary)
    }

    fn params_json(&self) -> Vec<u8> {
        serde_json::to_vec(&self.params).expect("parameters serialise")
    }

    fn payload_len(&self, db_len: usize, params_len: usize) -> u64 {
        let mut n = 4 + params_len as u64 + 8 + db_len as u64 + 1 + 8 + 8 + 4 + 4;
        for k in self.store.iter() {
            let edges = k.neighbours.iter().filter(|&&(e, _)| e < k.entry).count() as u64;
            n += MIN_RECORD_LEN
                + FEATURE_LEN * k.descriptors.len() as u64
                + 4 * k.tracks.len() as u64
                + 8 * edges;
        }
        n += 1;
        n += match &self.strategy {
            StrategyState::Islands(s) => 1 + if s.window.is_some() { 36 } else { 0 },
            StrategyState::Covisibility(s) => {
                12 + s
                    .groups
                    .iter()
                    .map(|g| 8 + 4 * g.members.len() as u64)
                    .sum::<u64>()
            }
        };
        n
    }

    fn write_body(&self, w: &mut impl Write, db: &[u8]) -> std::io::Result<()> {
        let params = self.params_json();
        let mut header = [0u8; HEADER_LEN];
        header[0..8].copy_from_slice(&MAGIC);
        header[8..12].copy_from_slice(&VERSION.to_le_bytes());
        header[16..24].copy_from_slice(&self.vocabulary.fingerprint().to_le_bytes());
        header[24..32].copy_from_slice(&self.payload_len(db.len(), params.len()).to_le_bytes());
        w.write_all(&header)?;
        w.write_all(&(params.len() as u32).to_le_bytes())?;
        w.write_all(&params)?;
        w.write_all(&(db.len() as u64).to_le_bytes())?;
        w.write_all(db)?;
        let flags = self.last_id.is_some() as u8
            | (self.last_timestamp.is_some() as u8) << 1
            | (self.last_detected.is_some() as u8) << 2;
        w.write_all(&[flags])?;
        w.write_all(&self.last_id.unwrap_or(0).to_le_bytes())?;
        w.write_all(&self.last_timestamp.unwrap_or(0.0).to_le_bytes())?;
        w.write_all(&self.last_detected.unwrap_or(0).to_le_bytes())?;
        w.write_all(&(self.store.len() as u32).to_le_bytes())?;
        let mut buf = Vec::new();
        for k in self.store.iter() {
            buf.clear();
            buf.extend_from_slice(&k.id.to_le_bytes());
            buf.extend_from_slice(&k.timestamp.to_le_bytes());
            buf.extend_from_slice(&k.entry.to_le_bytes());
            buf.extend_from_slice(&(k.descriptors.len() as u32).to_le_bytes());
            for (p, a) in k.points.iter().zip(&k.angles) {
                for v in [p[0], p[1], *a] {
                    buf.extend_from_slice(&v.to_le_bytes());
                }
            }
            for d in &k.descriptors {
                buf.extend_from_slice(&d.0);
            }
            buf.extend_from_slice(&(k.tracks.len() as u32).to_le_bytes());
            for t in &k.tracks {
                buf.extend_from_slice(&t.to_le_bytes());
            }
            let mut edges: Vec<(EntryId, u32)> = k
                .neighbours
                .iter()
                .copied()
                .filter(|&(e, _)| e < k.entry)
                .collect();
            edges.sort_unstable();
            buf.extend_from_slice(&(edges.len() as u32).to_le_bytes());
            for (e, weight) in edges {
                buf.extend_from_slice(&e.to_le_bytes());
                buf.extend_from_slice(&weight.to_le_bytes());
            }
            w.write_all(&buf)?;
        }
        match &self.strategy {
            StrategyState::Islands(s) => {
                w.write_all(&[0u8, s.window.is_some() as u8])?;
                if let Some(win) = &s.window {
                    let i = &win.last_island;
                    w.write_all(&win.entries.to_le_bytes())?;
                    w.write_all(&win.last_query.to_le_bytes())?;
                    w.write_all(&i.first.to_le_bytes())?;
                    w.write_all(&i.last.to_le_bytes())?;
                    w.write_all(&i.score.to_le_bytes())?;
                    w.write_all(&i.best_entry.to_le_bytes())?;
                    w.write_all(&i.best_score.to_le_bytes())?;
                }
            }
            StrategyState::Covisibility(s) => {
                w.write_all(&[1u8])?;
                w.write_all(&s.last_loop.to_le_bytes())?;
                w.write_all(&s.tracks.next.to_le_bytes())?;
                w.write_all(&(s.groups.len() as u32).to_le_bytes())?;
                for g in &s.groups {
                    w.write_all(&g.count.to_le_bytes())?;
                    w.write_all(&(g.members.len() as u32).to_le_bytes())?;
                    for m in &g.members {
                        w.write_all(&m.to_le_bytes())?;
                    }
                }
            }
        }
        Ok(())
    }
}

/// A bounds-checked little-endian reader over the payload.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    name: &'a str,
}

impl<'a> Reader<'a> {
    fn error_at(&self, at: usize, reason: impl Into<String>) -> Error {
        Error::format_at(self.name, format!("byte {at}"), reason)
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        if self.bytes.len() - self.pos < n {
            return Err(self.error_at(
                self.pos,
                format!(
                    "truncated: {what} needs {n} bytes, {} left",
                    self.bytes.len() - self.pos
                ),
            ));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn u8(&mut self, what: &str) -> Result<u8> {
        Ok(self.take(1, what)?[0])
    }

    fn u32(&mut self, what: &str) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }

    fn u64(&mut self, what: &str) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }

    fn f32(&mut self, what: &str) -> Result<f32> {
        Ok(f32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }

    fn f64(&mut self, what: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }

    /// Fails unless `count` items of at least `each` bytes fit in what is left.
    fn check_room(&self, count: u64, each: u64, what: &str) -> Result<()> {
        let left = (self.bytes.len() - self.pos) as u64;
        if count.saturating_mul(each) > left {
            return Err(self.error_at(
                self.pos,
                format!("{what} {count} does not fit in the {left} bytes left"),
            ));
        }
        Ok(())
    }
}

fn parse(bytes: &[u8], name: &str, vocabulary: Arc<Vocabulary>) -> Result<LoopDetector> {
    let fail = |at: usize, reason: String| Error::format_at(name, format!("byte {at}"), reason);
    let body = ENVELOPE.open(bytes, name)?;
    let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let u64_at = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
    let (stored, computed) = (u32_at(body.len()), crc32fast::hash(body));
    if stored != computed {
        return Err(Error::Checksum {
            source_name: name.to_string(),
            at: body.len() as u64,
            stored: stored.into(),
            computed: computed.into(),
        });
    }
    if u32_at(12) != 0 {
        return Err(fail(12, "reserved field is not 0".into()));
    }
    let fingerprint = u64_at(16);
    if fingerprint != vocabulary.fingerprint() {
        return Err(Error::VocabularyMismatch {
            source_name: name.to_string(),
            found: fingerprint,
            expected: vocabulary.fingerprint(),
        });
    }
    let mut r = Reader {
        bytes: body,
        pos: HEADER_LEN,
        name,
    };

    // Parameters.
    let at = r.pos;
    let p_len = r.u32("parameter length")? as usize;
    let json = r.take(p_len, "parameters")?;
    let params: LoopDetectorParams =
        serde_json::from_slice(json).map_err(|e| r.error_at(at + 4, format!("parameters: {e}")))?;
    params
        .validate()
        .map_err(|e| r.error_at(at + 4, format!("parameters: {e}")))?;
    super::check_scoring(&vocabulary).map_err(|e| r.error_at(at, e.to_string()))?;

    // Database.
    let at = r.pos;
    let d_len = r.u64("database length")?;
    r.check_room(d_len, 1, "database length")?;
    let db_bytes = r.take(d_len as usize, "database")?;
    let database = Database::from_bytes(db_bytes, Some(fingerprint))
        .map_err(|e| r.error_at(at + 8, format!("database: {e}")))?;
    let expected_levels = levels_up(&vocabulary, &params);
    if database.scoring() != vocabulary.scoring()
        || database.word_count() as usize != vocabulary.word_count()
        || database.direct_index() != DirectIndex::Levels(expected_levels)
    {
        return Err(r.error_at(
            at + 8,
            format!(
                "database ({:?}, {} words, {:?}) does not fit the vocabulary and parameters \
                 ({:?}, {} words, Levels({expected_levels}))",
                database.scoring(),
                database.word_count(),
                database.direct_index(),
                vocabulary.scoring(),
                vocabulary.word_count()
            ),
        ));
    }

    // Detector scalars.
    let at = r.pos;
    let flags = r.u8("flags")?;
    if flags & !0b111 != 0 {
        return Err(r.error_at(at, format!("unknown flags {flags:#04x}")));
    }
    let last_id = r.u64("last id")?;
    let last_timestamp = r.f64("last timestamp")?;
    let last_detected = r.u32("last detected entry")?;
    let last_id = (flags & 1 != 0).then_some(last_id);
    let last_timestamp = (flags & 2 != 0).then_some(last_timestamp);
    let last_detected = (flags & 4 != 0).then_some(last_detected);
    if last_timestamp.is_some_and(|t| !t.is_finite()) {
        return Err(r.error_at(at + 9, "last timestamp is not finite"));
    }
    if last_detected.is_some_and(|e| e >= database.next_id()) {
        return Err(r.error_at(at + 17, "last detected entry was never inserted"));
    }

    // Keyframes.
    let at = r.pos;
    let count = r.u32("keyframe count")?;
    r.check_room(count as u64, MIN_RECORD_LEN, "keyframe count")?;
    if count as usize != database.len() {
        return Err(r.error_at(
            at,
            format!("{count} keyframes but {} database entries", database.len()),
        ));
    }
    let mut store = KeyframeStore::default();
    let mut edges: Vec<(EntryId, EntryId, u32)> = Vec::new();
    let mut previous: Option<(u64, f64, EntryId)> = None;
    let mut max_track = 0u64;
    for _ in 0..count {
        let at = r.pos;
        let id = r.u64("keyframe id")?;
        let timestamp = r.f64("timestamp")?;
        let entry = r.u32("entry")?;
        let n = r.u32("feature count")?;
        if !timestamp.is_finite() {
            return Err(r.error_at(at + 8, format!("keyframe {id}: timestamp is not finite")));
        }
        if let Some((pid, pt, pe)) = previous {
            if id <= pid || entry <= pe || timestamp < pt {
                return Err(r.error_at(
                    at,
                    format!(
                        "keyframe {id}: id, entry or timestamp not above the previous keyframe's"
                    ),
                ));
            }
        }
        if last_id.is_none_or(|l| id > l) || last_timestamp.is_none_or(|t| timestamp > t) {
            return Err(r.error_at(
                at,
                format!("keyframe {id} is newer than the last insertion"),
            ));
        }
        if !database.contains(entry) {
            return Err(r.error_at(at + 16, format!("keyframe {id}: no database entry {entry}")));
        }
        r.check_room(n as u64, FEATURE_LEN, "feature count")?;
        let mut points = Vec::with_capacity(n as usize);
        let mut angles = Vec::with_capacity(n as usize);
        for _ in 0..n {
            let fat = r.pos;
            let (x, y, a) = (r.f32("x")?, r.f32("y")?, r.f32("angle")?);
            if !(x.is_finite() && y.is_finite() && a.is_finite()) {
                return Err(r.error_at(fat, format!("keyframe {id}: non-finite keypoint")));
            }
            points.push([x, y]);
            angles.push(a);
        }
        let raw = r.take(32 * n as usize, "descriptors")?;
        let descriptors: Vec<Descriptor> = raw
            .chunks_exact(32)
            .map(|c| Descriptor(c.try_into().unwrap()))
            .collect();
        match database.feature_vector(entry) {
            Some(fv) => {
                if let Some(bad) = fv.entries().iter().flat_map(|(_, l)| l).find(|&&i| i >= n) {
                    return Err(r.error_at(
                        at,
                        format!("keyframe {id}: direct index names feature {bad} of {n}"),
                    ));
                }
            }
            None => {
                return Err(r.error_at(
                    at,
                    format!("keyframe {id}: database entry has no direct index"),
                ));
            }
        }
        let tat = r.pos;
        let t = r.u32("track count")?;
        let tracked = matches!(params.strategy, Strategy::Covisibility(_));
        if t != if tracked { n } else { 0 } {
            return Err(r.error_at(
                tat,
                format!(
                    "keyframe {id}: {t} tracks for {n} features ({} expected with this strategy)",
                    if tracked { n } else { 0 }
                ),
            ));
        }
        let mut tracks = Vec::with_capacity(t as usize);
        for _ in 0..t {
            tracks.push(r.u32("track")?);
        }
        let mut sorted = tracks.clone();
        sorted.sort_unstable();
        if sorted.windows(2).any(|w| w[0] == w[1]) {
            return Err(r.error_at(tat, format!("keyframe {id}: a track is repeated")));
        }
        max_track = max_track.max(sorted.last().map(|&m| m as u64 + 1).unwrap_or(0));
        let eat = r.pos;
        let m = r.u32("edge count")?;
        r.check_room(m as u64, 8, "edge count")?;
        let mut last_neighbour: Option<EntryId> = None;
        for _ in 0..m {
            let e = r.u32("neighbour")?;
            let weight = r.u32("weight")?;
            if e >= entry || last_neighbour.is_some_and(|l| e <= l) || store.by_entry(e).is_none() {
                return Err(r.error_at(
                    eat,
                    format!("keyframe {id}: edge to entry {e} is not to an earlier keyframe, in increasing order"),
                ));
            }
            last_neighbour = Some(e);
            edges.push((entry, e, weight));
        }
        store.push(StoredKeyframe {
            id,
            timestamp,
            entry,
            points,
            angles,
            descriptors,
            neighbours: Vec::new(),
            tracks,
        });
        previous = Some((id, timestamp, entry));
    }
    for (a, b, weight) in edges {
        store.connect(a, b, weight);
    }

    // Strategy state.
    let at = r.pos;
    let kind = r.u8("strategy")?;
    let strategy = match (kind, &params.strategy) {
        (0, Strategy::Islands(_)) => {
            let wat = r.pos;
            let window = match r.u8("window flag")? {
                0 => None,
                1 => {
                    let entries = r.u32("window entries")?;
                    let last_query = r.u32("last query")?;
                    let first = r.u32("island first")?;
                    let last = r.u32("island last")?;
                    let score = r.f64("island score")?;
                    let best_entry = r.u32("island best entry")?;
                    let best_score = r.f64("island best score")?;
                    // The window's last query was a detection: at or before the last one.
                    let consistent = first <= best_entry
                        && best_entry <= last
                        && last < last_query
                        && last_detected.is_some_and(|d| last_query <= d)
                        && entries >= 1
                        && entries <= database.next_id()
                        && score.is_finite()
                        && best_score.is_finite();
                    if !consistent {
                        return Err(r.error_at(wat, "inconsistent temporal window"));
                    }
                    Some(TemporalWindow {
                        last_island: Island {
                            first,
                            last,
                            score,
                            best_entry,
                            best_score,
                        },
                        last_query,
                        entries,
                    })
                }
                f => return Err(r.error_at(wat, format!("window flag {f} is not 0 or 1"))),
            };
            StrategyState::Islands(IslandState { window })
        }
        (1, Strategy::Covisibility(_)) => {
            let last_loop = r.u32("last loop")?;
            if last_loop >= database.next_id().max(1) {
                return Err(r.error_at(at + 1, "last loop entry was never inserted"));
            }
            let next_track = r.u32("next track")?;
            if (next_track as u64) < max_track || next_track == u32::MAX {
                return Err(r.error_at(
                    at + 5,
                    format!("next track id {next_track} is not above every track in use"),
                ));
            }
            let g = r.u32("group count")?;
            r.check_room(g as u64, 8, "group count")?;
            let mut groups = Vec::with_capacity(g as usize);
            for _ in 0..g {
                let gat = r.pos;
                let count = r.u32("group counter")?;
                // A group gains one per detection: never more than the entries inserted.
                if count > database.next_id() {
                    return Err(r.error_at(
                        gat,
                        format!("group counter {count} exceeds the entries ever inserted"),
                    ));
                }
                let s = r.u32("group size")?;
                r.check_room(s as u64, 4, "group size")?;
                let mut members = Vec::with_capacity(s as usize);
                for _ in 0..s {
                    let e = r.u32("group member")?;
                    if members.last().is_some_and(|&l| e <= l) || store.by_entry(e).is_none() {
                        return Err(r.error_at(
                            gat,
                            format!(
                                "group member {e} is not a present keyframe in increasing order"
                            ),
                        ));
                    }
                    members.push(e);
                }
                if members.is_empty() {
                    return Err(r.error_at(gat, "empty consistency group"));
                }
                groups.push(ConsistentGroup { members, count });
            }
            let tracks = Tracks::rebuild(
                next_track,
                store.iter().map(|k| (k.entry, k.tracks.as_slice())),
            );
            StrategyState::Covisibility(CovisibilityState {
                last_loop,
                groups,
                tracks,
            })
        }
        (k, _) => {
            return Err(r.error_at(
                at,
                format!("strategy code {k} does not match the parameters' strategy"),
            ))
        }
    };
    if r.pos != r.bytes.len() {
        return Err(r.error_at(
            r.pos,
            format!("{} bytes after the strategy state", r.bytes.len() - r.pos),
        ));
    }
    Ok(LoopDetector {
        vocabulary,
        params,
        database,
        store,
        strategy,
        last_id,
        last_timestamp,
        last_detected,
    })
}
