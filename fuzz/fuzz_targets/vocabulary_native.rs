//! Native vocabulary loader on arbitrary bytes. Besides the raw input (which the checksum
//! almost always rejects), the input is also tried with its length field and checksum
//! repaired, so the header and structure validation behind the checksum get fuzzed too.
//! Whatever loads must transform without panicking and survive a round trip.
#![no_main]

use libfuzzer_sys::fuzz_target;
use thermal_vpr::{Descriptor, Vocabulary};

fn exercise(voc: &Vocabulary) {
    let probes = [
        Descriptor([0; 32]),
        Descriptor([0xff; 32]),
        Descriptor([0x5a; 32]),
    ];
    let v = voc.transform(&probes);
    assert!(v
        .entries()
        .iter()
        .all(|&(w, _)| (w as usize) < voc.word_count()));
    let _ = voc.transform_with_direct_index(&probes, 1);
    let bytes = voc.to_bytes();
    let back = Vocabulary::from_bytes(&bytes).expect("own output loads");
    assert!(back == *voc);
    let text = voc.to_orbvoc_string();
    if voc.k() <= 20 && voc.depth() <= 10 {
        let t = Vocabulary::from_orbvoc_str(&text).expect("own ORBvoc output loads");
        assert!(t == *voc);
    }
}

fuzz_target!(|data: &[u8]| {
    if let Ok(voc) = Vocabulary::from_bytes(data) {
        exercise(&voc);
    }
    if data.len() >= 72 {
        let mut fixed = data.to_vec();
        let len = fixed.len() as u64;
        fixed[32..40].copy_from_slice(&len.to_le_bytes());
        let body = fixed.len() - 8;
        let sum = twox_hash::XxHash3_64::oneshot(&fixed[..body]);
        fixed[body..].copy_from_slice(&sum.to_le_bytes());
        if let Ok(voc) = Vocabulary::from_bytes(&fixed) {
            exercise(&voc);
        }
    }
});
