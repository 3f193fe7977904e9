//! What `tvpr` does with what is already at an output path, and with bad arguments: an output
//! that is an input is refused and the input kept; a symbolic link is written through and
//! kept; a FIFO is written through, never replaced; a missing folder is named as the user gave
//! it; out-of-range options, unknown parameter-file fields and decoding bombs are refused
//! before any work, each message naming the user's path or flag.

use std::path::{Path, PathBuf};
use std::process::Command;

use thermal_vpr::ThermalFrame;

#[path = "common/cli.rs"]
mod cli;

use cli::{s, tvpr};

/// The command must fail, and its message must contain every one of `needles`.
fn fails_naming(args: &[&str], needles: &[&str]) -> String {
    let out = tvpr(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "tvpr {} succeeded", args.join(" "));
    for n in needles {
        assert!(
            err.contains(n),
            "tvpr {}: {err:?} lacks {n:?}",
            args.join(" ")
        );
    }
    err
}

/// A textured 14-bit frame saved as a 16-bit PNG in `dir`.
fn raw_frame(dir: &Path, name: &str) -> PathBuf {
    let (w, h) = (96u32, 80u32);
    let counts = (0..w * h)
        .map(|i| {
            let z = ((i % w) / 4) as u64 | (((i / w) / 4) as u64) << 16;
            let z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
            (3000 + (z >> 52) % 2000) as u16
        })
        .collect();
    let path = dir.join(name);
    ThermalFrame::new(w, h, 14, counts)
        .unwrap()
        .save_png16(&path)
        .unwrap();
    path
}

#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let x = raw_frame(dir.path(), "x.png");
    let before = std::fs::read(&x).unwrap();
    fails_naming(&["preprocess", s(&x), s(&x)], &[s(&x), "same file"]);
    // Through a link, and through another spelling of the path.
    let link = dir.path().join("link.png");
    std::os::unix::fs::symlink(&x, &link).unwrap();
    fails_naming(&["preprocess", s(&x), s(&link)], &[s(&link), "same file"]);
    let dotted = dir.path().join(".").join("x.png");
    fails_naming(&["preprocess", s(&x), s(&dotted)], &["same file"]);
    assert_eq!(std::fs::read(&x).unwrap(), before, "the input changed");

    // `index --out` naming the vocabulary.
    let vocab = dir.path().join("v.tvv");
    std::fs::write(&vocab, b"not even a vocabulary").unwrap();
    fails_naming(
        &[
            "index",
            "--vocab",
            s(&vocab),
            "--images",
            s(&x),
            "--out",
            s(&vocab),
        ],
        &[s(&vocab), "same file"],
    );
    assert_eq!(std::fs::read(&vocab).unwrap(), b"not even a vocabulary");
}

#[test]
fn links_and_fifos_are_written_through_and_kept() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let x = raw_frame(dir.path(), "x.png");
    let real = dir.path().join("real.png");
    std::fs::write(&real, b"old").unwrap();
    let link = dir.path().join("out.png");
    std::os::unix::fs::symlink("real.png", &link).unwrap();
    let out = tvpr(&["preprocess", s(&x), s(&link)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read(&real).unwrap().starts_with(b"\x89PNG"));

    let fifo = dir.path().join("pipe");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("mkfifo unavailable: the FIFO case is skipped");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    let out = tvpr(&["preprocess", s(&x), s(&fifo)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(reader.join().unwrap().starts_with(b"\x89PNG"));
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
}

#[test]
fn a_missing_folder_or_a_folder_as_output_is_named_as_given() {
    let dir = tempfile::tempdir().unwrap();
    let x = raw_frame(dir.path(), "x.png");
    let out = dir.path().join("nodir").join("out.png");
    let err = fails_naming(
        &["preprocess", s(&x), s(&out)],
        &[s(&out), "does not exist"],
    );
    assert!(
        !err.contains(".out.png."),
        "names the temporary file: {err}"
    );
    fails_naming(
        &["preprocess", s(&x), s(dir.path())],
        &[s(dir.path()), "folder"],
    );
    // A vocabulary output in a missing folder is refused before any image is read.
    let vocab = dir.path().join("nodir").join("v.tvv");
    fails_naming(
        &["build-vocab", "--images", s(&x), "--out", s(&vocab)],
        &[s(&vocab), "does not exist"],
    );
}

#[test]
fn out_of_range_options_are_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let x = raw_frame(dir.path(), "x.png");
    let v = dir.path().join("v.tvv");
    fails_naming(
        &["build-vocab", "--images", s(&x), "-k", "0", "--out", s(&v)],
        &["--k", "2..=255"],
    );
    fails_naming(
        &["build-vocab", "--images", s(&x), "-L", "99", "--out", s(&v)],
        &["--depth"],
    );
    fails_naming(
        &["extract", s(&x), "--features", "0"],
        &["--features", "1..=100000"],
    );
    fails_naming(
        &["preprocess", s(&x), s(&v), "--threads", "1000000"],
        &["--threads", "1..=1024"],
    );
    fails_naming(
        &[
            "eval",
            "--dataset",
            s(dir.path()),
            "--out",
            s(&v),
            "--threads",
            "0",
        ],
        &["--threads"],
    );
    fails_naming(
        &[
            "eval",
            "--dataset",
            s(dir.path()),
            "--out",
            s(&v),
            "--sample-m",
            "NaN",
        ],
        &["--sample-m"],
    );
    assert!(!v.exists());
}

#[test]
fn synth_parameter_files_are_checked_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("world");
    // A whole, valid parameter set to start from.
    let valid = serde_json::to_value(thermal_vpr::synth::WorldParams::default()).unwrap();
    let write = |name: &str, value: &serde_json::Value| {
        let p = dir.path().join(name);
        std::fs::write(&p, serde_json::to_vec(value).unwrap()).unwrap();
        p
    };
    let mut unknown = valid.clone();
    unknown["sensor"]["bogus_field"] = 1.into();
    let p = write("unknown.json", &unknown);
    fails_naming(
        &["synth", "--out", s(&out), "--params", s(&p)],
        &[s(&p), "bogus_field"],
    );
    for (field, value) in [
        ("blur_sigma_px", 1e6),
        ("counts_per_kelvin", 0.0),
        ("temporal_noise", -1.0),
    ] {
        let mut bad = valid.clone();
        bad["sensor"][field] = value.into();
        let p = write(&format!("{field}.json"), &bad);
        fails_naming(
            &["synth", "--out", s(&out), "--params", s(&p)],
            &[s(&p), field],
        );
    }
    assert!(!out.exists(), "a world was generated");
}

