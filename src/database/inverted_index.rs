//! The inverted index (DBoW2's inverted file): for each word, the database entries that
//! contain it with the word's posting value in each.
//!
//! Entries are addressed by *slot*, a dense internal index (0, 1, 2, … in increasing entry
//! id), so that a query accumulates scores in an array sized by the number of slots, never by
//! the largest entry id. Queries are bound by memory traffic, so a posting is one 4-byte
//! [`Posting`]: a `u16` slot offset within a block of 65,536 slots (one `(block, start)`
//! marker per further block the list reaches) and the posting value rounded to bfloat16 (the
//! upper half of an f32: 8 exponent bits, 7 stored mantissa bits, relative rounding error
//! ≤ 2⁻⁸). A word present in at least 70 % of the slots up to its last posting (and in
//! ≥ 1024 entries) is stored densely instead: one f32 per slot, 0 where absent (the dense
//! loop needs no index and vectorises); it turns sparse again below 50 %. The stored values
//! only rank candidates; exact scores come from the entries' f64 vectors (see
//! [`query`](super::query), which bounds the rounding).
//!
//! Lists are sorted by slot; since entries are appended with increasing ids, a prefix of a
//! list holds exactly the entries below a given id. Removal does not touch the lists: removed
//! slots stay in them until [`InvertedIndex::remap`] compacts everything at once.
//!
//! Words are looked up in a hash map rather than a table indexed by word id, so memory is
//! proportional to the postings actually stored, never to the vocabulary size (a hostile
//! database file cannot make the loader allocate for 2³² words).

use rustc_hash::FxHashMap;

use crate::bow::WordId;

/// Dense internal index of an entry; see the module docs.
pub(crate) type Slot = u32;

/// Marks a removed slot in a remapping table.
pub(crate) const DEAD_SLOT: Slot = Slot::MAX;

/// Slots per block (the range of a `u16` offset).
pub(crate) const BLOCK: usize = 1 << 16;

/// One sparse posting: the slot's offset within its block in the low 16 bits, the value's
/// bfloat16 bits in the high 16 (so the value is the posting with its low half cleared,
/// read as an f32).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(transparent)]
pub(crate) struct Posting(u32);

impl Posting {
    /// Packs `offset` with `value` rounded to bfloat16 (to nearest, ties to even); `value`
    /// must be non-zero and finite (KL's values may be negative). A value whose magnitude
    /// rounds to 0 is stored as bfloat16's least subnormal of its sign, ±2⁻¹³³, so that no
    /// stored value is 0 (dense lists mark absence with 0).
    #[inline]
    fn new(offset: u16, value: f32) -> Self {
        debug_assert!(value != 0.0 && value.is_finite());
        let bits = value.to_bits();
        let magnitude = bits & 0x7FFF_FFFF;
        let rounded = (magnitude + 0x7FFF + ((magnitude >> 16) & 1)) >> 16;
        let high = ((bits >> 16) & 0x8000) | rounded.max(1);
        Posting((high << 16) | offset as u32)
    }

    /// The slot offset within the block.
    #[inline(always)]
    pub fn offset(self) -> usize {
        (self.0 & 0xFFFF) as usize
    }

    /// The stored (bfloat16-rounded) value.
    #[inline(always)]
    pub fn value(self) -> f32 {
        f32::from_bits(self.0 & 0xFFFF_0000)
    }
}

/// The postings of one word, sorted by strictly increasing slot.
#[derive(Clone, Debug, Default)]
pub(crate) struct PostingList {
    /// Block of the first run of postings (the run ends where `more` starts the next one).
    first_block: u32,
    /// `(block, start)` of each further run: postings `start..` (up to the next run) have
    /// slots `block·65536 + offset`. Empty while the list stays within one block, as it does
    /// for every database of at most 65,536 slots.
    more: Vec<(u32, u32)>,
    /// The sparse postings.
    postings: Vec<Posting>,
    /// Dense form, used instead of the three fields above for words in most entries: the
    /// value of every slot below its length, 0 where the word is absent (stored values are
    /// never 0, see [`posting_value`](super::query)).
    dense: Vec<f32>,
    /// Number of postings in the dense form.
    dense_count: usize,
    /// Whether any stored value is negative (only KL's ln d − ln ε can be, for d < ε).
    negative: bool,
}

