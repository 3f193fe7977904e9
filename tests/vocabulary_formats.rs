//! Every vocabulary format thermal-vpr reads, written here from the format descriptions
//! (`src/vocabulary/io/*.rs` module docs; the peer libraries' writers): the same tree must be
//! read from each, plain, gzip-compressed and as a one-member tar.gz; every truncation of a
//! small file is an `Error::Format`, never a panic; errors name the user's path.

use std::io::Write;
use std::path::Path;

use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary, VocabularyFormat, WeightingType};
use thermal_vpr::{Descriptor, Error};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^ (z >> 31)
    }
}

/// k = 3, L = 2 trained on random descriptors.
fn trained() -> Vocabulary {
    let mut r = Rng(7);
    let images: Vec<Vec<Descriptor>> = (0..4)
        .map(|_| {
            (0..60)
                .map(|_| {
                    let mut d = [0u8; 32];
                    for b in d.iter_mut() {
                        *b = r.next() as u8;
                    }
                    Descriptor(d)
                })
                .collect()
        })
        .collect();
    let params = TrainParams {
        k: 3,
        depth: 2,
        ..TrainParams::default()
    };
    Vocabulary::train(&images, &params, &NoProgress).unwrap()
}

fn line(parent: u32, leaf: bool, byte: u8, weight: &str) -> String {
    let d: String = (0..32).map(|i| format!("{} ", byte ^ i)).collect();
    format!("{parent} {} {d} {weight}\n", leaf as u8)
}

/// A tree with words at depths 1, 2 and 3 (k = 3, L = 3), TF weighting, χ² scoring.
fn uneven() -> Vocabulary {
    let mut t = String::from("3 3  2 1\n");
    t += &line(0, false, 10, "0"); // 1
    t += &line(0, true, 20, "0.25"); // 2: word at depth 1
    t += &line(0, false, 30, "0"); // 3
    t += &line(1, true, 40, "1.5"); // 4
    t += &line(1, true, 50, "0.1"); // 5
    t += &line(3, false, 60, "0"); // 6
    t += &line(3, true, 70, "2.718281828459045"); // 7
    t += &line(6, true, 80, "0.3333333333333333"); // 8
    t += &line(6, true, 90, "7"); // 9
    Vocabulary::from_orbvoc_str(&t).unwrap()
}

fn parent_of(v: &Vocabulary) -> Vec<u32> {
    let mut p = vec![0u32; v.node_count()];
    for n in 0..v.node_count() as u32 {
        for c in v.children(n).unwrap() {
            p[c as usize] = n;
        }
    }
    p
}

fn is_leaf(v: &Vocabulary, n: u32) -> bool {
    v.children(n).unwrap().is_empty()
}

/// DBoW2's stack traversal: pop a node, write its children in order, push the internal ones.
fn stack_order(v: &Vocabulary) -> Vec<u32> {
    let mut out = Vec::new();
    let mut stack = vec![0u32];
    while let Some(p) = stack.pop() {
        for c in v.children(p).unwrap() {
            out.push(c);
            if !is_leaf(v, c) {
                stack.push(c);
            }
        }
    }
    out
}

fn weight_of(v: &Vocabulary, n: u32) -> f64 {
    v.word_of_node(n)
        .map(|w| v.word_weight(w).unwrap())
        .unwrap_or(0.0)
}

/// ORB-SLAM3 `saveToBinaryFile`.
fn orbslam3_bin(v: &Vocabulary) -> Vec<u8> {
    let mut o = Vec::new();
    for x in [v.node_count() as u32, 41, v.k(), v.depth()] {
        o.extend_from_slice(&x.to_le_bytes());
    }
    o.extend_from_slice(&(v.scoring().code() as i32).to_le_bytes());
    o.extend_from_slice(&(v.weighting().code() as i32).to_le_bytes());
    let parents = parent_of(v);
    for n in 1..v.node_count() as u32 {
        o.extend_from_slice(&parents[n as usize].to_le_bytes());
        o.extend_from_slice(&v.node_descriptor(n).unwrap().0);
        o.extend_from_slice(&(weight_of(v, n) as f32).to_le_bytes());
        o.push(is_leaf(v, n) as u8);
    }
    o
}

