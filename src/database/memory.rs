//! What a database holds in memory, part by part: [`Database::memory_usage`].

use super::Database;

/// Heap bytes held by a [`Database`], by part (buffer capacities, so spare room left by
/// appends counts; [`Database::shrink_to_fit`] releases it). Allocator overhead and the
/// manifest (pipeline spec and labels) are not counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MemoryUsage {
    /// The inverted index: each word's posting list (4 bytes per sparse posting, 8 per
    /// 65,536-slot block a list reaches, 4 per slot of a dense list) and the word map.
    pub inverted_index: usize,
    /// The entries' bag-of-words vectors, kept in f64 for the exact re-scoring (16 bytes per
    /// word), with each entry's id, magnitudes and slot.
    pub entries: usize,
    /// The entries' feature vectors (the direct index); 0 without one.
    pub direct_index: usize,
}

impl MemoryUsage {
    /// The sum of the parts.
    pub fn total(&self) -> usize {
        self.inverted_index + self.entries + self.direct_index
    }
}

impl Database {
    /// Heap bytes held by each part of the database (see [`MemoryUsage`]). O(entries + words).
    pub fn memory_usage(&self) -> MemoryUsage {
        let mut entries = self.entries.capacity() * std::mem::size_of::<Option<super::Entry>>()
            + self.slot_ids.capacity() * std::mem::size_of::<super::EntryId>()
            + self.stats.capacity() * std::mem::size_of::<super::EntryStats>();
        let mut direct_index = 0;
        for e in self.entries.iter().flatten() {
            entries += e.bow.heap_bytes();
            direct_index += e.features.as_ref().map_or(0, |f| f.heap_bytes());
        }
        MemoryUsage {
            inverted_index: self.index.heap_bytes(),
            entries,
            direct_index,
        }
    }

    /// Releases the spare capacity of the posting lists and the entry tables, left by
    /// appends (a loaded database has none: its lists are allocated to their exact sizes).
    /// O(words + entries).
    pub fn shrink_to_fit(&mut self) {
        self.index.shrink_to_fit();
        self.entries.shrink_to_fit();
        self.slot_ids.shrink_to_fit();
        self.stats.shrink_to_fit();
    }
}