/// A list turns dense once it holds at least this many postings…
const DENSE_MIN: usize = 1024;
/// …covering at least this fraction (in tenths) of the slots up to its last posting; a dense
/// list whose coverage falls below half turns sparse again.
const DENSE_TENTHS: usize = 7;

impl PostingList {
    /// Number of postings.
    pub fn len(&self) -> usize {
        if self.dense.is_empty() {
            self.postings.len()
        } else {
            self.dense_count
        }
    }

    /// Whether any stored value is negative.
    #[inline]
    pub fn has_negative(&self) -> bool {
        self.negative
    }

    /// The dense form (value per slot, 0 = absent), when the list uses it.
    #[inline]
    pub fn dense(&self) -> Option<&[f32]> {
        (!self.dense.is_empty()).then_some(&self.dense[..])
    }

    /// The `(slot, value)` postings in increasing slot.
    pub fn pairs(&self) -> Box<dyn Iterator<Item = (Slot, f32)> + '_> {
        if self.dense.is_empty() {
            Box::new(self.slots().zip(self.postings.iter().map(|p| p.value())))
        } else {
            Box::new(
                self.dense
                    .iter()
                    .enumerate()
                    .filter(|(_, &v)| v != 0.0)
                    .map(|(s, &v)| (s as Slot, v)),
            )
        }
    }

    fn last_block(&self) -> u32 {
        self.more.last().map_or(self.first_block, |&(b, _)| b)
    }

    fn push(&mut self, slot: Slot, value: f32) {
        self.negative |= value < 0.0;
        debug_assert!(value != 0.0);
        if !self.dense.is_empty() {
            let s = slot as usize;
            debug_assert!(s >= self.dense.len());
            self.dense.resize(s, 0.0);
            self.dense.push(value);
            self.dense_count += 1;
            if self.dense_count * 2 < self.dense.len() {
                self.make_sparse();
            }
            return;
        }
        self.push_sparse(slot, value);
        let n = self.postings.len();
        if n >= DENSE_MIN && n * 10 >= (slot as usize + 1) * DENSE_TENTHS {
            self.make_dense(slot as usize + 1);
        }
    }

    fn make_dense(&mut self, len: usize) {
        let mut dense = vec![0.0f32; len];
        for (slot, p) in self.slots().zip(&self.postings) {
            dense[slot as usize] = p.value();
        }
        *self = PostingList {
            dense_count: self.postings.len(),
            negative: self.negative,
            dense,
            ..Default::default()
        };
    }

    fn make_sparse(&mut self) {
        let mut sparse = PostingList::default();
        for (slot, v) in self.pairs() {
            sparse.push_sparse(slot, v);
        }
        *self = sparse;
    }

    fn push_sparse(&mut self, slot: Slot, value: f32) {
        // The last slot from the last run's block and the last offset: O(1), where walking
        // `slots()` would make building a database quadratic under debug assertions.
        debug_assert!(self
            .postings
            .last()
            .is_none_or(|p| ((self.last_block() << 16) | p.offset() as u32) < slot));
        self.negative |= value < 0.0;
        let block = slot >> 16;
        if self.postings.is_empty() {
            self.first_block = block;
        } else if block != self.last_block() {
            self.more.push((block, self.postings.len() as u32));
        }
        self.postings.push(Posting::new(slot as u16, value));
    }

    /// The runs: `(block, start, end)`.
    fn runs(&self) -> impl Iterator<Item = (u32, usize, usize)> + '_ {
        let starts = std::iter::once((self.first_block, 0))
            .chain(self.more.iter().map(|&(b, s)| (b, s as usize)));
        let ends = self
            .more
            .iter()
            .map(|&(_, s)| s as usize)
            .chain(std::iter::once(self.postings.len()));
        starts.zip(ends).map(|((b, s), e)| (b, s, e))
    }

    /// The slots, in order.
    pub fn slots(&self) -> impl Iterator<Item = Slot> + '_ {
        self.runs().flat_map(move |(block, start, end)| {
            self.postings[start..end]
                .iter()
                .map(move |&p| (block << 16) | p.offset() as u32)
        })
    }

    /// Calls `f(base slot, postings)` for each block's run of postings with slots from
    /// `from` (a multiple of [`BLOCK`]) up to `limit` (`None`: all of them).
    #[inline(always)]
    pub fn for_each_run(
        &self,
        from: usize,
        limit: Option<usize>,
        mut f: impl FnMut(usize, &[Posting]),
    ) {
        debug_assert_eq!(from % BLOCK, 0);
        if self.more.is_empty() && limit.is_none() {
            let base = (self.first_block as usize) << 16;
            if base >= from {
                f(base, &self.postings);
            }
            return;
        }
        let limit = limit.unwrap_or(usize::MAX);
        for (block, start, mut end) in self.runs() {
            let base = (block as usize) << 16;
            if base >= limit {
                break;
            }
            if base < from {
                continue;
            }
            if base + BLOCK > limit {
                let cut = limit - base;
                end = start + self.postings[start..end].partition_point(|p| p.offset() < cut);
            }
            f(base, &self.postings[start..end]);
        }
    }

    /// Asks the processor to start loading the list: every cache line of its postings (of
    /// its dense form), up to [`PREFETCH_LINES`] lines. A query walks ~1000 lists of a few
    /// hundred postings each, so the loads of a list that is not requested ahead stall on
    /// memory; requested four lists ahead, they arrive while the current one is summed.
    #[inline(always)]
    pub fn prefetch(&self) {
        if self.dense.is_empty() {
            crate::prefetch::slice(&self.postings, PREFETCH_LINES);
        } else {
            crate::prefetch::slice(&self.dense, PREFETCH_LINES);
        }
    }
}

