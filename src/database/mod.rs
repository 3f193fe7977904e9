//! The keyframe database: an inverted index over bag-of-words vectors, queried for the
//! entries most similar to a vector under one of the six DBoW2 scorings.
//!
//! Semantics follow DBoW2's `TemplatedDatabase` (Gálvez-López & Tardós, T-RO 2012), with
//! these additions: entries can be [removed](Database::remove) (ids are never reused), many
//! threads can [query](Database::query) at once through `&self` (the type is `Send + Sync`;
//! wrap it in an `RwLock` to add or remove while others query), batches of queries run in
//! parallel ([`Database::query_batch`]), and the database is saved in a checksummed binary
//! format ([`Database::save`], [`Database::load`]; layout in [`io`]).
//!
//! Query scores equal [`ScoringType::score`] of the query and the entry's vector, except
//! where DBoW2's database deliberately differs, which we follow:
//! - only entries sharing at least one word with the query are returned (an entry with no
//!   common word scores the worst possible value anyway: 0, or for KL the sum over all query
//!   words of vᵢ(ln vᵢ − ln ε));
//! - χ² and Bhattacharyya return only entries sharing at least [`MIN_COMMON_WORDS`] (5)
//!   words with the query (DBoW2's `MIN_COMMON_WORDS`);
//! - `max_id` keeps entries with id **strictly below** it, as DBoW2's code does
//!   (`entry_id < max_id`); DBoW2's documentation says "id ≤ max_id";
//! - DBoW2's Dot query counts common words when the vocabulary uses BINARY weighting; we need
//!   no special case, since BINARY vectors hold 1 for every word and Dot does not normalise,
//!   so Σ qᵢdᵢ is that count.
//!
//! Every returned score is [`ScoringType::score`] of the query and the entry's vector, to the
//! last bit, and the entries returned are exactly those a brute-force scoring of every entry
//! would return: the index ranks candidates with compact f32 postings and a proven error
//! bound, and the candidates the bound cannot separate are re-scored exactly (see [`query`]).
//!
//! Results are sorted best first (highest score; lowest for KL), ties broken by lower entry
//! id, so a query is deterministic.

mod direct_index;
mod early_termination;
mod inverted_index;
pub mod io;
pub mod manifest;
mod memory;
pub mod query;

pub use direct_index::DirectIndex;
pub use manifest::Manifest;
pub use memory::MemoryUsage;
pub use query::{QueryResult, ThresholdedResults, MIN_COMMON_WORDS};

use crate::bow::{BowVector, FeatureVector};
use crate::error::{Error, Result};
use crate::pipeline::PipelineSpec;
use crate::scoring::ScoringType;
use crate::vocabulary::Vocabulary;
use inverted_index::{InvertedIndex, Slot, DEAD_SLOT};

/// Identifier of a database entry: 0, 1, 2, … in the order entries were added; never reused
/// after removal.
pub type EntryId = u32;

/// Largest word value the database accepts: the f32 copies of the values in the posting
/// lists must stay within f32's range (see [`query`]). BoW weights are far smaller.
pub const MAX_VALUE: f64 = 1e30;

/// One database entry: its bag-of-words vector and, with a direct index, its feature vector.
#[derive(Clone, Debug, PartialEq)]
struct Entry {
    bow: BowVector,
    features: Option<FeatureVector>,
}

/// Per-entry magnitudes used to bound the error of the stored posting values (see [`query`]).
#[derive(Clone, Copy, Debug, Default)]
struct EntryStats {
    /// Σ|dᵢ|.
    norm1: f64,
    /// max |ln dᵢ|.
    max_abs_ln: f64,
    /// Number of words.
    words: u32,
}

impl EntryStats {
    fn of(bow: &BowVector) -> Self {
        let mut s = EntryStats {
            words: bow.len() as u32,
            ..Default::default()
        };
        for &(_, d) in bow.entries() {
            s.norm1 += d.abs();
            s.max_abs_ln = s.max_abs_ln.max(d.ln().abs());
        }
        s
    }
}

