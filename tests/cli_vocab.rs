//! `tvpr vocab convert` and `tvpr vocab info` end to end: a `.tar.gz` ORBvoc (ORB-SLAM's
//! shipping form) converts to native and to ORB-SLAM3 `.bin`; the output format follows
//! `--to` or an unambiguous extension, and an unknown extension is refused listing the
//! choices; errors name the path given.

use std::io::Write;

use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary, VocabularyFormat};
use thermal_vpr::Descriptor;

#[path = "common/cli.rs"]
mod cli;

use cli::{s, tvpr, tvpr_ok};

/// `tvpr args`, which must fail; its standard error.
fn tvpr_err(args: &[&str]) -> String {
    let out = tvpr(args);
    assert!(!out.status.success(), "tvpr {} succeeded", args.join(" "));
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn vocabulary() -> Vocabulary {
    let images: Vec<Vec<Descriptor>> = (0..4u8)
        .map(|i| {
            (0..60u8)
                .map(|j| Descriptor([i.wrapping_mul(61) ^ j.wrapping_mul(37); 32]))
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

/// `ORBvoc.txt.tar.gz` with the one member `ORBvoc.txt`, as ORB-SLAM ships it.
fn orbvoc_tar_gz(v: &Vocabulary) -> Vec<u8> {
    let text = v.to_orbvoc_bytes();
    let mut t = tar::Builder::new(Vec::new());
    let mut h = tar::Header::new_gnu();
    h.set_size(text.len() as u64);
    h.set_mode(0o644);
    h.set_cksum();
    t.append_data(&mut h, "ORBvoc.txt", &text[..]).unwrap();
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(&t.into_inner().unwrap()).unwrap();
    z.finish().unwrap()
}

#[test]
fn vocab_convert_reads_tar_gz_and_writes_by_extension_or_to() {
    let dir = tempfile::tempdir().unwrap();
    let v = vocabulary();
    let input = dir.path().join("ORBvoc.txt.tar.gz");
    std::fs::write(&input, orbvoc_tar_gz(&v)).unwrap();

    let native = dir.path().join("orbvoc.tvv");
    tvpr_ok(&["vocab", "convert", s(&input), s(&native)]);
    assert_eq!(std::fs::read(&native).unwrap(), v.to_bytes());

    let bin = dir.path().join("ORBvoc.bin");
    let out = tvpr_ok(&["vocab", "convert", s(&input), s(&bin)]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("ORB-SLAM3 binary"));
    assert_eq!(std::fs::read(&bin).unwrap(), v.to_orbslam3_bin_bytes());
    assert_eq!(
        VocabularyFormat::detect(&std::fs::read(&bin).unwrap()),
        Some(VocabularyFormat::OrbSlam3Bin)
    );

    // .bin back to text; --to overrides an unknown extension.
    let txt = dir.path().join("back.txt");
    tvpr_ok(&["vocab", "convert", s(&bin), s(&txt)]);
    let back = Vocabulary::load_any(&txt).unwrap();
    assert_eq!(back.word_nodes(), v.word_nodes());
    let voc = dir.path().join("out.voc");
    tvpr_ok(&["vocab", "convert", s(&input), s(&voc), "--to", "native"]);
    assert_eq!(std::fs::read(&voc).unwrap(), v.to_bytes());

    // An unknown extension without --to: refused, listing the choices, nothing written.
    let unknown = dir.path().join("out.dat");
    let err = tvpr_err(&["vocab", "convert", s(&input), s(&unknown)]);
    assert!(
        err.contains(".tvv")
            && err.contains(".txt")
            && err.contains(".bin")
            && err.contains("--to"),
        "{err}"
    );
    assert!(!unknown.exists());
    let err = tvpr_err(&["vocab", "convert", s(&input), s(&voc), "--to", "fbow"]);
    assert!(err.contains("read, not written"), "{err}");

    // Reading: --format where wanted, info on any format.
    tvpr_ok(&["vocab", "info", s(&bin)]);
    tvpr_ok(&["vocab", "info", s(&input), "--format", "orbvoc"]);
    let err = tvpr_err(&["vocab", "info", s(&input), "--format", "zip"]);
    assert!(err.contains("dbow2-yaml"), "{err}");
}

#[test]
fn vocab_errors_name_the_path_given() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("ORBvoc.txt");
    std::fs::write(&junk, b"\x1f\x8b\x08\x00truncated gzip").unwrap();
    let err = tvpr_err(&["vocab", "convert", s(&junk), s(&dir.path().join("o.tvv"))]);
    assert!(err.contains(s(&junk)), "{err}");
    assert!(err.contains("gzip"), "{err}");
    assert!(
        !err.contains('\u{fffd}') && !err.contains('\u{8b}'),
        "{err:?}"
    );

    let db = dir.path().join("keyframes.tvdb");
    std::fs::write(&db, b"\x89TVPRDB\nnot a vocabulary").unwrap();
    let err = tvpr_err(&["vocab", "info", s(&db)]);
    assert!(
        err.contains(s(&db)) && err.contains("thermal-vpr database, not a vocabulary"),
        "{err}"
    );
}