/// The most cache lines [`PostingList::prefetch`] requests (4 KiB, 1024 postings).
const PREFETCH_LINES: usize = 64;

/// Word → postings.
///
/// The lists live in one vector, found through a map from word to list index: the map's
/// table (8 bytes and a control byte per word: ~0.5 MiB for 60,000 words) stays in cache, so
/// looking up the ~1000 lists of a query or an added entry costs a cache hit each, not a miss
/// into a table of 100-byte lists.
#[derive(Clone, Debug, Default)]
pub(crate) struct InvertedIndex {
    /// Word → index into `lists`.
    words: FxHashMap<WordId, u32>,
    lists: Vec<PostingList>,
    postings: usize,
}

impl InvertedIndex {
    /// The postings of `word`, if any entry (live or removed but not yet compacted) has it.
    #[inline]
    pub fn get(&self, word: WordId) -> Option<&PostingList> {
        self.words.get(&word).map(|&i| &self.lists[i as usize])
    }

    /// Number of lists in dense form.
    #[cfg(test)]
    pub fn lists_dense(&self) -> usize {
        self.lists.iter().filter(|l| l.dense().is_some()).count()
    }

    /// Total number of postings, removed slots included.
    pub fn postings(&self) -> usize {
        self.postings
    }

    /// Heap bytes held: the lists' buffers (capacities), the list headers and the word map's
    /// table (one control byte and one `(word, index)` pair per bucket, taken as its
    /// capacity).
    pub fn heap_bytes(&self) -> usize {
        self.words.capacity() * (std::mem::size_of::<(WordId, u32)>() + 1)
            + self.lists.capacity() * std::mem::size_of::<PostingList>()
            + self
                .lists
                .iter()
                .map(|l| {
                    l.postings.capacity() * std::mem::size_of::<Posting>()
                        + l.more.capacity() * std::mem::size_of::<(u32, u32)>()
                        + l.dense.capacity() * std::mem::size_of::<f32>()
                })
                .sum::<usize>()
    }