/// Compaction runs once removed slots, or their postings, exceed 1/`COMPACT_FRACTION` of the
/// live ones: queries then never walk more than 25 % more postings than the live entries
/// hold, and removal stays amortised O(words of the entry) (a compaction costs
/// O(postings + entries) and follows at least live/4 removals: about five times the removed
/// entries' postings each).
const COMPACT_FRACTION: usize = 4;

/// A keyframe database; see the [module docs](self).
///
/// Internally entries live in *slots* (dense, increasing with the entry id); removed entries
/// leave an empty slot and stay in the posting lists until the next compaction, which runs
/// by itself once removed slots or their postings exceed a quarter of the live ones (so
/// queries walk at most 25 % dead postings and removal is amortised O(words of the entry))
/// or on demand ([`Database::compact`]).
#[derive(Clone, Debug)]
pub struct Database {
    scoring: ScoringType,
    word_count: u32,
    direct_index: DirectIndex,
    /// The id the next added entry gets.
    next_id: EntryId,
    /// Entry id of each slot, strictly increasing (removed slots keep theirs until compaction).
    slot_ids: Vec<EntryId>,
    /// Magnitudes of each slot's vector.
    stats: Vec<EntryStats>,
    /// The largest of each magnitude over every entry ever added (bounds of all of them; not
    /// lowered by removals).
    largest: EntryStats,
    /// The entry in each slot; `None` once removed.
    entries: Vec<Option<Entry>>,
    /// Number of live entries.
    live: usize,
    /// Postings of live entries, and of removed entries not yet compacted away.
    live_postings: usize,
    dead_postings: usize,
    index: InvertedIndex,
    /// The pipeline spec and entry labels, saved with the entries.
    manifest: Manifest,
}

impl Database {
    /// An empty database for vectors scored with `scoring` over a vocabulary of `word_count`
    /// words (word ids `0..word_count`), with or without a direct index.
    ///
    /// Fails with [`Error::InvalidParameter`] when `word_count` is 0.
    pub fn new(scoring: ScoringType, word_count: u32, direct_index: DirectIndex) -> Result<Self> {
        if word_count == 0 {
            return Err(Error::param("word_count", "must be at least 1"));
        }
        Ok(Self {
            scoring,
            word_count,
            direct_index,
            next_id: 0,
            slot_ids: Vec::new(),
            stats: Vec::new(),
            largest: EntryStats::default(),
            entries: Vec::new(),
            live: 0,
            live_postings: 0,
            dead_postings: 0,
            index: InvertedIndex::default(),
            manifest: Manifest::default(),
        })
    }

    /// An empty database for the vectors of `vocabulary` (its scoring and word count), with
    /// or without a direct index.
    ///
    /// Fails with [`Error::InvalidParameter`] for a vocabulary of more than 2³² − 1 words.
    pub fn for_vocabulary(vocabulary: &Vocabulary, direct_index: DirectIndex) -> Result<Self> {
        let words = u32::try_from(vocabulary.word_count())
            .map_err(|_| Error::param("vocabulary", "more than 2^32 - 1 words"))?;
        Self::new(vocabulary.scoring(), words, direct_index)
    }

    /// The manifest: pipeline spec and entry labels (see [`manifest`]).
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// How the database's frames became vectors, if recorded.
    pub fn pipeline(&self) -> Option<&PipelineSpec> {
        self.manifest.pipeline()
    }

    /// Records how the database's frames became vectors (saved in the manifest).
    ///
    /// Fails with [`Error::InvalidParameter`] for a spec that does not validate
    /// ([`PipelineSpec::validate`]).
    pub fn set_pipeline(&mut self, spec: Option<PipelineSpec>) -> Result<()> {
        if let Some(s) = &spec {
            s.validate()?;
        }
        self.manifest.pipeline = spec;
        Ok(())
    }