/// A real as OpenCV's YAML writer prints it: `0.` or `%.16e` with a two-digit exponent.
fn opencv_real(w: f64) -> String {
    if w == 0.0 {
        return "0.".into();
    }
    let s = format!("{w:.16e}");
    let (m, e) = s.split_once('e').unwrap();
    let e: i32 = e.parse().unwrap();
    format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
}

/// DBoW2 `save(cv::FileStorage&)` (`dbow3` = DBoW3's descriptor strings), with OpenCV's
/// line wrapping of the node mappings.
fn dbow2_yaml(v: &Vocabulary, dbow3: bool) -> Vec<u8> {
    let mut o = String::from("%YAML:1.0\n---\nvocabulary:\n");
    o += &format!(
        "   k: {}\n   L: {}\n   scoringType: {}\n   weightingType: {}\n   nodes:\n",
        v.k(),
        v.depth(),
        v.scoring().code(),
        v.weighting().code()
    );
    let parents = parent_of(v);
    for n in stack_order(v) {
        let d = v.node_descriptor(n).unwrap();
        let d: String = if dbow3 {
            let b: Vec<String> = d.0.iter().map(|b| b.to_string()).collect();
            format!("dbw3 0 32 {}", b.join(" "))
        } else {
            d.0.iter().map(|b| format!("{b} ")).collect()
        };
        o += &format!(
            "      - {{ nodeId:{n}, parentId:{}, weight:{},\n          descriptor:\"{d}\" }}\n",
            parents[n as usize],
            opencv_real(weight_of(v, n))
        );
    }
    o += "   words:\n";
    for (w, n) in v.word_nodes().iter().enumerate() {
        o += &format!("      - {{ wordId:{w}, nodeId:{n} }}\n");
    }
    o.into_bytes()
}

/// DBoW3 `toStream(…, compressed = false)`.
fn dbow3(v: &Vocabulary) -> Vec<u8> {
    let mut o = Vec::new();
    o.extend_from_slice(&88_877_711_233u64.to_le_bytes());
    o.push(0);
    o.extend_from_slice(&(v.node_count() as u32).to_le_bytes());
    for x in [
        v.k() as i32,
        v.depth() as i32,
        v.scoring().code() as i32,
        v.weighting().code() as i32,
    ] {
        o.extend_from_slice(&x.to_le_bytes());
    }
    let parents = parent_of(v);
    for n in stack_order(v) {
        o.extend_from_slice(&n.to_le_bytes());
        o.extend_from_slice(&parents[n as usize].to_le_bytes());
        o.extend_from_slice(&weight_of(v, n).to_le_bytes());
        for x in [32i32, 1, 0] {
            o.extend_from_slice(&x.to_le_bytes());
        }
        o.extend_from_slice(&v.node_descriptor(n).unwrap().0);
    }
    let words = v.word_nodes();
    o.extend_from_slice(&(words.len() as u32).to_le_bytes());
    for (w, n) in words.iter().enumerate() {
        o.extend_from_slice(&(w as u32).to_le_bytes());
        o.extend_from_slice(&n.to_le_bytes());
    }
    o
}

/// DBoW3 `toStream(…, compressed = true)`: the uncompressed image's payload (after the
/// 13-byte header) as QuickLZ packets of at most `chunk` bytes (DBoW3 writes 10,000), after
/// a `u32` packet count; the header's flag is 1.
fn dbow3_compressed(v: &Vocabulary, level3: bool, chunk: usize) -> Vec<u8> {
    let plain = dbow3(v);
    let mut o = plain[..13].to_vec();
    o[8] = 1;
    let packets: Vec<&[u8]> = plain[13..].chunks(chunk).collect();
    o.extend_from_slice(&(packets.len() as u32).to_le_bytes());
    for p in packets {
        let level = if level3 {
            quicklz::CompressionLevel::Lvl3
        } else {
            quicklz::CompressionLevel::Lvl1
        };
        o.extend_from_slice(&quicklz::compress(p, level));
    }
    o
}

