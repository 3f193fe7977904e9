//! The any-format loader (content detection, gzip/tar unwrapping, the ORB-SLAM3, DBoW2 YAML,
//! DBoW3 and fbow importers) on arbitrary bytes, detected and forced to each format;
//! whatever loads must transform without panicking and survive a native round trip.
#![no_main]

use libfuzzer_sys::fuzz_target;
use thermal_vpr::{Descriptor, Vocabulary, VocabularyFormat};

fuzz_target!(|data: &[u8]| {
    let forced = VocabularyFormat::ALL.map(|f| Vocabulary::from_bytes_as(data, Some(f)));
    for voc in std::iter::once(Vocabulary::from_bytes_any(data))
        .chain(forced)
        .flatten()
    {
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
        let bin = Vocabulary::from_bytes_any(&voc.to_orbslam3_bin_bytes()).expect("own .bin loads");
        assert_eq!(bin.word_nodes(), voc.word_nodes());
    }
});
