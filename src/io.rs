//! Atomic file output: nothing a user made is left half-written by a crash or
//! an interrupt. Every file is written to a temporary sibling and renamed.

use std::io::Write;
use std::path::{Path, PathBuf};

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
    #[error("{path} exists; pass --force to overwrite it")]
    Exists { path: String },
}

fn tmp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> IoError + '_ {
    move |source| IoError::Write { path: path.display().to_string(), source }
}

/// Writes `bytes` to `path` atomically (temp file in the same folder, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = tmp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(write_err(path))
}

/// Refuses to replace an existing file unless `force`.
pub fn check_overwrite(path: &Path, force: bool) -> Result<(), IoError> {
    if !force && path.exists() {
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
