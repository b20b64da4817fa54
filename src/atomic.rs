//! File output, and the reads that go with it. Every file `met` writes goes through
//! [`write_with`], which follows these rules:
//!
//! * A new path or a regular file is replaced atomically: a temporary file in the same folder
//!   is written, flushed to disk and renamed over the destination, so a run killed half-way
//!   leaves the old file or the new one, never a half-written one. The new file gets the mode
//!   of the file it replaces, else 0666 less the umask (like any other program's output).
//! * A symbolic link stays a link: the file it points to is replaced (a dangling link's
//!   target is created).
//! * An existing file that is not a regular file (`/dev/null`, a FIFO, a terminal) is written
//!   through in place; there is nothing to rename over it. A directory is refused.
//! * A file this process read as an input ([`note_input`]: meshes, bundles, model files) is
//!   never overwritten once [`protect_inputs`] is on (the binary turns it on), so
//!   `met predict x.obj -o x.obj` is refused instead of losing the mesh.
//!
//! Temporary files are named `.met-tmp-*`; [`remove_stale_temps`] clears those a killed run
//! left behind.

use crate::error::{Error, Result};
use crate::limits::MAX_HEADER_BYTES;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Prefix of every temporary file and directory.
pub const TEMP_PREFIX: &str = ".met-tmp-";

/// Identity of a file: device and inode where there are such, else the canonical path.
#[derive(Debug, Clone, PartialEq, Eq)]
enum FileId {
    #[cfg(unix)]
    Inode(u64, u64),
    #[cfg(not(unix))]
    Path(PathBuf),
}

fn file_id(path: &Path) -> Option<FileId> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let m = std::fs::metadata(path).ok()?;
        Some(FileId::Inode(m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        std::fs::canonicalize(path).ok().map(FileId::Path)
    }
}