/// fbow `toStream`: one block per internal node, blocks in reverse id order after the root
/// (any order is valid; this one differs from the node order on purpose).
fn fbow(v: &Vocabulary) -> Vec<u8> {
    let k = v.k() as usize;
    let internal: Vec<u32> = std::iter::once(0)
        .chain((1..v.node_count() as u32).rev().filter(|&n| !is_leaf(v, n)))
        .collect();
    let block_of = |n: u32| internal.iter().position(|&m| m == n).unwrap() as u32;
    let (desc_wp, feature_off) = (32usize, 8usize);
    let child_off = feature_off + k * desc_wp;
    let block = (child_off + 8 * k).next_multiple_of(8);
    let mut o = Vec::new();
    o.extend_from_slice(&55_824_124u64.to_le_bytes());
    let mut params = [0u8; 120];
    params[..3].copy_from_slice(b"orb");
    params[52..56].copy_from_slice(&8u32.to_le_bytes());
    params[56..60].copy_from_slice(&(internal.len() as u32).to_le_bytes());
    for (at, x) in [
        (64, desc_wp),
        (72, block),
        (80, feature_off),
        (88, child_off),
        (96, internal.len() * block),
    ] {
        params[at..at + 8].copy_from_slice(&(x as u64).to_le_bytes());
    }
    params[104..108].copy_from_slice(&0i32.to_le_bytes());
    params[108..112].copy_from_slice(&32i32.to_le_bytes());
    params[112..116].copy_from_slice(&(k as u32).to_le_bytes());
    o.extend_from_slice(&params);
    let parents = parent_of(v);
    for &n in &internal {
        let mut b = vec![0u8; block];
        let children = v.children(n).unwrap();
        b[0..2].copy_from_slice(&(children.len() as u16).to_le_bytes());
        b[2..4].copy_from_slice(&1u16.to_le_bytes());
        let parent_block = if n == 0 {
            0
        } else {
            block_of(parents[n as usize])
        };
        b[4..8].copy_from_slice(&parent_block.to_le_bytes());
        for (i, c) in children.enumerate() {
            let f = feature_off + i * desc_wp;
            b[f..f + 32].copy_from_slice(&v.node_descriptor(c).unwrap().0);
            let (id, w) = match v.word_of_node(c) {
                Some(word) => (word | 0x8000_0000, weight_of(v, c) as f32),
                None => (block_of(c), 0.0),
            };
            let e = child_off + 8 * i;
            b[e..e + 4].copy_from_slice(&id.to_le_bytes());
            b[e + 4..e + 8].copy_from_slice(&w.to_le_bytes());
        }
        o.extend_from_slice(&b);
    }
    o
}

/// Every format's image of `v`.
fn images(v: &Vocabulary) -> Vec<(&'static str, VocabularyFormat, Vec<u8>)> {
    use VocabularyFormat as F;
    vec![
        ("native", F::Native, v.to_bytes()),
        ("orbvoc", F::OrbvocText, v.to_orbvoc_bytes()),
        ("orbslam3-bin", F::OrbSlam3Bin, orbslam3_bin(v)),
        ("dbow2-yaml", F::Dbow2Yaml, dbow2_yaml(v, false)),
        ("dbow3-yaml", F::Dbow2Yaml, dbow2_yaml(v, true)),
        ("dbow3", F::Dbow3, dbow3(v)),
        (
            "dbow3-quicklz1",
            F::Dbow3,
            dbow3_compressed(v, false, 10_000),
        ),
        ("dbow3-quicklz3", F::Dbow3, dbow3_compressed(v, true, 100)),
        ("fbow", F::Fbow, fbow(v)),
    ]
}

