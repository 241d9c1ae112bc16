//! Atomic file output: nothing a user made is left half-written by a crash or
//! an interrupt. Every file is written to a temporary sibling and renamed.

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
pub fn check_outputs(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<(), IoError> {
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
        seen.push((flag, r));
    }
    Ok(())
}

/// A fresh temporary sibling of `path`: the process id and a per-process
/// counter keep two writers (threads or processes) of one file apart.
fn tmp_path(path: &Path) -> Result<PathBuf, IoError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        write_err(path)(std::io::Error::new(std::io::ErrorKind::InvalidInput, "the output path names no file"))
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    Ok(path.with_file_name(format!(".{}.{}-{n}.tmp", name.to_string_lossy(), std::process::id())))
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> IoError + '_ {
    move |source| IoError::Write { path: path.display().to_string(), source }
}

/// Writes `bytes` to `path` atomically: a fresh temporary file in the same
/// folder, synced, then renamed over `path`, so a reader sees the old file or
/// the whole new one. The temporary file is removed if any step fails. This
/// is the crate's one atomic writer.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = tmp_path(path)?;
    let result = (|| {
        let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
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

/// Encodes an image as PNG and writes it atomically.
pub fn save_png<P, C>(path: &Path, img: &image::ImageBuffer<P, C>) -> Result<(), IoError>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|source| IoError::Encode { path: path.display().to_string(), source })?;
    write_atomic(path, &bytes)
}

/// Serialises `value` as pretty JSON and writes it atomically.
pub fn save_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let mut text = serde_json::to_string_pretty(value).expect("labels serialise");
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
