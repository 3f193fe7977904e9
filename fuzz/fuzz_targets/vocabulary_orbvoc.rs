//! ORBvoc.txt importer on arbitrary bytes; whatever loads must transform without panicking
//! and survive native and text round trips.
#![no_main]

use libfuzzer_sys::fuzz_target;
use thermal_vpr::{Descriptor, Vocabulary};

fuzz_target!(|data: &[u8]| {
    if let Ok(voc) = Vocabulary::from_orbvoc_bytes(data) {
        let probes = [
            Descriptor([0; 32]),
            Descriptor([0xff; 32]),
            Descriptor([0x0f; 32]),
        ];
        let v = voc.transform(&probes);
        assert!(v
            .entries()
            .iter()
            .all(|&(w, _)| (w as usize) < voc.word_count()));
        let back = Vocabulary::from_bytes(&voc.to_bytes()).expect("own output loads");
        assert!(back == voc);
        let text = Vocabulary::from_orbvoc_str(&voc.to_orbvoc_string()).expect("own text loads");
        assert!(text == voc);
    }
});