fn gz(b: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(b).unwrap();
    e.finish().unwrap()
}

fn tar(members: &[(&str, &[u8])]) -> Vec<u8> {
    let mut t = tar::Builder::new(Vec::new());
    for (name, data) in members {
        let mut h = tar::Header::new_ustar();
        h.set_size(data.len() as u64);
        h.set_mode(0o644);
        h.set_cksum();
        t.append_data(&mut h, name, *data).unwrap();
    }
    t.into_inner().unwrap()
}

/// `got` is `want` as `format` stores it (f32 weights in the two binaries that use them;
/// fbow stores no weighting or scoring).
fn assert_same(want: &Vocabulary, got: &Vocabulary, format: VocabularyFormat, what: &str) {
    assert_eq!((got.k(), got.depth()), (want.k(), want.depth()), "{what}");
    assert_eq!(got.node_count(), want.node_count(), "{what}");
    for n in 0..want.node_count() as u32 {
        assert_eq!(
            got.node_descriptor(n),
            want.node_descriptor(n),
            "{what} node {n}"
        );
        assert_eq!(got.children(n), want.children(n), "{what} node {n}");
        assert_eq!(got.word_of_node(n), want.word_of_node(n), "{what} node {n}");
    }
    assert_eq!(got.word_nodes(), want.word_nodes(), "{what}");
    let f32_weights = matches!(
        format,
        VocabularyFormat::OrbSlam3Bin | VocabularyFormat::Fbow
    );
    let expect: Vec<f64> = want
        .word_weights()
        .iter()
        .map(|&w| if f32_weights { w as f32 as f64 } else { w })
        .collect();
    let same = got
        .word_weights()
        .iter()
        .zip(&expect)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    assert!(
        same,
        "{what}: weights {:?} != {expect:?}",
        got.word_weights()
    );
    if format == VocabularyFormat::Fbow {
        assert_eq!(
            (got.weighting(), got.scoring()),
            (WeightingType::TfIdf, thermal_vpr::scoring::ScoringType::L1)
        );
    } else {
        assert_eq!(
            (got.weighting(), got.scoring()),
            (want.weighting(), want.scoring()),
            "{what}"
        );
    }
    if !f32_weights && format != VocabularyFormat::Fbow {
        assert_eq!(got, want, "{what}");
        assert_eq!(got.fingerprint(), want.fingerprint(), "{what}");
    }
}

#[test]
fn every_format_reads_the_same_tree_plain_gzip_and_tar_gz() {
    let dir = tempfile::tempdir().unwrap();
    for (vname, v) in [("trained", trained()), ("uneven", uneven())] {
        for (name, format, bytes) in images(&v) {
            assert_eq!(
                VocabularyFormat::detect(&bytes),
                Some(format),
                "{vname} {name}"
            );
            let wrapped = [
                ("plain", bytes.clone()),
                ("gz", gz(&bytes)),
                ("tar", tar(&[("voc.file", &bytes)])),
                ("tar.gz", gz(&tar(&[("dir/ORBvoc.txt", &bytes)]))),
            ];
            for (wrap, b) in wrapped {
                let what = format!("{vname} {name} {wrap}");
                let got = Vocabulary::from_bytes_any(&b).unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_same(&v, &got, format, &what);
                let forced = Vocabulary::from_bytes_as(&b, Some(format)).unwrap();
                assert_same(&v, &forced, format, &what);
                // On disk under a misleading name: the content decides.
                let path = dir.path().join(format!("{vname}-{name}-{wrap}.txt"));
                std::fs::write(&path, &b).unwrap();
                let loaded = Vocabulary::load_any(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_same(&v, &loaded, format, &what);
            }
        }
    }
}

#[test]
fn orbslam3_bin_export_is_orb_slam3_layout_and_round_trips() {
    for v in [trained(), uneven()] {
        let bin = v.to_orbslam3_bin_bytes();
        assert_eq!(bin, orbslam3_bin(&v));
        assert_eq!(bin.len(), 24 + 41 * (v.node_count() - 1));
        let back = Vocabulary::from_bytes_any(&bin).unwrap();
        assert_eq!(
            back.to_orbslam3_bin_bytes(),
            bin,
            "bin → native → bin is exact"
        );
        let native = Vocabulary::from_bytes(&back.to_bytes()).unwrap();
        assert_eq!(native, back);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ORBvoc.bin");
        v.save_any(&path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), bin);
        v.save_as(dir.path().join("x.voc"), VocabularyFormat::OrbSlam3Bin)
            .unwrap();
    }
}

