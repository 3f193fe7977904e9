//! Atomic file writes: every file thermal-vpr writes is written whole to a temporary file in
//! the destination's folder first and appears at the destination only once it is complete and
//! synced, so an interrupted write never leaves a truncated vocabulary, database or image
//! behind, and the file that was there stays intact until the new one replaces it.
//!
//! What is at the destination is respected ([`write_atomic`]):
//! - a **symbolic link** is followed (up to [`MAX_LINK_HOPS`] links): the file it points to
//!   is replaced and the link is kept;
//! - a **character device or FIFO** (`/dev/null`, `/dev/stdout`, a named pipe) is written
//!   through, never replaced by a regular file; such a write is not atomic;
//! - a **folder, block device or socket** is refused;
//! - a **regular file** is replaced, keeping its permission bits; a new file gets
//!   `File::create`'s mode (0o666 less the umask).
//!
//! On Linux the temporary file is unnamed (`open(2)` with `O_TMPFILE`) and given a name only
//! once it is complete (`linkat(2)` through `/proc/self/fd`): a process killed while writing
//! leaves nothing behind. A new destination is linked in place directly; an existing one is
//! linked under a random `.NAME.XXXXXXXX.tmp` name and renamed over it, so only a kill in the
//! microseconds between the link and the rename can leave a complete temporary file. Where
//! `O_TMPFILE` is not supported (some filesystems, other systems), a named temporary file is
//! created exclusively instead, and a kill mid-write leaves it behind.
//!
//! Errors name the path the caller gave, never the temporary file.
//!
//! [`ensure_not_input`] refuses an output that is one of the inputs (the same file, links
//! resolved), before any work starts.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Most symbolic links followed from an output path to the file it names (Linux's own limit,
/// `MAXSYMLINKS`).
pub const MAX_LINK_HOPS: usize = 40;

/// Where an output path leads, links followed.
#[derive(Debug, PartialEq)]
enum Destination {
    /// A regular file, existing or not (its folder is checked when writing).
    File(PathBuf),
    /// A character device or FIFO: written through.
    Stream(PathBuf),
}

/// Follows `path` through symbolic links to what it names, refusing what cannot be written.
fn resolve(path: &Path) -> Result<Destination> {
    let mut current = path.to_path_buf();
    for _ in 0..=MAX_LINK_HOPS {
        let meta = match std::fs::symlink_metadata(&current) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(Destination::File(current))
            }
            Err(e) => return Err(Error::io(path, e)),
        };
        let kind = meta.file_type();
        if kind.is_symlink() {
            let target = std::fs::read_link(&current).map_err(|e| Error::io(path, e))?;
            current = match current.parent() {
                Some(dir) if target.is_relative() => dir.join(target),
                _ => target,
            };
            continue;
        }
        if kind.is_file() {
            return Ok(Destination::File(current));
        }
        if kind.is_dir() {
            return Err(refused(path, &current, "is a folder"));
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if kind.is_char_device() || kind.is_fifo() {
                return Ok(Destination::Stream(current));
            }
            if kind.is_block_device() {
                return Err(refused(path, &current, "is a block device"));
            }
            if kind.is_socket() {
                return Err(refused(path, &current, "is a socket"));
            }
        }
        return Err(refused(path, &current, "is not a regular file"));
    }
    Err(Error::io(
        path,
        std::io::Error::other(format!(
            "more than {MAX_LINK_HOPS} symbolic links to follow"
        )),
    ))
}

/// The error for an output that cannot be written, naming the link's target when `path` is
/// a link.
fn refused(path: &Path, target: &Path, what: &str) -> Error {
    let reason = if target == path {
        format!("{what}; cannot write a file there")
    } else {
        format!(
            "links to {}, which {what}; cannot write a file there",
            target.display()
        )
    };
    Error::io(path, std::io::Error::other(reason))
}