    /// Releases the spare capacity of every list (left by appends).
    pub fn shrink_to_fit(&mut self) {
        for l in &mut self.lists {
            l.postings.shrink_to_fit();
            l.more.shrink_to_fit();
            l.dense.shrink_to_fit();
        }
        self.lists.shrink_to_fit();
        self.words.shrink_to_fit();
    }

    /// The index of `word`'s list, created empty if it has none.
    #[inline]
    fn list_index(&mut self, word: WordId) -> usize {
        let lists = &mut self.lists;
        *self.words.entry(word).or_insert_with(|| {
            lists.push(PostingList::default());
            (lists.len() - 1) as u32
        }) as usize
    }

    /// Appends the postings of one entry: `(word, value)` for each of its words, all at
    /// `slot`, which must be greater than every slot already in the lists (entries are added
    /// in increasing slot order).
    pub fn push_entry(&mut self, words: &[(WordId, f32)], slot: Slot) {
        let indices: Vec<u32> = words
            .iter()
            .map(|&(word, _)| self.list_index(word) as u32)
            .collect();
        for (k, (&i, &(_, value))) in indices.iter().zip(words).enumerate() {
            // The lists are scattered in memory: request the end of the list eight words
            // ahead, where its posting will go, so that the pushes do not wait on it.
            if let Some(&ahead) = indices.get(k + 8) {
                self.lists[ahead as usize].prefetch_tail();
            }
            self.lists[i as usize].push(slot, value);
        }
        self.postings += words.len();
    }

    /// Appends the postings of consecutive entries: `entries[k]`'s `(word, value)` pairs at
    /// slot `first_slot + k`, each value stored as `value(v)`, with `first_slot` greater
    /// than every slot already in the lists. The lists end as [`push_entry`](Self::push_entry)
    /// of each entry in turn leaves them, posting for posting (each list receives the same
    /// pushes in the same order), but they are filled word by word: whole entries are taken
    /// in batches of about [`EXTEND_BATCH`] postings, each batch is sorted by word with a
    /// stable radix sort (slots stay increasing within a word), and each word's run is
    /// pushed into its list at once. Entry by entry, every posting costs a hash lookup and
    /// a cache miss into a list somewhere in memory; word by word, one per word and batch.
    ///
    /// A list filled by one batch is sized exactly; one that grows across batches grows
    /// geometrically, and is shrunk to its size at the end.
    pub fn extend<'a>(
        &mut self,
        first_slot: Slot,
        entries: impl IntoIterator<Item = &'a [(WordId, f64)]>,
        value: impl Fn(f64) -> f32,
    ) {
        self.extend_in_batches(first_slot, entries, value, EXTEND_BATCH);
    }

    /// [`extend`](Self::extend) with batches of about `batch_postings` postings.
    fn extend_in_batches<'a>(
        &mut self,
        first_slot: Slot,
        entries: impl IntoIterator<Item = &'a [(WordId, f64)]>,
        value: impl Fn(f64) -> f32,
        batch_postings: usize,
    ) {
        let mut entries = entries.into_iter().peekable();
        let mut batch: Vec<SlotPosting> = Vec::new();
        let mut scratch: Vec<SlotPosting> = Vec::new();
        let mut slot = first_slot;
        let mut batches = 0usize;
        // With more than one batch: the lists that received postings, shrunk at the end.
        let mut touched: Vec<bool> = Vec::new();
        while entries.peek().is_some() {
            batch.clear();
            // Whole entries, at least one, while they fit.
            while let Some(words) =
                entries.next_if(|w| batch.is_empty() || batch.len() + w.len() <= batch_postings)
            {
                batch.extend(words.iter().map(|&(word, v)| SlotPosting {
                    word,
                    slot,
                    value: value(v),
                }));
                slot += 1;
            }
            sort_by_word(&mut batch, &mut scratch);
            let exact = batches == 0 && entries.peek().is_none();
            // Room for the batch's new words up front: the list table and the word map grow
            // once, not by doubling (rehashing and moving the lists each time).
            let new_words = batch
                .chunk_by(|a, b| a.word == b.word)
                .filter(|run| !self.words.contains_key(&run[0].word))
                .count();
            self.lists.reserve(new_words);
            self.words.reserve(new_words);
            for run in batch.chunk_by(|a, b| a.word == b.word) {
                let i = self.list_index(run[0].word);
                let list = &mut self.lists[i];
                if list.dense.is_empty() {
                    if exact {
                        list.postings.reserve_exact(run.len());
                    } else {
                        list.postings.reserve(run.len());
                        if touched.len() <= i {
                            touched.resize(i + 1, false);
                        }
                        touched[i] = true;
                    }
                }
                for p in run {
                    list.push(p.slot, p.value);
                }
            }
            self.postings += batch.len();
            batches += 1;
        }
        for (list, _) in self.lists.iter_mut().zip(touched).filter(|(_, t)| *t) {
            list.postings.shrink_to_fit();
        }
    }

    /// Appends a posting; `slot` must be greater than every slot already in the list (the
    /// caller adds entries in increasing slot order).
    #[cfg(test)]
    pub fn push(&mut self, word: WordId, slot: Slot, value: f32) {
        let i = self.list_index(word);
        self.lists[i].push(slot, value);
        self.postings += 1;
    }

    /// Renumbers every posting's slot through `map` (old slot → new slot, or [`DEAD_SLOT`] to
    /// drop it) and frees the lists that become empty. `map` must be increasing on the slots
    /// it keeps, so the lists stay sorted. O(postings).
    pub fn remap(&mut self, map: &[Slot]) {
        let mut postings = 0;
        // New index of each old list (u32::MAX: freed).
        let mut renumber = Vec::with_capacity(self.lists.len());
        let mut kept = 0u32;
        for list in &mut self.lists {
            list.remap(map);
            postings += list.len();
            if list.len() > 0 {
                renumber.push(kept);
                kept += 1;
            } else {
                renumber.push(u32::MAX);
            }
        }
        self.lists.retain(|l| l.len() > 0);
        self.words.retain(|_, i| {
            *i = renumber[*i as usize];
            *i != u32::MAX
        });
        self.postings = postings;
    }
}