    /// Labels entry `id` (e.g. with the image it was made from), replacing any label it had.
    ///
    /// Fails with [`Error::InvalidParameter`] when there is no such entry.
    pub fn set_label(&mut self, id: EntryId, label: impl Into<String>) -> Result<()> {
        if !self.contains(id) {
            return Err(Error::param("id", format!("no entry {id} in the database")));
        }
        self.manifest.labels.insert(id, label.into());
        Ok(())
    }

    /// The label of entry `id`, if it has one.
    pub fn label(&self, id: EntryId) -> Option<&str> {
        self.manifest.label(id)
    }

    /// Adds an entry and returns its id (the previous id + 1, starting at 0).
    ///
    /// `bow` must be normalised as [`ScoringType::normalisation`] says (as the vocabulary's
    /// transform does; this is not checked). `features` is the entry's direct index, given
    /// only when the database has one ([`DirectIndex::Levels`]); it may be `None` there too.
    ///
    /// Fails with [`Error::InvalidParameter`] (and leaves the database unchanged) when a word
    /// id is ≥ [`word_count`](Self::word_count), word ids are not strictly increasing, a value
    /// is not in (0, [`MAX_VALUE`]] (NaN included), features are given to a database without direct index or
    /// break [`FeatureVector::check`], or all 2³² − 1 entry ids have been used. O(words of
    /// the entry + features).
    pub fn add(&mut self, bow: BowVector, features: Option<FeatureVector>) -> Result<EntryId> {
        self.check_bow(&bow, "bow")?;
        if let Some(f) = &features {
            if !self.direct_index.is_enabled() {
                return Err(Error::param(
                    "features",
                    "this database has no direct index (DirectIndex::None)",
                ));
            }
            f.check()
                .map_err(|reason| Error::param("features", reason))?;
        }
        if self.next_id == EntryId::MAX {
            return Err(Error::param("bow", "all 2^32 - 1 entry ids have been used"));
        }
        let id = self.next_id;
        self.push_entry(id, Entry { bow, features });
        self.next_id += 1;
        Ok(id)
    }

    /// Adds many entries at once, with consecutive ids from [`next_id`](Self::next_id);
    /// returns their range. Each entry is checked as [`add`](Self::add) checks it, all of
    /// them before any is added: on an error (which names the entry's position in
    /// `entries`) the database is unchanged.
    ///
    /// The same database as `add` in a loop, built faster and in less memory: every posting
    /// list grows once, to its exact size, where appends grow each list by doubling and leave
    /// both spare capacity and freed buffers behind (at 10⁶ entries of ~940 words, 1.9 KiB
    /// per entry of spare capacity, and the allocator's fragmentation on top). O(words of the
    /// entries + features).
    pub fn add_batch(
        &mut self,
        entries: Vec<(BowVector, Option<FeatureVector>)>,
    ) -> Result<std::ops::Range<EntryId>> {
        for (k, (bow, features)) in entries.iter().enumerate() {
            let at = |e: Error| match e {
                Error::InvalidParameter { name, reason } => Error::InvalidParameter {
                    name,
                    reason: format!("entry {k} of the batch: {reason}"),
                },
                other => other,
            };
            self.check_bow(bow, "bow").map_err(at)?;
            if let Some(f) = features {
                if !self.direct_index.is_enabled() {
                    return Err(at(Error::param(
                        "features",
                        "this database has no direct index (DirectIndex::None)",
                    )));
                }
                f.check()
                    .map_err(|reason| at(Error::param("features", reason)))?;
            }
        }
        let first = self.next_id;
        let room = (EntryId::MAX - first) as usize;
        if entries.len() > room {
            return Err(Error::param(
                "entries",
                format!(
                    "{} entries do not fit in the {room} entry ids left",
                    entries.len()
                ),
            ));
        }
        let records = entries
            .into_iter()
            .enumerate()
            .map(|(k, (bow, features))| (first + k as EntryId, Entry { bow, features }))
            .collect::<Vec<_>>();
        self.next_id = first + records.len() as EntryId;
        self.append(records);
        Ok(first..self.next_id)
    }

