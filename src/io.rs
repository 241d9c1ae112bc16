//! Atomic file output: nothing a user made is left half-written by a crash or
//! an interrupt, and nothing is replaced that is not a file the user asked
//! to write.
//!
//! - Every file is written to a temporary sibling and renamed over its path,
//!   keeping the old file's permissions. The sibling is named
//!   `.omnikeeper-tmp-PID-N-RANDOM` ([`TEMP_PREFIX`]), a name of fixed
//!   length that no user writes; one left by a killed process is removed by
//!   the next write into its folder, and no other file ever is.
//! - A symbolic link is written through: its target gets the new contents
//!   and the link stays. A FIFO, a device, a folder or a read-only file is
//!   refused, never replaced.
//! - [`check_outputs`] is the one rule every command applies before any work:
//!   outputs in existing folders, no two on one path, none over an input, and
//!   none over an existing file without `--force`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writing an output file failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The file or its temporary sibling could not be written or renamed.
    #[error("cannot write {path}: {source}")]
    Write { path: String, source: std::io::Error },
    /// The image could not be encoded.
    #[error("cannot encode {path}: {source}")]
    Encode { path: String, source: image::ImageError },
    /// The file exists and overwriting was not asked for.
    #[error("output file {path} already exists (use --force to overwrite it)")]
    Exists { path: String },
    /// Two outputs of one command, or an output and an input, name one file.
    #[error("{first} and {second} are the same file {path}: give each output its own path")]
    SamePath { first: String, second: String, path: String },
    /// An output's folder does not exist.
    #[error("cannot write {path}: its folder {folder} does not exist")]
    NoFolder { path: String, folder: String },
    /// The output path is something other than a regular file.
    #[error("cannot write {path}: it is {kind}, not a regular file; give a file path")]
    NotAFile { path: String, kind: &'static str },
    /// The output file is read-only.
    #[error("cannot write {path}: the file is read-only (make it writable, or choose another path)")]
    ReadOnly { path: String },
    /// An input file lies inside a folder the command writes into.
    #[error("{flag} {path} lies inside the output folder {dir}, where it could be overwritten: keep inputs outside it")]
    InputInOutput { flag: String, path: String, dir: String },
    /// An output folder cannot be made.
    #[error("cannot create {path}: {source}")]
    CreateDir { path: String, source: std::io::Error },
    /// An output folder's path names a file.
    #[error("{path} is a file, not a folder: give the output a folder of its own")]
    NotAFolder { path: String },
    /// Another process writes into the folder.
    #[error("{dir} is being written by {holder}: wait for it to finish, or choose another folder")]
    Locked { dir: String, holder: String },
}

/// An exclusive lock on a folder a command writes into, held until it is
/// dropped. It is an OS lock (`flock`) on the folder itself, so no file is
/// added to the folder and the kernel releases it when the process dies.
#[derive(Debug)]
pub struct FolderLock {
    _dir: std::fs::File,
}

/// Makes the output folder `dir` (and its parents) where missing and locks
/// it for this process, or names the process that holds it: every command
/// that writes a folder starts here.
pub fn create_locked_folder(dir: &Path) -> Result<FolderLock, IoError> {
    if dir.exists() && !dir.is_dir() {
        return Err(IoError::NotAFolder { path: dir.display().to_string() });
    }
    std::fs::create_dir_all(dir).map_err(|source| IoError::CreateDir { path: dir.display().to_string(), source })?;
    let f = std::fs::File::open(dir).map_err(write_err(dir))?;
    match f.try_lock() {
        Ok(()) => Ok(FolderLock { _dir: f }),
        Err(std::fs::TryLockError::WouldBlock) => {
            Err(IoError::Locked { dir: dir.display().to_string(), holder: lock_holder(dir) })
        }
        Err(std::fs::TryLockError::Error(e)) => Err(write_err(dir)(e)),
    }
}

/// `another omnikeeper (pid N)`, read from the kernel's lock table where
/// there is one, else `another process`.
fn lock_holder(dir: &Path) -> String {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(meta), Ok(locks)) = (std::fs::metadata(dir), std::fs::read_to_string("/proc/locks")) {
            let inode = format!(":{}", meta.ino());
            // `1: FLOCK  ADVISORY  WRITE 1234 08:01:5678 0 EOF`
            for line in locks.lines() {
                let f: Vec<&str> = line.split_whitespace().collect();
                if f.len() > 5 && f[1] == "FLOCK" && f[5].ends_with(&inode) {
                    return format!("another omnikeeper (pid {})", f[4]);
                }
            }
        }
    }
    "another process".into()
}