/// Writes a file atomically: `write` fills a buffered temporary file in the destination's
/// folder, which is synced and then put at `path` (see the [module docs](self) for links,
/// devices and FIFOs, and for what a kill leaves); the folder is then synced too (best
/// effort), so that the new name survives a power cut. On any error nothing is left behind
/// and `path` is as it was. Of concurrent writers of one path, the last one to finish wins,
/// and the file always holds one writer's whole output.
///
/// Fails with [`Error::Io`] naming `path` (not the temporary file): a folder that does not
/// exist, a destination that is a folder, block device or socket, no permission, a full disk;
/// and with whatever `write` returns.
pub fn write_atomic<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    if path.file_name().is_none() {
        return Err(Error::param(
            "path",
            format!("{} has no file name", path.display()),
        ));
    }
    match resolve(path)? {
        Destination::Stream(target) => write_through(path, &target, write),
        Destination::File(target) => replace_file(path, &target, write),
    }
}

/// Writes to a character device or FIFO as it is (opened for writing, not created or
/// truncated; a FIFO's open waits for a reader).
fn write_through<F>(path: &Path, target: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(target)
        .map_err(|e| Error::io(path, e))?;
    let mut writer = BufWriter::with_capacity(1 << 20, file);
    write(&mut writer)?;
    writer.flush().map_err(|e| Error::io(path, e))
}

/// Checks that [`write_atomic`] can put a file at `path`, without writing anything: the
/// destination (links followed) is a regular file, or a device or FIFO, or nothing yet in an
/// existing folder. Commands call it before hours of work, not after; the write checks again.
pub fn check_output(path: &Path) -> Result<()> {
    if path.file_name().is_none() {
        return Err(Error::param(
            "path",
            format!("{} has no file name", path.display()),
        ));
    }
    match resolve(path)? {
        Destination::Stream(_) => Ok(()),
        Destination::File(target) => folder_of(path, &target).map(|_| ()),
    }
}