/// Postings sorted per batch by [`InvertedIndex::extend`]: about 1 M, so that the batch and
/// the radix sort's second buffer (12 bytes a posting each) stay within the last-level cache.
const EXTEND_BATCH: usize = 1 << 20;

/// A posting of [`InvertedIndex::extend`]'s batch, with its word and whole slot.
#[derive(Clone, Copy, Debug, Default)]
struct SlotPosting {
    word: WordId,
    slot: Slot,
    value: f32,
}

/// Stable least-significant-digit radix sort of `items` by word id, in two 16-bit digits
/// (the high one skipped when every id is below 2¹⁶), with `scratch` as the second buffer.
fn sort_by_word(items: &mut Vec<SlotPosting>, scratch: &mut Vec<SlotPosting>) {
    let max = items.iter().map(|p| p.word).max().unwrap_or(0);
    let mut counts = vec![0usize; 1 << 16];
    for shift in [0u32, 16] {
        if shift > 0 && max >> shift == 0 {
            break;
        }
        let digit = |p: &SlotPosting| ((p.word >> shift) & 0xFFFF) as usize;
        counts.fill(0);
        for p in items.iter() {
            counts[digit(p)] += 1;
        }
        let mut start = 0;
        for c in &mut counts {
            let n = *c;
            *c = start;
            start += n;
        }
        scratch.clear();
        scratch.resize(items.len(), SlotPosting::default());
        for p in items.iter() {
            let at = &mut counts[digit(p)];
            scratch[*at] = *p;
            *at += 1;
        }
        std::mem::swap(items, scratch);
    }
}

impl PostingList {
    /// Asks the processor to start loading the place where the list's next posting goes (a
    /// hint; see [`crate::prefetch`]).
    #[inline]
    fn prefetch_tail(&self) {
        if self.dense.is_empty() {
            crate::prefetch::slice(&self.postings[self.postings.len().saturating_sub(1)..], 1);
        } else {
            crate::prefetch::slice(&self.dense[self.dense.len().saturating_sub(1)..], 1);
        }
    }
}