/// Files read as inputs by this process: where each was read, and what file it was.
static INPUTS: Mutex<Vec<(PathBuf, FileId)>> = Mutex::new(Vec::new());
/// Whether [`note_input`] records anything: the binary turns it on for its one command; a
/// long-lived library user (a test harness) may well rewrite what it read earlier.
static PROTECT_INPUTS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// From now on, files read as inputs ([`note_input`]) are never overwritten by this process.
pub fn protect_inputs() {
    PROTECT_INPUTS.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// Record that `path` is an input of this run: once [`protect_inputs`] is on, [`write_with`]
/// refuses to overwrite it.
pub fn note_input(path: &Path) {
    if !PROTECT_INPUTS.load(std::sync::atomic::Ordering::Relaxed) {
        return;
    }
    if let Some(id) = file_id(path) {
        let mut inputs = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
        if !inputs.iter().any(|(_, i)| *i == id) {
            inputs.push((path.to_path_buf(), id));
        }
    }
}

/// Whether `path` is a noted input that still exists where it was read (an inode number can
/// be reused once its file is deleted, so the identity alone is not enough).
fn is_input(path: &Path) -> bool {
    let Some(id) = file_id(path) else {
        return false;
    };
    let inputs = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
    inputs
        .iter()
        .any(|(p, i)| *i == id && file_id(p).as_ref() == Some(i))
}

/// Refuse two outputs of one command that name the same file (directly or through links).
pub fn check_distinct(outputs: &[&Path]) -> Result<()> {
    for (i, a) in outputs.iter().enumerate() {
        for b in &outputs[..i] {
            let same = match (file_id(a), file_id(b)) {
                (Some(x), Some(y)) => x == y,
                _ => resolve_links(a)? == resolve_links(b)?,
            };
            if same {
                return Err(Error::input(
                    a,
                    format!(
                        "is also the output {}; give each output its own path",
                        b.display()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The path `path` finally names once symbolic links are followed (the last one may dangle).
fn resolve_links(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p).map_err(|e| Error::io(&p, e))?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(Error::input(path, "too many levels of symbolic links"))
}

/// Write `path` by the rules of this module; `fill` receives a buffered writer.
pub fn write_with(path: &Path, fill: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    let dest = resolve_links(path)?;
    match std::fs::metadata(&dest) {
        Ok(m) if m.is_dir() => Err(Error::input(path, "is a directory, not a file")),
        Ok(_) if is_input(&dest) => Err(Error::input(
            path,
            "is an input of this command; refusing to overwrite it",
        )),
        Ok(m) if !m.is_file() => write_through(path, &dest, fill),
        Ok(m) => replace(path, &dest, Some(m.permissions()), fill),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => replace(path, &dest, None, fill),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// Write into an existing non-regular file (device, FIFO) in place.
fn write_through(
    path: &Path,
    dest: &Path,
    fill: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(dest)
        .map_err(|e| Error::io(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    fill(&mut w)?;
    w.flush().map_err(|e| Error::io(path, e))
}

/// Temp file + fsync + rename over `dest`, with `mode` (else 0666 less the umask).
fn replace(
    path: &Path,
    dest: &Path,
    mode: Option<std::fs::Permissions>,
    fill: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    let dir = match dest.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(TEMP_PREFIX);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // open(2) takes the umask off this mode.
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder.tempfile_in(dir).map_err(|e| Error::io(dir, e))?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file());
        fill(&mut w)?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    if let Some(mode) = mode {
        tmp.as_file()
            .set_permissions(mode)
            .map_err(|e| Error::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    tmp.persist(dest).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}

/// Write `bytes` to `path` (see [`write_with`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_with(path, |w| w.write_all(bytes).map_err(|e| Error::io(path, e)))
}

/// Serialise `value` as pretty JSON to `path` (see [`write_with`]).
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| Error::input(path, e))?;
    write_bytes(path, &bytes)
}

/// Largest JSON file read (configs, manifests, state, label lists).
pub const MAX_JSON_BYTES: u64 = 1 << 30;

/// Read at most `limit` bytes of `path`, refusing a longer file (or stream) instead of
/// reading it all: a file named by mistake (a disk image, `/dev/zero`) costs no memory.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::input(path, "is a directory, not a file"));
    }
    let too_big = || {
        Error::input(
            path,
            format!(
                "larger than the {} limit for this kind of file",
                bytes_text(limit)
            ),
        )
    };
    if meta.len() > limit {
        return Err(too_big());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(too_big());
    }
    Ok(bytes)
}

/// Read a safetensors file header first: its 8-byte length, then the JSON header (at most
/// [`MAX_HEADER_BYTES`]), whose tensor offsets give the file's size; that size must be at most
/// `limit` and, for a regular file, its real length. Only then is the data read, so neither a
/// huge file nor an endless stream is read to find out that it is not what was asked for.
/// `what` names the kind of file in errors ("met bundle").
pub fn read_safetensors(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>> {
    let bad = |msg: String| Error::input(path, format!("not a valid {what}: {msg}"));
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::input(path, "is a directory, not a file"));
    }
    let mut len = [0u8; 8];
    file.read_exact(&mut len)
        .map_err(|_| bad("shorter than its 8-byte header length".into()))?;
    let n = u64::from_le_bytes(len);
    if n > MAX_HEADER_BYTES {
        return Err(bad(format!(
            "header length {n} is over the {} limit",
            bytes_text(MAX_HEADER_BYTES)
        )));
    }
    let mut bytes = len.to_vec();
    (&mut file)
        .take(n)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 != 8 + n {
        return Err(bad("truncated header".into()));
    }
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..])
        .map_err(|e| bad(format!("header is not JSON: {}", crate::error::one_line(e))))?;
    let data_len = header
        .as_object()
        .into_iter()
        .flat_map(|o| o.values())
        .filter_map(|t| t.get("data_offsets")?.get(1)?.as_u64())
        .max()
        .unwrap_or(0);
    let total = (8 + n).saturating_add(data_len);
    if total > limit {
        return Err(Error::input(
            path,
            format!(
                "{total} bytes; the largest file of this kind accepted is {}",
                bytes_text(limit)
            ),
        ));
    }
    if meta.is_file() && meta.len() != total {
        return Err(bad(format!(
            "the file has {} bytes but its header describes {total}",
            meta.len()
        )));
    }
    bytes.reserve_exact(data_len as usize);
    file.take(data_len)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if (bytes.len() as u64) < total {
        return Err(bad("truncated data".into()));
    }
    Ok(bytes)
}

/// `n` bytes in the largest binary unit that divides it.
pub fn bytes_text(n: u64) -> String {
    match n {
        n if n >= 1 << 30 && n.is_multiple_of(1 << 30) => format!("{} GiB", n >> 30),
        n if n >= 1 << 20 && n.is_multiple_of(1 << 20) => format!("{} MiB", n >> 20),
        n => format!("{n} bytes"),
    }
}

/// Read and parse a JSON file; `what` names the kind of file in errors ("model config").
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let bytes = read_limited(path, MAX_JSON_BYTES)?;
    serde_json::from_slice(&bytes).map_err(|e| {
        let msg = crate::error::one_line(e);
        Error::input(path, format!("not a valid {what}: {msg}"))
    })
}

/// Remove the `.met-tmp-*` files and folders a killed run left in `dir` (a missing `dir` is
/// fine). Only for folders one command owns while it runs (prep's output, a run folder).
pub fn remove_stale_temps(dir: &Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for entry in entries.flatten() {
        if !entry.file_name().to_string_lossy().starts_with(TEMP_PREFIX) {
            continue;
        }
        let p = entry.path();
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        let r = if is_dir {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
        r.map_err(|e| Error::io(&p, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_and_leaves_no_temp_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_bytes(&p, b"one").unwrap();
        write_bytes(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn failed_fill_keeps_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_bytes(&p, b"old").unwrap();
        let r = write_with(&p, |w| {
            w.write_all(b"partial").unwrap();
            Err(Error::invalid("killed"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn links_stay_links_devices_are_written_through_inputs_are_kept() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("target.txt");
        std::fs::write(&target, b"old").unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o640)).unwrap();
        let link = dir.path().join("link.txt");
        std::os::unix::fs::symlink("target.txt", &link).unwrap();
        write_bytes(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        let mode = std::fs::metadata(&target).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o640, "mode of the replaced file kept");
        // A dangling link creates its target.
        let dangling = dir.path().join("dangling");
        std::os::unix::fs::symlink("made.txt", &dangling).unwrap();
        write_bytes(&dangling, b"x").unwrap();
        assert_eq!(std::fs::read(dir.path().join("made.txt")).unwrap(), b"x");
        // A device stays a device.
        write_bytes(Path::new("/dev/null"), b"gone").unwrap();
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
        // A directory is refused. (Inputs: tests/hostile.rs, in a process of their own, as
        // protect_inputs is process-wide.)
        let e = write_bytes(dir.path(), b"x").unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        assert!(check_distinct(&[&target, &link]).is_err());
        assert!(check_distinct(&[&target, &dir.path().join("other")]).is_ok());
    }

    #[cfg(unix)]
    #[test]
    fn new_files_follow_the_umask() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("new.json");
        write_json(&p, &[1, 2]).unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        // The same mode as any file this process creates (0666 less the umask), not the
        // temporary file's private 0600.
        let plain = dir.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        let want = std::fs::metadata(&plain).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, want, "{mode:o} vs {want:o}");
        assert_eq!(read_json::<Vec<i32>>(&p, "list").unwrap(), vec![1, 2]);
    }

    #[test]
    fn limited_reads_refuse_long_files_and_streams() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big");
        std::fs::write(&p, vec![0u8; 100]).unwrap();
        assert_eq!(read_limited(&p, 100).unwrap().len(), 100);
        let e = read_limited(&p, 99).unwrap_err().to_string();
        assert!(e.contains("larger than the 99 bytes limit"), "{e}");
        #[cfg(unix)]
        assert!(read_limited(Path::new("/dev/zero"), 1 << 20).is_err());
    }

    #[test]
    fn stale_temps_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(".met-tmp-abc"), b"x").unwrap();
        std::fs::create_dir(dir.path().join(".met-tmp-dir")).unwrap();
        std::fs::write(dir.path().join("keep"), b"x").unwrap();
        remove_stale_temps(dir.path()).unwrap();
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }
}