/// The folder `target` goes in, which must exist (errors name `path`, the caller's).
fn folder_of(path: &Path, target: &Path) -> Result<PathBuf> {
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => Ok(dir),
        Ok(_) => Err(Error::io(
            path,
            std::io::Error::other(format!("{} is not a folder", dir.display())),
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(Error::io(
            path,
            std::io::Error::new(
                e.kind(),
                format!("the folder {} does not exist", dir.display()),
            ),
        )),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// The regular-file case of [`write_atomic`]: `target` is `path` with its links followed.
fn replace_file<F>(path: &Path, target: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    let dir = folder_of(path, target)?;
    // The permission bits of the file replaced, kept on the new one.
    let existing = std::fs::metadata(target).ok().map(|m| m.permissions());
    #[cfg(target_os = "linux")]
    if let Some(file) = unnamed::create(&dir) {
        let file = file.map_err(|e| Error::io(path, e))?;
        let file = fill(path, file, existing, write)?;
        unnamed::publish(&file, &dir, target).map_err(|e| Error::io(path, e))?;
        drop(file);
        sync_folder(&dir);
        return Ok(());
    }
    named_temporary(path, &dir, target, existing, write)
}

/// Runs `write` on `file` through a buffer, then gives it `permissions` and syncs it.
fn fill<F>(
    path: &Path,
    file: File,
    permissions: Option<std::fs::Permissions>,
    write: F,
) -> Result<File>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    let mut writer = BufWriter::with_capacity(1 << 20, file);
    write(&mut writer)?;
    let file = writer
        .into_inner()
        .map_err(|e| Error::io(path, e.into_error()))?;
    if let Some(p) = permissions {
        file.set_permissions(p).map_err(|e| Error::io(path, e))?;
    }
    file.sync_all().map_err(|e| Error::io(path, e))?;
    Ok(file)
}

/// The portable path: a named temporary file beside the target (`.<name>.<random>.tmp`,
/// created exclusively, so concurrent writers never share it), renamed over it.
fn named_temporary<F>(
    path: &Path,
    dir: &Path,
    target: &Path,
    existing: Option<std::fs::Permissions>,
    write: F,
) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    let mut builder = tempfile::Builder::new();
    let prefix = temporary_prefix(target);
    builder.prefix(&prefix).suffix(".tmp");
    // The mode `File::create` gives, 0o666 less the umask: tempfile's own default, 0o600,
    // would make every file saved this way private to its owner.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    // tempfile's errors name the temporary file: the user gave `path`.
    let temp = builder
        .tempfile_in(dir)
        .map_err(|e| Error::io(path, std::io::Error::new(e.kind(), strip_path(&e))))?;
    // Dropping `temp_path` before it is persisted removes the temporary file.
    let (file, temp_path) = temp.into_parts();
    let file = fill(path, file, existing, write)?;
    drop(file);
    temp_path.persist(target).map_err(|e| {
        Error::io(
            path,
            std::io::Error::new(e.error.kind(), strip_path(&e.error)),
        )
    })?;
    sync_folder(dir);
    Ok(())
}

/// An I/O error's message without the path tempfile appends (" at path …").
fn strip_path(e: &std::io::Error) -> String {
    let text = e.to_string();
    match text.find(" at path ") {
        Some(i) => text[..i].to_string(),
        None => text,
    }
}

/// `.<name>.`: the prefix of the temporary files of `target` (the name's first 64
/// characters, which keeps temporary names within NAME_MAX).
fn temporary_prefix(target: &Path) -> String {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    let stem: String = name.chars().take(64).collect();
    format!(".{stem}.")
}

/// Unnamed temporary files (Linux `O_TMPFILE`), named once complete.
#[cfg(target_os = "linux")]
mod unnamed {
    use std::fs::File;
    use std::io;
    use std::os::fd::AsRawFd;
    use std::path::Path;

    use rustix::fs::{linkat, openat, AtFlags, Mode, OFlags, CWD};
    use rustix::io::Errno;

    /// An unnamed file in `dir`, mode 0o666 less the umask; `None` where `O_TMPFILE` (or the
    /// `/proc/self/fd` links that name it later) is not available, so the caller falls back
    /// to a named temporary file.
    pub(super) fn create(dir: &Path) -> Option<io::Result<File>> {
        if !Path::new("/proc/self/fd").is_dir() {
            return None;
        }
        let flags = OFlags::TMPFILE | OFlags::WRONLY | OFlags::CLOEXEC;
        match openat(CWD, dir, flags, Mode::from_raw_mode(0o666)) {
            Ok(fd) => Some(Ok(File::from(fd))),
            // Filesystems without O_TMPFILE answer EOPNOTSUPP; kernels before 3.11 EISDIR or
            // EINVAL.
            Err(e) if [Errno::OPNOTSUPP, Errno::ISDIR, Errno::INVAL, Errno::NOSYS].contains(&e) => {
                None
            }
            Err(e) => Some(Err(e.into())),
        }
    }

    /// Gives the complete `file` the name `target`: linked there directly when nothing is
    /// there, else linked under a random temporary name in `dir` and renamed over `target`.
    pub(super) fn publish(file: &File, dir: &Path, target: &Path) -> io::Result<()> {
        let fd_path = format!("/proc/self/fd/{}", file.as_raw_fd());
        let link = |to: &Path| linkat(CWD, fd_path.as_str(), CWD, to, AtFlags::SYMLINK_FOLLOW);
        if std::fs::symlink_metadata(target).is_err() {
            match link(target) {
                Ok(()) => return Ok(()),
                // Created meanwhile by another writer: replaced below.
                Err(Errno::EXIST) => {}
                Err(e) => return Err(e.into()),
            }
        }
        let prefix = super::temporary_prefix(target);
        for _ in 0..64 {
            let name = dir.join(format!("{prefix}{:016x}.tmp", random()));
            match link(&name) {
                Ok(()) => {
                    return std::fs::rename(&name, target).inspect_err(|_| {
                        let _ = std::fs::remove_file(&name);
                    })
                }
                Err(Errno::EXIST) => continue,
                Err(e) => return Err(e.into()),
            }
        }
        Err(io::Error::other("no free temporary name in 64 tries"))
    }

    /// 64 random bits (std's per-process random hash keys; uniqueness of the name is
    /// guaranteed by `linkat` refusing an existing one, not by this).
    fn random() -> u64 {
        use std::hash::BuildHasher;
        std::collections::hash_map::RandomState::new().hash_one(std::time::SystemTime::now())
    }
}

/// Syncs a folder's entries to disk where the platform allows it (Unix); errors are ignored,
/// since the file itself is complete and in place by then.
fn sync_folder(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Writes `bytes` to `path` atomically (see [`write_atomic`]).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |w| w.write_all(bytes).map_err(|e| Error::io(path, e)))
}

