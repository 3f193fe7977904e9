//! The images a study keeps of each row, for the report's sheets ([`sheets`](super::sheets)).
//!
//! For every row, [`RETRIEVAL_EXAMPLES`] queries evenly spread over the query sequence
//! ([`spread_indices`]): the query as the row's query-side preprocessor gave it, its top-1
//! database frame and the nearest database frame (the true place), both as the row's
//! database-side preprocessor gave them, and whether the top-1 is within the study's main
//! radius. For translator rows also [`TRANSLATION_EXAMPLES`] triples as in the paper's Fig. 5:
//! the night query (min-max of what the model saw), its translation, and the day frame of the
//! same place (min-max of the nearest database frame, cut to the same rows).
//!
//! They are kept in memory on the [`RowResult`](super::RowResult) (never serialised) and
//! drawn by [`write_outputs`](super::write_outputs).

use crate::frame::GrayImage;

/// Retrieval examples per row.
pub const RETRIEVAL_EXAMPLES: usize = 12;

/// Translation examples per translator row.
pub const TRANSLATION_EXAMPLES: usize = 6;

/// One query of a retrieval sheet.
#[derive(Clone, Debug, PartialEq)]
pub struct RetrievalExample {
    /// The query's index in the study.
    pub query: usize,
    /// The query image (the row's query-side preprocessing).
    pub query_image: GrayImage,
    /// The top-1 database frame: its index, its distance from the query (m) and its image;
    /// `None` when the query retrieved nothing.
    pub top1: Option<(usize, f64, GrayImage)>,
    /// The nearest database frame (the true place): its index, distance (m) and image.
    pub nearest: (usize, f64, GrayImage),
    /// Whether the top-1 is a positive at the study's main radius.
    pub correct: bool,
}

/// One triple of a translation sheet.
#[derive(Clone, Debug, PartialEq)]
pub struct TranslationExample {
    /// The query's index in the study.
    pub query: usize,
    /// The night frame, min-max (the rows the model saw).
    pub night: GrayImage,
    /// Its translation.
    pub translated: GrayImage,
    /// The day frame at the same place (nearest database frame), min-max, same rows.
    pub day: GrayImage,
    /// The day frame's distance from the query, m.
    pub day_distance_m: f64,
}

/// The pictures of one row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RowPictures {
    /// The main radius the examples are judged at, m.
    pub radius_m: f64,
    /// The retrieval examples, in query order.
    pub retrievals: Vec<RetrievalExample>,
    /// The translation examples (translator rows only; empty otherwise).
    pub translations: Vec<TranslationExample>,
}

/// `n` indices evenly spread over `0..len`, first and last included (all of them when
/// `len ≤ n`): `⌊i·(len − 1)/(n − 1) + 0.5⌋` for `i` in `0..n`.
pub fn spread_indices(len: usize, n: usize) -> Vec<usize> {
    if len <= n {
        return (0..len).collect();
    }
    if n == 1 {
        return vec![0];
    }
    (0..n)
        .map(|i| ((i * (len - 1)) as f64 / (n - 1) as f64 + 0.5).floor() as usize)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_covers_first_and_last_evenly() {
        assert_eq!(spread_indices(5, 12), vec![0, 1, 2, 3, 4]);
        assert_eq!(spread_indices(0, 12), Vec::<usize>::new());
        assert_eq!(spread_indices(100, 1), vec![0]);
        let s = spread_indices(448, 12);
        assert_eq!(s.len(), 12);
        assert_eq!((s[0], s[11]), (0, 447));
        assert!(s.windows(2).all(|w| (40..=41).contains(&(w[1] - w[0]))));
    }
}