fn expect_format_error(r: thermal_vpr::Result<Vocabulary>, what: &str) -> String {
    match r {
        Err(e @ Error::Format { .. }) => e.to_string(),
        Err(e) => panic!("{what}: expected a format error, got {e:?}"),
        Ok(_) => panic!("{what}: accepted"),
    }
}

#[test]
fn every_truncation_is_a_format_error() {
    let v = uneven();
    for (name, format, bytes) in images(&v) {
        // ORBvoc.txt states no node count, so a cut at a line boundary, or in a weight's
        // digits, can leave a valid smaller file (tests/vocabulary_corpus.rs); the YAML lists
        // its words after the nodes, so only a cut inside its last line can.
        let orbvoc = format == VocabularyFormat::OrbvocText;
        let yaml = format == VocabularyFormat::Dbow2Yaml;
        let last_line = bytes[..bytes.len() - 1]
            .iter()
            .rposition(|&c| c == b'\n')
            .map_or(0, |p| p + 1);
        for cut in 0..bytes.len() {
            let b = &bytes[..cut];
            for (how, r) in [
                ("detected", Vocabulary::from_bytes_any(b)),
                ("forced", Vocabulary::from_bytes_as(b, Some(format))),
            ] {
                let what = format!("{name} cut at {cut} ({how})");
                match r {
                    Ok(_) if orbvoc || (yaml && cut >= last_line) => {}
                    r => {
                        expect_format_error(r, &what);
                    }
                }
            }
        }
        let z = gz(&bytes);
        for cut in 0..z.len() {
            expect_format_error(
                Vocabulary::from_bytes_any(&z[..cut]),
                &format!("{name}.gz cut at {cut}"),
            );
        }
        let tz = gz(&tar(&[("ORBvoc.txt", &bytes)]));
        for cut in (0..tz.len()).step_by(7) {
            expect_format_error(
                Vocabulary::from_bytes_any(&tz[..cut]),
                &format!("{name}.tar.gz cut at {cut}"),
            );
        }
    }
}

#[test]
fn corrupt_bytes_never_panic() {
    let v = uneven();
    for (name, format, bytes) in images(&v) {
        for at in 0..bytes.len() {
            for x in [0x01u8, 0x80, 0xff] {
                let mut b = bytes.clone();
                b[at] ^= x;
                for r in [
                    Vocabulary::from_bytes_any(&b),
                    Vocabulary::from_bytes_as(&b, Some(format)),
                ] {
                    match r {
                        Ok(_) | Err(Error::Format { .. }) | Err(Error::Checksum { .. }) => {}
                        Err(e) => panic!("{name} byte {at} ^ {x:#x}: {e:?}"),
                    }
                }
            }
        }
    }
}

fn load_err(path: &Path) -> String {
    expect_format_error(Vocabulary::load_any(path), &path.display().to_string())
}

