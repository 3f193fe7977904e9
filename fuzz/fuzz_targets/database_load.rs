//! Fuzzes the database loader (`Database::from_bytes`).
//!
//! Each input is tried as is (mostly stopped by the checksum) and again with its payload
//! length field and checksum made consistent, so that mutations reach the parser behind them.
//! A file that loads must re-encode to the same bytes and answer queries.
//!
//! Run from the crate root (the committed hostile files seed it; libFuzzer writes new inputs
//! to the first folder only):
//! `cargo +nightly fuzz run database_load fuzz/corpus/database_load tests/corpus/database -- -max_total_time=120`
#![no_main]

use libfuzzer_sys::fuzz_target;
use thermal_vpr::Database;

const HEADER_LEN: usize = 48;
const CHECKSUM_LEN: usize = 8;

fuzz_target!(|data: &[u8]| {
    check(data);
    if data.len() >= HEADER_LEN + CHECKSUM_LEN {
        let mut fixed = data.to_vec();
        let payload = (fixed.len() - HEADER_LEN - CHECKSUM_LEN) as u64;
        fixed[40..48].copy_from_slice(&payload.to_le_bytes());
        let n = fixed.len() - CHECKSUM_LEN;
        let sum = twox_hash::XxHash3_64::oneshot(&fixed[..n]);
        fixed[n..].copy_from_slice(&sum.to_le_bytes());
        check(&fixed);
    }
});

fn check(data: &[u8]) {
    let Ok(db) = Database::from_bytes(data, None) else {
        return;
    };
    let fingerprint = Database::fingerprint_of(data).expect("a loaded file has a valid header");
    assert_eq!(db.to_bytes(fingerprint), data, "the format is canonical");
    for id in db.ids().take(4) {
        let q = db.entry_bow(id).expect("listed entry").clone();
        let results = db
            .query(&q, 3, None)
            .expect("a stored vector is a valid query");
        assert!(results.len() <= 3);
    }
}