#[test]
fn a_decoding_bomb_is_refused_before_it_is_decoded() {
    // A 32 KB PNG declaring 16000 x 16000 16-bit pixels (512 MB decoded).
    let dir = tempfile::tempdir().unwrap();
    let bomb = dir.path().join("bomb.png");
    std::fs::write(&bomb, png_declaring(16_000, 16_000)).unwrap();
    assert!(std::fs::metadata(&bomb).unwrap().len() < 100_000);
    fails_naming(&["extract", s(&bomb)], &[s(&bomb), "--max-pixels"]);
    let err = ThermalFrame::load(&bomb).unwrap_err().to_string();
    assert!(err.contains("16000x16000"), "{err}");
}

#[test]
fn a_file_of_the_wrong_kind_gets_a_hint() {
    let dir = tempfile::tempdir().unwrap();
    let x = raw_frame(dir.path(), "x.png");
    // A vocabulary trained on one frame, given where the database goes.
    let vocab = dir.path().join("v.tvv");
    let out = tvpr(&[
        "build-vocab",
        "--images",
        s(&x),
        "-k",
        "3",
        "-L",
        "2",
        "--out",
        s(&vocab),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    fails_naming(
        &["query", "--vocab", s(&vocab), "--db", s(&vocab), s(&x)],
        &[s(&vocab), "it is a thermal-vpr vocabulary"],
    );
    // A gzip file given as a database.
    let gz = dir.path().join("db.tvdb");
    std::fs::write(
        &gz,
        b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03binary\xff\xfe",
    )
    .unwrap();
    let err = fails_naming(
        &["query", "--vocab", s(&vocab), "--db", s(&gz), s(&x)],
        &[s(&gz), "gzip", "unpack"],
    );
    assert!(!err.contains('\u{fffd}'), "raw bytes printed: {err}");
}

/// A 16-bit grey PNG whose header declares `w` x `h` pixels and whose one IDAT chunk holds
/// the first row only (a stored deflate block), written by hand: the file stays small
/// whatever size it declares.
fn png_declaring(w: u32, h: u32) -> Vec<u8> {
    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut crc = crc32fast::Hasher::new();
        crc.update(kind);
        crc.update(data);
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        out.extend_from_slice(&crc.finalize().to_be_bytes());
    }
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[16, 0, 0, 0, 0]); // 16-bit grey, deflate, no filter, no interlace
                                               // One row: filter byte 0 and 2w bytes of zeros, in stored deflate blocks of <= 65535.
    let row = vec![0u8; 1 + 2 * w as usize];
    let mut z = vec![0x78, 0x01];
    let blocks = row.chunks(65_535);
    for b in blocks {
        // Never the final block: the stream is cut short, as a truncated download would be.
        z.push(0);
        z.extend_from_slice(&(b.len() as u16).to_le_bytes());
        z.extend_from_slice(&(!(b.len() as u16)).to_le_bytes());
        z.extend_from_slice(b);
    }
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    chunk(&mut png, b"IHDR", &ihdr);
    chunk(&mut png, b"IDAT", &z);
    chunk(&mut png, b"IEND", &[]);
    png
}

#[test]
fn a_closed_standard_output_ends_the_command_quietly() {
    // `tvpr vocab info V | head -0`: standard output is a pipe whose reading end is already
    // closed, so the first line written meets EPIPE. The command must end as `cat` does, by
    // SIGPIPE, not panic in `println!` (exit status 101 and a "panicked" message).
    use std::os::unix::process::ExitStatusExt;
    let vocab = Path::new(env!("CARGO_MANIFEST_DIR")).join("vocab/thermal-k10L5.tvv");
    for args in [
        vec!["vocab", "info", s(&vocab)],
        vec!["--help"],
        vec!["--version"],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_tvpr"))
            .args(&args)
            .stdout(writer)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "tvpr {}: {err}", args.join(" "));
        assert!(
            out.status.signal() == Some(libc::SIGPIPE) || out.status.success(),
            "tvpr {}: {:?}, {err}",
            args.join(" "),
            out.status
        );
        if args[0] == "vocab" {
            assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{err}");
        }
    }
}