#[test]
fn errors_name_the_path_and_say_what_the_file_is() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, b: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, b).unwrap();
        p
    };
    // Unrecognised: the path, the formats tried, the first bytes in hex, no raw bytes.
    let p = write(
        "mystery.txt",
        b"\x00\x01\x02\x9b\xffnot a vocabulary at all",
    );
    let m = load_err(&p);
    assert!(m.contains(&p.display().to_string()), "{m}");
    assert!(
        m.contains("ORB-SLAM3 binary") && m.contains("fbow") && m.contains("DBoW2 YAML"),
        "{m}"
    );
    assert!(m.contains("00 01 02 9b ff"), "{m}");
    assert!(
        m.chars().all(|c| !c.is_control() && c != '\u{fffd}'),
        "{m:?}"
    );
    // gzip renamed .txt holding garbage: decompressed, then no raw bytes in the message.
    let p = write("ORBvoc.txt", &gz(b"\x8b\x00\x07garbage\xfe\xfe\n"));
    let m = load_err(&p);
    assert!(m.contains("ORBvoc.txt (gzip)"), "{m}");
    assert!(
        m.chars().all(|c| !c.is_control() && c != '\u{fffd}'),
        "{m:?}"
    );
    // A gzip file forced as ORBvoc text is decompressed first, and a binary file forced as
    // text gets escaped bytes, not raw ones.
    let bin = trained().to_orbslam3_bin_bytes();
    let p = write("voc.txt", &bin);
    let m = expect_format_error(Vocabulary::import_orbvoc(&p), "bin as txt");
    assert!(m.contains("looks like ORB-SLAM3 binary"), "{m}");
    assert!(
        m.chars().all(|c| !c.is_control() && c != '\u{fffd}'),
        "{m:?}"
    );
    let p = write("voc2.txt", &gz(&trained().to_orbvoc_bytes()));
    Vocabulary::import_orbvoc(&p).unwrap();
    // A database.
    let p = write(
        "keyframes.tvv",
        b"\x89TVPRDB\n\x01\x00\x00\x00rest of a database",
    );
    let m = load_err(&p);
    assert!(
        m.contains("this is a thermal-vpr database, not a vocabulary"),
        "{m}"
    );
    // Recognised but unsupported.
    let p = write("voc.zip", b"PK\x03\x04\x14\x00\x00\x00rest");
    assert!(load_err(&p).contains("zip archive"));
    // An uncompressed file flagged as compressed: its payload is no QuickLZ packet list.
    let mut d3 = dbow3(&trained());
    d3[8] = 1;
    assert!(load_err(&write("c.dbow3", &d3)).contains("QuickLZ"));
    // A packet of more than DBoW3's 10,000 bytes (its reader's buffer) is refused.
    let mut big = dbow3(&trained())[..13].to_vec();
    big[8] = 1;
    big.extend_from_slice(&1u32.to_le_bytes());
    big.extend_from_slice(&quicklz::compress(
        &[0; 10_001],
        quicklz::CompressionLevel::Lvl1,
    ));
    let m = load_err(&write("big.dbow3", &big));
    assert!(m.contains("QuickLZ packet 0 of 1"), "{m}");
    // A small file that decompresses to far more than its node count needs (100 packets of
    // 10,000 zeros) is refused before it is all decompressed.
    let mut bomb = dbow3(&trained())[..13].to_vec();
    bomb[8] = 1;
    bomb.extend_from_slice(&100u32.to_le_bytes());
    let zeros = quicklz::compress(&[0; 10_000], quicklz::CompressionLevel::Lvl3);
    for _ in 0..100 {
        bomb.extend_from_slice(&zeros);
    }
    assert!(bomb.len() < 100 * 10_000 / 10, "{} bytes", bomb.len());
    let m = load_err(&write("bomb.dbow3", &bomb));
    assert!(m.contains("decompress to more than"), "{m}");
    let mut d3 = dbow3(&trained());
    d3[13 + 16 + 24..13 + 16 + 28].copy_from_slice(&5i32.to_le_bytes());
    let m = load_err(&write("float.dbow3", &d3));
    assert!(m.contains("32-byte ORB descriptors"), "{m}");
    // A tar archive with several candidates names them.
    let t = gz(&tar(&[
        ("a/ORBvoc.txt", b"1"),
        ("a/other.yml", b"2"),
        ("a/._ORBvoc.txt", b"3"),
    ]));
    let m = load_err(&write("two.tar.gz", &t));
    assert!(
        m.contains("\"a/ORBvoc.txt\"") && m.contains("\"a/other.yml\""),
        "{m}"
    );
    assert!(!m.contains("._ORBvoc"), "{m}");
    // Missing file: an I/O error naming it.
    let missing = dir.path().join("nope.txt");
    match Vocabulary::load_any(&missing) {
        Err(Error::Io { path, .. }) => assert_eq!(path, missing),
        r => panic!("{r:?}"),
    }
}