impl PostingList {
    /// [`InvertedIndex::remap`] for one list. A sparse list is rewritten in place (one
    /// posting at most is written per posting read, so the write position never passes the
    /// read position; value bits are copied, not re-rounded), keeping its capacity, so the
    /// next insertions do not reallocate (a compaction used to rebuild every list and shrink
    /// it: 250 ms for the bench's 10,000 keyframes, 45 ms now); a dense list is rebuilt
    /// through [`push`](Self::push), which also re-decides its form.
    fn remap(&mut self, map: &[Slot]) {
        if !self.dense.is_empty() {
            let mut kept = PostingList::default();
            for (slot, value) in self.pairs() {
                let new = map[slot as usize];
                if new != DEAD_SLOT {
                    kept.push(new, value);
                }
            }
            *self = kept;
            return;
        }
        // The old runs (one per block reached: a single one below 65,536 slots), then the
        // markers rebuilt for the new slots.
        let runs: Vec<(u32, usize, usize)> = self.runs().collect();
        self.more.clear();
        let mut write = 0;
        let mut last_block = None;
        let mut negative = false;
        for (block, start, end) in runs {
            let base = (block as usize) << 16;
            for read in start..end {
                let p = self.postings[read];
                let new = map[base + p.offset()];
                if new == DEAD_SLOT {
                    continue;
                }
                let new_block = new >> 16;
                if last_block != Some(new_block) {
                    if write == 0 {
                        self.first_block = new_block;
                    } else {
                        self.more.push((new_block, write as u32));
                    }
                    last_block = Some(new_block);
                }
                // The value bits are kept as they are (already rounded).
                negative |= p.value() < 0.0;
                self.postings[write] = Posting((p.0 & 0xFFFF_0000) | (new & 0xFFFF));
                write += 1;
            }
        }
        self.postings.truncate(write);
        self.negative = negative;
        if write == 0 {
            self.first_block = 0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn postings_round_values_to_bfloat16_and_keep_offsets() {
        let mut x = 1e-30f32;
        while x < 1e30 {
            for v in [x, -x] {
                let p = Posting::new(40_000, v);
                assert_eq!(p.offset(), 40_000);
                let err = ((p.value() - v) / v).abs();
                assert!(err <= 1.0 / 256.0, "{v}: {} ({err})", p.value());
                assert_eq!(p.value().signum(), v.signum());
            }
            x *= 1.37;
        }
        // Exactly representable values are kept; ties go to even.
        assert_eq!(Posting::new(1, 0.75).value(), 0.75);
        let tie = f32::from_bits(0x3F80_8000); // 1 + 2⁻⁸: halfway between 1 and 1 + 2⁻⁷
        assert_eq!(Posting::new(1, tie).value(), 1.0);
        let tie = f32::from_bits(0x3F81_8000); // halfway between 1 + 2⁻⁷ and 1 + 2⁻⁶
        assert_eq!(Posting::new(1, tie).value(), f32::from_bits(0x3F82_0000));
        // Nothing rounds to 0.
        let tiny = f32::from_bits(1);
        assert_eq!(Posting::new(7, tiny).value(), f32::from_bits(1 << 16));
        assert_eq!(Posting::new(7, -tiny).value(), -f32::from_bits(1 << 16));
    }

    #[test]
    fn popular_words_turn_dense_and_back() {
        let mut list = PostingList::default();
        // Every other slot up to 4000: 50 % coverage, stays sparse.
        for s in (0..4000).step_by(2) {
            list.push(s, 1.0);
        }
        assert!(list.dense().is_none());
        // Every slot from 4000 to 8000: coverage passes 70 % at some point.
        for s in 4000..8000 {
            list.push(s, 2.0);
        }
        let dense = list.dense().expect("dense");
        assert_eq!(dense.len(), 8000);
        assert_eq!(list.len(), 6000);
        assert_eq!(dense[1], 0.0);
        assert_eq!(dense[5000], 2.0);
        // A far slot drops the coverage below half: sparse again, postings kept.
        list.push(20_000, 3.0);
        assert!(list.dense().is_none());
        assert_eq!(list.len(), 6001);
        let pairs: Vec<_> = list.pairs().collect();
        assert_eq!(pairs[0], (0, 1.0));
        assert_eq!(pairs[2000], (4000, 2.0));
        assert_eq!(*pairs.last().unwrap(), (20_000, 3.0));
    }

    #[test]
    fn push_and_remap_keep_lists_sorted() {
        let mut ix = InvertedIndex::default();
        for slot in 0..5 {
            ix.push(7, slot, slot as f32 + 1.0);
        }
        ix.push(9, 3, 30.0);
        assert_eq!(ix.postings(), 6);
        // Drop slots 1 and 3; renumber 0→0, 2→1, 4→2.
        ix.remap(&[0, DEAD_SLOT, 1, DEAD_SLOT, 2]);
        let l = ix.get(7).unwrap();
        assert_eq!(
            l.pairs().collect::<Vec<_>>(),
            [(0, 1.0), (1, 3.0), (2, 5.0)]
        );
        assert!(ix.get(9).is_none(), "emptied list must be freed");
        assert_eq!(ix.postings(), 3);
    }

    #[test]
    fn lists_span_blocks_and_cut_at_any_limit() {
        let mut list = PostingList::default();
        let slots = [0u32, 5, 65_535, 65_536, 70_000, 200_000, 200_001];
        for &s in &slots {
            list.push(s, s as f32 + 0.5);
        }
        assert_eq!(list.more.len(), 2);
        assert_eq!(list.slots().collect::<Vec<_>>(), slots);
        for limit in [
            0usize, 1, 6, 65_535, 65_536, 65_537, 70_001, 131_072, 200_001, 300_000,
        ] {
            let mut got = Vec::new();
            let limit = Some(limit).filter(|&l| l != 300_000);
            list.for_each_run(0, limit, |base, postings| {
                for p in postings {
                    got.push((base + p.offset(), p.value()));
                }
            });
            let want: Vec<_> = slots
                .iter()
                .filter(|&&s| limit.is_none_or(|l| (s as usize) < l))
                .map(|&s| (s as usize, Posting::new(0, s as f32 + 0.5).value()))
                .collect();
            assert_eq!(got, want, "limit {limit:?}");
        }
    }

    #[test]
    fn extend_builds_the_lists_entry_by_entry_pushes_build() {
        // Entries of random words over a small vocabulary (so that some lists turn dense,
        // and some turn sparse again) and a few ids above 2^16 (the radix sort's second
        // digit), added to an index that already holds entries, in one batch and in many:
        // every list must equal the one push_entry builds, posting for posting.
        let mut rng = crate::rng::SplitMix64::new(7);
        let mut next = || rng.next_u64();
        let value = |v: f64| if v > 0.9 { -(v as f32) } else { v as f32 };
        let entries: Vec<Vec<(WordId, f64)>> = (0..3000)
            .map(|k| {
                let mut words: Vec<WordId> = (0..(next() % 40) as usize)
                    .map(|_| match next() % 10 {
                        0 => 70_000 + (next() % 5) as WordId,
                        1..=3 => (next() % 4) as WordId,
                        _ => (next() % 3000) as WordId,
                    })
                    .collect();
                // Word 5000 is in every entry at first, then in few: dense, then sparse again.
                if k < 1200 || next() % 10 == 0 {
                    words.push(5000);
                }
                // Word 1 is in nine entries of ten: dense.
                if next() % 10 != 0 {
                    words.push(1);
                }
                words.sort_unstable();
                words.dedup();
                words
                    .into_iter()
                    .map(|w| (w, (next() % 1000) as f64 * 1e-3 + 1e-3))
                    .collect()
            })
            .collect();
        let (before, after) = entries.split_at(700);
        let mut want = InvertedIndex::default();
        for (slot, e) in (0..).zip(&entries) {
            let values: Vec<_> = e.iter().map(|&(w, v)| (w, value(v))).collect();
            want.push_entry(&values, slot);
        }
        for batch in [usize::MAX, 1, 37, 5000] {
            let mut got = InvertedIndex::default();
            got.extend_in_batches(0, before.iter().map(|e| &e[..]), value, batch);
            got.extend_in_batches(700, after.iter().map(|e| &e[..]), value, batch);
            assert_eq!(got.postings(), want.postings(), "batch {batch}");
            assert_eq!(got.lists.len(), want.lists.len());
            for (&word, &i) in &want.words {
                let (a, b) = (
                    &got.lists[got.words[&word] as usize],
                    &want.lists[i as usize],
                );
                assert_eq!(a.pairs().collect::<Vec<_>>(), b.pairs().collect::<Vec<_>>());
                assert_eq!(a.dense().is_some(), b.dense().is_some(), "word {word}");
                assert_eq!((a.len(), a.has_negative()), (b.len(), b.has_negative()));
                assert_eq!(a.more, b.more, "word {word}");
                // Exact sizes, but for the list that was dense (rebuilt by pushes).
                if word != 5000 {
                    assert_eq!(a.postings.capacity(), a.postings.len(), "word {word}");
                }
            }
            let w = &got.lists[got.words[&5000] as usize];
            assert!(
                w.dense().is_none() && w.len() > DENSE_MIN,
                "word 5000 dense, then not"
            );
            assert!(got.lists_dense() > 0);
        }
    }

    #[test]
    fn remap_across_blocks_equals_pushing_the_kept_postings_again() {
        // Lists spanning several blocks, in both forms, remapped by random increasing maps
        // (dropping a random share of the slots, some whole blocks): the result must be the
        // list built from scratch by pushing the kept postings with their new slots.
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let slots_total = 250_000usize;
        for case in 0..40 {
            let mut list = PostingList::default();
            let every = [1usize, 2, 3, 50, 400][case % 5];
            let mut slots = Vec::new();
            for slot in (0..slots_total).step_by(every) {
                if next() % 4 != 0 || every == 1 {
                    let v = (next() % 1000) as f32 * 1e-3 + 1e-3;
                    let v = if case % 7 == 3 && next() % 3 == 0 {
                        -v
                    } else {
                        v
                    };
                    list.push(slot as Slot, v);
                    slots.push(slot);
                }
            }
            let drop_per_mille = [0u64, 100, 500, 900, 1000][case % 5];
            let mut map = vec![DEAD_SLOT; slots_total];
            let mut new = 0;
            for (slot, m) in map.iter_mut().enumerate() {
                // Whole 65,536-slot blocks are dropped now and then.
                let block_dropped = case % 3 == 1 && (slot >> 16) == 1;
                if !block_dropped && next() % 1000 >= drop_per_mille {
                    *m = new;
                    new += 1 + (next() % 2) as Slot;
                }
            }
            let mut want = PostingList::default();
            for (slot, value) in list.pairs() {
                if map[slot as usize] != DEAD_SLOT {
                    want.push(map[slot as usize], value);
                }
            }
            let dense_before = list.dense().is_some();
            list.remap(&map);
            let got: Vec<_> = list.pairs().collect();
            let expected: Vec<_> = want.pairs().collect();
            assert_eq!(got, expected, "case {case} (dense before: {dense_before})");
            assert_eq!(list.len(), want.len());
            assert_eq!(list.has_negative(), want.has_negative(), "case {case}");
            for limit in [0usize, 1000, 65_536, 100_000, 200_000] {
                let mut a = Vec::new();
                list.for_each_run(0, Some(limit), |base, p| {
                    a.extend(p.iter().map(|p| base + p.offset()))
                });
                let b: Vec<_> = expected
                    .iter()
                    .map(|&(s, _)| s as usize)
                    .filter(|&s| s < limit)
                    .collect();
                if list.dense().is_none() {
                    assert_eq!(a, b, "case {case}, limit {limit}");
                }
            }
        }
    }
}