    /// Appends validated entries with increasing ids above every id present. Their postings
    /// go into the lists word by word ([`InvertedIndex::extend`]), not entry by entry (a hash
    /// lookup and a cache miss into a scattered list per posting): loading a database of 101
    /// entries, 94,000 postings over 47,800 words, in a fresh process took 20–31 ms entry by
    /// entry and takes 15–22 ms word by word (`Database::load`, 6 runs each, this machine).
    fn append(&mut self, records: Vec<(EntryId, Entry)>) {
        let scoring = self.scoring;
        self.index.extend(
            self.entries.len() as Slot,
            records.iter().map(|(_, e)| e.bow.entries()),
            |value| query::posting_value(scoring, value),
        );
        self.slot_ids.reserve_exact(records.len());
        self.stats.reserve_exact(records.len());
        self.entries.reserve_exact(records.len());
        for (id, entry) in records {
            self.push_record(id, entry);
        }
    }

    /// Appends an already validated entry with an id greater than every id present.
    fn push_entry(&mut self, id: EntryId, entry: Entry) {
        let slot = self.entries.len() as Slot;
        let scoring = self.scoring;
        let values: Vec<(crate::bow::WordId, f32)> = entry
            .bow
            .entries()
            .iter()
            .map(|&(word, value)| (word, query::posting_value(scoring, value)))
            .collect();
        self.index.push_entry(&values, slot);
        self.push_record(id, entry);
    }

    /// Everything of [`push_entry`](Self::push_entry) but the postings: the entry, its id,
    /// its statistics and the counts.
    fn push_record(&mut self, id: EntryId, entry: Entry) {
        self.live_postings += entry.bow.len();
        self.live += 1;
        self.slot_ids.push(id);
        let stats = EntryStats::of(&entry.bow);
        self.largest.norm1 = self.largest.norm1.max(stats.norm1);
        self.largest.max_abs_ln = self.largest.max_abs_ln.max(stats.max_abs_ln);
        self.largest.words = self.largest.words.max(stats.words);
        self.stats.push(stats);
        self.entries.push(Some(entry));
    }

    /// Removes entry `id`: later queries never return it and its id is not reused.
    ///
    /// Fails with [`Error::InvalidParameter`] when there is no such entry (never added, or
    /// already removed). Amortised O(1 + words of the entry): the postings are dropped by the
    /// next compaction (see [`Database::compact`]), which runs here once the removed entries
    /// and their postings, counted together, exceed a quarter of the live ones.
    pub fn remove(&mut self, id: EntryId) -> Result<()> {
        let slot = self
            .slot_of(id)
            .ok_or_else(|| Error::param("id", format!("no entry {id} in the database")))?;
        let entry = self.entries[slot]
            .take()
            .ok_or_else(|| Error::param("id", format!("no entry {id} in the database")))?;
        let n = entry.bow.len();
        self.manifest.labels.remove(&id);
        self.live -= 1;
        self.live_postings -= n;
        self.dead_postings += n;
        // Each entry weighs 1 + its words, so a compaction, O(slots + postings), follows at
        // least a quarter of that weight in removals (a million empty entries are not
        // compacted at every removal of one small entry).
        let dead_slots = self.entries.len() - self.live;
        if dead_slots + self.dead_postings > (self.live + self.live_postings) / COMPACT_FRACTION {
            self.compact();
        }
        Ok(())
    }

