//! The vocabulary shipped with [thermal-vpr](https://docs.rs/thermal-vpr), for users of the
//! crates.io package (which leaves data out to stay small): `thermal-k10L5.tvv`, thermal-vpr's
//! native format, trained on real thermal ORB descriptors (k = 10, L = 5, TF-IDF, L1; how, on
//! what and its checksums: this crate's README). The bytes are compiled in, so no file needs
//! to be found at run time:
//!
//! ```text
//! let vocabulary = thermal_vpr::Vocabulary::from_bytes(thermal_vpr_vocab::THERMAL_K10L5)?;
//! ```
//!
//! The crate depends on nothing (thermal-vpr neither), so it builds in a second.

/// `thermal-k10L5.tvv` (4,077,712 bytes): 86,677 nodes, 76,320 words; fingerprint
/// `90aa57812f440bd5`.
pub static THERMAL_K10L5: &[u8] = include_bytes!("../thermal-k10L5.tvv");

#[cfg(test)]
mod tests {
    #[test]
    fn the_vocabulary_is_the_one_the_readme_describes() {
        // The size the README states; the file format's own checksum is checked on load.
        assert_eq!(super::THERMAL_K10L5.len(), 4_077_712);
    }
}