/// Where `path` points, for comparing paths: its folder resolved (links and
/// `..` followed) and its file name; `None` when the folder does not exist.
fn resolved(path: &Path) -> Option<PathBuf> {
    let name = path.file_name()?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let full = parent.canonicalize().ok()?.join(name);
    // A link (or an existing file reached another way) resolves to its target.
    Some(full.canonicalize().unwrap_or(full))
}

/// Checks a command's files before any work, so that a bad path costs
/// nothing and no output is written beside a failure: every output's folder
/// exists, and no two of `outputs` (`(flag, path)`) and `inputs` name the
/// same file (an output over an input would destroy it; two outputs on one
/// path would keep only the last).
pub fn check_outputs(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)], force: bool) -> Result<(), IoError> {
    let mut seen: Vec<(&str, PathBuf)> = Vec::new();
    for (flag, p) in inputs {
        if let Some(r) = resolved(p) {
            seen.push((flag, r));
        }
    }
    for (flag, p) in outputs {
        let Some(r) = resolved(p) else {
            let folder = p.parent().map_or_else(|| ".".into(), |f| f.display().to_string());
            return Err(IoError::NoFolder { path: p.display().to_string(), folder });
        };
        if let Some((other, _)) = seen.iter().find(|(_, q)| *q == r) {
            return Err(IoError::SamePath {
                first: other.to_string(),
                second: flag.to_string(),
                path: p.display().to_string(),
            });
        }
        write_target(p)?;
        check_overwrite(p, force)?;
        seen.push((flag, r));
    }
    Ok(())
}

/// Refuses any of `inputs` (`(flag, path)`) that lies inside the output
/// folder `dir` (links followed): a command that writes a folder may write
/// any file in it.
pub fn check_inputs_outside<'a>(
    inputs: impl IntoIterator<Item = (&'a str, &'a Path)>,
    dir: &Path,
) -> Result<(), IoError> {
    let Ok(dir_resolved) = dir.canonicalize() else { return Ok(()) };
    for (flag, p) in inputs {
        if let Some(r) = resolved(p)
            && r.starts_with(&dir_resolved)
        {
            return Err(IoError::InputInOutput {
                flag: flag.to_string(),
                path: p.display().to_string(),
                dir: dir.display().to_string(),
            });
        }
    }
    Ok(())
}