    /// Drops the postings and slots of removed entries now, renumbering the slots of the live
    /// ones (entry ids do not change). O(postings + entries). Runs by itself from
    /// [`remove`](Self::remove) when needed; call it to choose when that cost is paid.
    pub fn compact(&mut self) {
        if self.live == self.entries.len() {
            return;
        }
        let mut map = vec![DEAD_SLOT; self.entries.len()];
        let mut slot_ids = Vec::with_capacity(self.live);
        let mut stats = Vec::with_capacity(self.live);
        let mut entries = Vec::with_capacity(self.live);
        for (old, entry) in std::mem::take(&mut self.entries).into_iter().enumerate() {
            if let Some(entry) = entry {
                map[old] = entries.len() as Slot;
                slot_ids.push(self.slot_ids[old]);
                stats.push(self.stats[old]);
                entries.push(Some(entry));
            }
        }
        self.index.remap(&map);
        self.slot_ids = slot_ids;
        self.stats = stats;
        self.entries = entries;
        self.dead_postings = 0;
        debug_assert_eq!(self.index.postings(), self.live_postings);
    }

    /// The slot holding entry `id` (live or removed but not compacted away).
    fn slot_of(&self, id: EntryId) -> Option<usize> {
        self.slot_ids.binary_search(&id).ok()
    }

    fn entry(&self, id: EntryId) -> Option<&Entry> {
        self.slot_of(id).and_then(|s| self.entries[s].as_ref())
    }

    /// Checks that `bow` can be indexed or queried: strictly increasing word ids below
    /// `word_count`, values in (0, [`MAX_VALUE`]].
    fn check_bow(&self, bow: &BowVector, name: &'static str) -> Result<()> {
        let mut previous: Option<u32> = None;
        for &(word, value) in bow.entries() {
            if word >= self.word_count {
                return Err(Error::param(
                    name,
                    format!(
                        "word id {word} is not below the word count {}",
                        self.word_count
                    ),
                ));
            }
            if previous.is_some_and(|p| p >= word) {
                return Err(Error::param(
                    name,
                    format!("word ids not strictly increasing at word {word}"),
                ));
            }
            if !(value > 0.0 && value <= MAX_VALUE) {
                return Err(Error::param(
                    name,
                    format!(
                        "word {word} has value {value}; values must be positive and at most {MAX_VALUE:e}"
                    ),
                ));
            }
            previous = Some(word);
        }
        Ok(())
    }

    /// The bag-of-words vector of entry `id`, if present.
    pub fn entry_bow(&self, id: EntryId) -> Option<&BowVector> {
        self.entry(id).map(|e| &e.bow)
    }

    /// The feature vector (direct index) of entry `id`, if present and one was given.
    pub fn feature_vector(&self, id: EntryId) -> Option<&FeatureVector> {
        self.entry(id).and_then(|e| e.features.as_ref())
    }

    /// True when entry `id` is present (added and not removed).
    pub fn contains(&self, id: EntryId) -> bool {
        self.entry(id).is_some()
    }

    /// The ids of the present entries, increasing.
    pub fn ids(&self) -> impl Iterator<Item = EntryId> + '_ {
        self.slot_ids
            .iter()
            .zip(&self.entries)
            .filter_map(|(&id, e)| e.as_ref().map(|_| id))
    }

    /// Number of entries present.
    pub fn len(&self) -> usize {
        self.live
    }

    /// True when no entry is present.
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// Number of words of the vocabulary (word ids are below it).
    pub fn word_count(&self) -> u32 {
        self.word_count
    }

    /// The scoring used by queries.
    pub fn scoring(&self) -> ScoringType {
        self.scoring
    }

    /// The direct index setting.
    pub fn direct_index(&self) -> DirectIndex {
        self.direct_index
    }

    /// The id the next added entry will get.
    pub fn next_id(&self) -> EntryId {
        self.next_id
    }

    /// Number of postings of the present entries (Σ of their distinct words).
    pub fn postings(&self) -> usize {
        self.live_postings
    }
}

#[cfg(test)]
mod tests;