/// Fails with [`Error::OutputIsInput`] when `output` names the same file as one of `inputs`:
/// the same device and inode on Unix (links followed, hard links included), the same
/// canonical path elsewhere. An output that does not exist yet, or that is not a regular file
/// (a device, a FIFO), is no input; inputs that cannot be read are skipped (their own reader
/// reports them). Commands call it before any work starts, so that `tvpr preprocess x.png
/// x.png` cannot turn a raw frame into its 8-bit rendering.
pub fn ensure_not_input<'a>(
    output: &Path,
    inputs: impl IntoIterator<Item = &'a Path>,
) -> Result<()> {
    let Ok(out) = std::fs::metadata(output) else {
        return Ok(());
    };
    if !out.is_file() {
        return Ok(());
    }
    for input in inputs {
        let Ok(meta) = std::fs::metadata(input) else {
            continue;
        };
        if same_file(output, &out, input, &meta) {
            return Err(Error::OutputIsInput {
                output: output.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
    }
    Ok(())
}

#[cfg(unix)]
fn same_file(_: &Path, a: &std::fs::Metadata, _: &Path, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(a: &Path, _: &std::fs::Metadata, b: &Path, _: &std::fs::Metadata) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_file_only_on_success() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bin");
        write_bytes_atomic(&path, b"first").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        let failed = write_atomic(&path, |w| {
            w.write_all(b"partial").unwrap();
            Err(Error::Empty("simulated failure".into()))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "temporary file left behind");
    }

    #[test]
    fn concurrent_writers_of_one_path_never_mix_their_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shared.bin");
        let contents: Vec<Vec<u8>> = (0..8u8).map(|t| vec![t; 1 << 16]).collect();
        std::thread::scope(|s| {
            for c in &contents {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_bytes_atomic(path, c).unwrap();
                    }
                });
            }
        });
        let got = std::fs::read(&path).unwrap();
        assert!(
            contents.contains(&got),
            "the file mixes several writers' bytes"
        );
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "temporary files left behind");
    }

    #[cfg(unix)]
    #[test]
    fn saved_files_get_the_mode_file_create_gives() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        File::create(&plain).unwrap();
        let saved = dir.path().join("saved");
        write_bytes_atomic(&saved, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&saved), mode(&plain));
    }

    #[test]
    fn a_long_file_name_still_gets_a_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v".repeat(250));
        write_bytes_atomic(&path, b"ok").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"ok");
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_missing_folder_is_named_as_given_never_the_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nodir").join("out.tvv");
        let err = write_bytes_atomic(&path, b"x").unwrap_err().to_string();
        assert!(err.starts_with(&path.display().to_string()), "{err}");
        assert!(err.contains("does not exist"), "{err}");
        // The temporary file would be `.out.tvv.XXXXXX.tmp`.
        assert!(!err.contains(".out.tvv."), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_is_written_through_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.bin");
        std::fs::write(&real, b"old").unwrap();
        // A chain: link2 -> link1 (relative) -> real.bin.
        std::os::unix::fs::symlink("real.bin", dir.path().join("link1")).unwrap();
        std::os::unix::fs::symlink(dir.path().join("link1"), dir.path().join("link2")).unwrap();
        let link = dir.path().join("link2");
        write_bytes_atomic(&link, b"new").unwrap();
        for l in ["link1", "link2"] {
            let kind = std::fs::symlink_metadata(dir.path().join(l))
                .unwrap()
                .file_type();
            assert!(kind.is_symlink(), "{l} is no longer a link");
        }
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        assert_eq!(names(dir.path()), ["link1", "link2", "real.bin"]);
        // A dangling link: its target is created, the link kept.
        std::os::unix::fs::symlink("later.bin", dir.path().join("dangling")).unwrap();
        write_bytes_atomic(&dir.path().join("dangling"), b"made").unwrap();
        assert_eq!(
            std::fs::read(dir.path().join("later.bin")).unwrap(),
            b"made"
        );
        assert!(std::fs::symlink_metadata(dir.path().join("dangling"))
            .unwrap()
            .file_type()
            .is_symlink());
        // A loop of links is an error, not a hang.
        std::os::unix::fs::symlink("loop_b", dir.path().join("loop_a")).unwrap();
        std::os::unix::fs::symlink("loop_a", dir.path().join("loop_b")).unwrap();
        let err = write_bytes_atomic(&dir.path().join("loop_a"), b"x").unwrap_err();
        assert!(err.to_string().contains("symbolic links"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_written_through_never_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("mkfifo unavailable: skipped");
            return;
        }
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).unwrap())
        };
        let payload = vec![7u8; 300_000];
        write_bytes_atomic(&fifo, &payload).unwrap();
        assert_eq!(reader.join().unwrap(), payload);
        let kind = std::fs::symlink_metadata(&fifo).unwrap().file_type();
        assert!(kind.is_fifo(), "the FIFO was replaced");
        assert_eq!(names(dir.path()), ["pipe"]);
    }

    #[test]
    fn a_folder_is_refused_and_left_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        let err = write_bytes_atomic(&sub, b"x").unwrap_err().to_string();
        assert!(err.contains("is a folder"), "{err}");
        assert!(sub.is_dir());
        assert_eq!(names(dir.path()), ["sub"]);
    }

    #[cfg(unix)]
    #[test]
    fn replacing_a_file_keeps_its_permission_bits() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f");
        std::fs::write(&path, b"old").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_bytes_atomic(&path, b"new").unwrap();
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn an_output_that_is_an_input_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("x.png");
        std::fs::write(&input, b"raw").unwrap();
        let other = dir.path().join("y.png");
        std::fs::write(&other, b"other").unwrap();
        let err = ensure_not_input(&input, [other.as_path(), input.as_path()]).unwrap_err();
        assert!(matches!(err, Error::OutputIsInput { .. }), "{err}");
        assert!(err.to_string().contains("x.png"), "{err}");
        // Through another spelling of the path, a hard link and a symbolic link.
        let dotted = dir.path().join(".").join("x.png");
        assert!(ensure_not_input(&dotted, [input.as_path()]).is_err());
        let hard = dir.path().join("hard.png");
        std::fs::hard_link(&input, &hard).unwrap();
        assert!(ensure_not_input(&hard, [input.as_path()]).is_err());
        #[cfg(unix)]
        {
            let soft = dir.path().join("soft.png");
            std::os::unix::fs::symlink(&input, &soft).unwrap();
            assert!(ensure_not_input(&soft, [input.as_path()]).is_err());
            assert!(ensure_not_input(&input, [soft.as_path()]).is_err());
        }
        // Another file, a new file, and a missing input are fine.
        assert!(ensure_not_input(&other, [input.as_path()]).is_ok());
        let new = dir.path().join("new.png");
        assert!(ensure_not_input(&new, [input.as_path()]).is_ok());
        assert!(ensure_not_input(&other, [new.as_path()]).is_ok());
        assert_eq!(std::fs::read(&input).unwrap(), b"raw");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn an_unnamed_temporary_file_has_no_name_while_it_is_written() {
        let dir = tempfile::tempdir().unwrap();
        if !matches!(unnamed::create(dir.path()), Some(Ok(_))) {
            eprintln!("O_TMPFILE unsupported here: skipped");
            return;
        }
        let path = dir.path().join("out.bin");
        for round in 0..2 {
            // Round 0 creates the file (linked in place), round 1 replaces it.
            write_atomic(&path, |w| {
                let during = names(dir.path());
                let want: &[&str] = if round == 0 { &[] } else { &["out.bin"] };
                assert_eq!(during, want, "a name appeared while writing");
                w.write_all(&[round; 10]).map_err(|e| Error::io(&path, e))
            })
            .unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), [round; 10]);
            assert_eq!(names(dir.path()), ["out.bin"]);
        }
    }

    #[test]
    fn the_named_fallback_replaces_and_cleans_up() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.bin");
        let write = |bytes: &'static [u8]| {
            named_temporary(&path, dir.path(), &path, None, |w| {
                w.write_all(bytes).map_err(|e| Error::io(&path, e))
            })
        };
        write(b"one").unwrap();
        write(b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        let failed = named_temporary(&path, dir.path(), &path, None, |_| {
            Err(Error::Empty("simulated failure".into()))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(names(dir.path()), ["f.bin"]);
    }
}