/// Refuses, unless `force`, a folder `dir` that already holds a file that
/// `is_output` names: an earlier run's outputs, which are the user's.
pub fn check_folder_outputs(dir: &Path, is_output: impl Fn(&str) -> bool, force: bool) -> Result<(), IoError> {
    if force {
        return Ok(());
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    let mut found: Vec<PathBuf> =
        entries.flatten().filter(|e| e.file_name().to_str().is_some_and(&is_output)).map(|e| e.path()).collect();
    found.sort();
    match found.first() {
        Some(p) => Err(IoError::Exists { path: p.display().to_string() }),
        None => Ok(()),
    }
}

/// The file a write to `path` replaces: `path`, or a symbolic link's
/// target. Refuses what is not a regular file, and read-only files.
fn write_target(path: &Path) -> Result<PathBuf, IoError> {
    let shown = || path.display().to_string();
    let meta = match std::fs::symlink_metadata(path) {
        Err(_) => return Ok(path.to_path_buf()),
        Ok(m) => m,
    };
    let target = if meta.file_type().is_symlink() {
        let link = std::fs::read_link(path).map_err(write_err(path))?;
        let target = match path.parent() {
            Some(dir) if link.is_relative() => dir.join(link),
            _ => link,
        };
        // A chain of links, or a link to something that is not a file.
        return match std::fs::metadata(&target) {
            Err(_) => Ok(target),
            Ok(m) if m.is_file() && !m.permissions().readonly() => Ok(target.canonicalize().unwrap_or(target)),
            Ok(m) if m.is_file() => Err(IoError::ReadOnly { path: shown() }),
            Ok(m) => Err(IoError::NotAFile { path: shown(), kind: kind_of(&m.file_type()) }),
        };
    } else {
        path.to_path_buf()
    };
    if !meta.is_file() {
        return Err(IoError::NotAFile { path: shown(), kind: kind_of(&meta.file_type()) });
    }
    if meta.permissions().readonly() {
        return Err(IoError::ReadOnly { path: shown() });
    }
    Ok(target)
}

fn kind_of(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() { "a folder" } else { "not a regular file" }
}

/// Removes the temporary files of writes into `dir` that a killed process
/// left (their process id is not alive), once per folder and process.
/// Liveness is read from `/proc`; where there is none, nothing is removed.
fn remove_stale_temps(dir: &Path) {
    use std::sync::Mutex;
    static DONE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
    if !Path::new("/proc/self").exists() {
        return;
    }
    let key = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    {
        let mut done = DONE.lock().unwrap_or_else(|e| e.into_inner());
        if done.contains(&key) {
            return;
        }
        done.push(key.clone());
    }
    let Ok(entries) = std::fs::read_dir(&key) else { return };
    for e in entries.flatten() {
        let name = e.file_name();
        if let Some(pid) = temp_owner(&name.to_string_lossy())
            && pid != std::process::id()
            && !Path::new(&format!("/proc/{pid}")).exists()
        {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The start of every temporary file this program writes, and of no other.
pub const TEMP_PREFIX: &str = ".omnikeeper-tmp-";

/// The process id in a temporary file name of [`tmp_path`]
/// (`.omnikeeper-tmp-PID-N-RANDOM`), if `name` is exactly one.
fn temp_owner(name: &str) -> Option<u32> {
    let mut parts = name.strip_prefix(TEMP_PREFIX)?.split('-');
    let (pid, n, random) = (parts.next()?, parts.next()?, parts.next()?);
    if parts.next().is_some() || random.len() != 16 || !random.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// A fresh temporary sibling of `path`: the process id and a per-process
/// counter keep two writers (threads or processes) of one file apart, a
/// random part keeps the name from any a user chose, and its length does
/// not grow with the file's name (a 255-byte name still has a sibling).
fn tmp_path(path: &Path) -> Result<PathBuf, IoError> {
    use std::hash::{BuildHasher, Hasher};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    if path.file_name().is_none() {
        return Err(write_err(path)(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the output path names no file",
        )));
    }
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    // std's RandomState is seeded randomly per process.
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(n);
    let random = h.finish();
    Ok(path.with_file_name(format!("{TEMP_PREFIX}{}-{n}-{random:016x}", std::process::id())))
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> IoError + '_ {
    move |source| IoError::Write { path: path.display().to_string(), source }
}

/// Writes `bytes` to `path` atomically: a fresh temporary file in the same
/// folder, synced, then renamed over `path`, so a reader sees the old file or
/// the whole new one. The temporary file is removed if any step fails. This
/// is the crate's one atomic writer.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let target = write_target(path)?;
    let tmp = tmp_path(&target)?;
    if let Some(dir) = tmp.parent() {
        remove_stale_temps(if dir.as_os_str().is_empty() { Path::new(".") } else { dir });
    }
    let result = (|| {
        let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        // The replaced file's permissions carry over (a new file gets the umask's).
        if let Ok(m) = std::fs::metadata(&target) {
            f.set_permissions(m.permissions())?;
        }
        drop(f);
        std::fs::rename(&tmp, &target)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(write_err(path))
}

/// Refuses to replace an existing file unless `force`. A symbolic link
/// counts as existing even when it dangles, so it is never written through.
pub fn check_overwrite(path: &Path, force: bool) -> Result<(), IoError> {
    if !force && path.symlink_metadata().is_ok() {
        return Err(IoError::Exists { path: path.display().to_string() });
    }
    Ok(())
}

/// FNV-1a, 64 bit: the checksum of the crate's binary files (Q-tables,
/// checkpoints), to catch damage, not tampering.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Encodes an image as PNG and writes it atomically.
///
/// Compression is chosen for speed: `fdeflate`'s fast mode with every row
/// filtered by "Up" (the difference to the row above), rather than the
/// `image` crate's default adaptive filtering (the best of five filters per
/// row) or its slower deflate levels. The files are somewhat larger and the
/// encoder several times faster, which matters because a dataset's writers
/// share the CPU with a software renderer (docs/speed.md has the figures).
pub fn save_png<P, C>(path: &Path, img: &image::ImageBuffer<P, C>) -> Result<(), IoError>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::{EncodableLayout, ImageEncoder};
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Up)
        .write_image(img.as_raw().as_bytes(), img.width(), img.height(), P::COLOR_TYPE)
        .map_err(|source| IoError::Encode { path: path.display().to_string(), source })?;
    write_atomic(path, &bytes)
}

/// Serialises `value` as pretty JSON and writes it atomically.
pub fn save_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let mut text = serde_json::to_string_pretty(value).expect("labels serialise");
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