#[test]
fn output_format_comes_from_a_known_extension_or_is_named() {
    let v = trained();
    let dir = tempfile::tempdir().unwrap();
    for (ext, f) in [
        ("txt", VocabularyFormat::OrbvocText),
        ("TXT", VocabularyFormat::OrbvocText),
        ("bin", VocabularyFormat::OrbSlam3Bin),
        ("tvv", VocabularyFormat::Native),
    ] {
        let p = dir.path().join(format!("v.{ext}"));
        v.save_any(&p).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(bytes, v.to_bytes_as(f).unwrap());
        assert_eq!(VocabularyFormat::detect(&bytes), Some(f));
    }
    let p = dir.path().join("v.voc");
    match v.save_any(&p) {
        Err(Error::InvalidParameter { reason, .. }) => {
            assert!(
                reason.contains(".tvv") && reason.contains(".bin") && reason.contains(".txt"),
                "{reason}"
            )
        }
        r => panic!("{r:?}"),
    }
    assert!(!p.exists());
    for f in [
        VocabularyFormat::Dbow2Yaml,
        VocabularyFormat::Dbow3,
        VocabularyFormat::Fbow,
    ] {
        assert!(matches!(
            v.to_bytes_as(f),
            Err(Error::InvalidParameter { .. })
        ));
    }
    for f in VocabularyFormat::ALL {
        assert_eq!(f.name().parse::<VocabularyFormat>().unwrap(), f);
    }
    assert!("zip".parse::<VocabularyFormat>().is_err());
}

#[test]
fn dbow2_yaml_database_files_and_layout_variants_are_read() {
    let v = uneven();
    let yaml = String::from_utf8(dbow2_yaml(&v, false)).unwrap();
    // A DBoW2 database file: the vocabulary, then a database block (ignored); spaces after
    // the colons, one-line mappings, CRLF line ends, comments.
    let db = format!(
        "{yaml}database:\n   nEntries: 0\n   usingDI: 0\n   diLevels: 0\n   invertedIndex:\n      - []\n"
    );
    assert_same(
        &v,
        &Vocabulary::from_bytes_any(db.as_bytes()).unwrap(),
        VocabularyFormat::Dbow2Yaml,
        "db",
    );
    let spaced = yaml
        .replace(",\n          descriptor", ", descriptor")
        .replace(':', ": ")
        .replace("%YAML: 1.0", "%YAML:1.0");
    assert_same(
        &v,
        &Vocabulary::from_bytes_any(spaced.as_bytes()).unwrap(),
        VocabularyFormat::Dbow2Yaml,
        "spaced",
    );
    let crlf = yaml
        .replace('\n', "\r\n")
        .replacen("---", "--- # comment", 1);
    assert_same(
        &v,
        &Vocabulary::from_bytes_any(crlf.as_bytes()).unwrap(),
        VocabularyFormat::Dbow2Yaml,
        "crlf",
    );
    // Refused with the line: a word that renumbers, an unknown key.
    let bad = yaml.replacen("wordId:0,", "wordId:1,", 1);
    let m = expect_format_error(Vocabulary::from_bytes_any(bad.as_bytes()), "renumbered");
    assert!(m.contains("(line "), "{m}");
    let bad = yaml.replacen("   L: 3", "   L: 3\n   extra: 1", 1);
    assert!(
        expect_format_error(Vocabulary::from_bytes_any(bad.as_bytes()), "extra").contains("extra")
    );
}
