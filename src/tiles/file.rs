//! Saving and loading a [`TileKeeper`].
//!
//! # File format (version 1)
//!
//! ```text
//! omni-keeper tiles v1\n                        magic line
//! {"config":{...},"attention":true,...}\n       one-line JSON header
//! n_weights little-endian f32                   w[tile · 9 + action]
//! ```
//!
//! The header holds the [`TileConfig`] (so the coder is rebuilt exactly),
//! `attention` (the camera mode it was trained with), `trials`, `n_weights`
//! and `checksum`, the FNV-1a 64-bit hash of the weight bytes as 16 hex
//! digits. Written with [`crate::io::write_atomic`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::scene::Scene;
use crate::tiles::{TileConfig, TileError, TileKeeper};

/// The magic first line (without its newline).
pub const TILES_MAGIC: &str = "omni-keeper tiles v1";

/// What can go wrong with a keeper file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// Reading failed (or the file is missing).
    #[error("tile keeper file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] crate::io::IoError),
    /// Not a tile keeper file of this version.
    #[error(
        "{path} is not an omni-keeper tile keeper file of version 1 (first line {found:?}); train one with --learner tiles"
    )]
    BadMagic { path: String, found: String },
    /// The header is missing or not valid.
    #[error("tile keeper file {path}: bad header: {message}")]
    BadHeader { path: String, message: String },
    /// Size or checksum do not match the header, or a weight is not finite.
    #[error("tile keeper file {path} is corrupt: {message}")]
    Corrupt { path: String, message: String },
}

/// What a saved keeper was trained for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TileMeta {
    /// Whether it was trained with attention control (the zoom servo).
    pub attention: bool,
    /// Trials it was trained on.
    pub trials: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    config: TileConfig,
    #[serde(flatten)]
    meta: TileMeta,
    n_weights: usize,
    checksum: String,
}

/// FNV-1a, 64 bit.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Writes `keeper` with `meta` to `path` atomically.
pub fn save(path: &Path, keeper: &TileKeeper, meta: &TileMeta) -> Result<(), FileError> {
    let values: Vec<u8> = keeper.weights().iter().flat_map(|w| w.to_le_bytes()).collect();
    let header = Header {
        config: keeper.config().clone(),
        meta: meta.clone(),
        n_weights: keeper.weights().len(),
        checksum: format!("{:016x}", fnv1a64(&values)),
    };
    let json = serde_json::to_string(&header).expect("header serializes");
    let bytes = [TILES_MAGIC.as_bytes(), b"\n", json.as_bytes(), b"\n", &values].concat();
    Ok(crate::io::write_atomic(path, &bytes)?)
}

/// Reads a keeper written by [`save`], checking magic, header, size and
/// checksum; its cues are read with `scene`'s camera.
pub fn load(path: &Path, scene: &Scene) -> Result<(TileKeeper, TileMeta), TileError> {
    let p = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| FileError::Io { path: p.clone(), source })?;
    let line_end = |from: usize| bytes[from..].iter().position(|&b| b == b'\n').map(|i| from + i);
    let magic_end = line_end(0).unwrap_or(bytes.len().min(64));
    if &bytes[..magic_end] != TILES_MAGIC.as_bytes() || magic_end == bytes.len() {
        let found = String::from_utf8_lossy(&bytes[..magic_end.min(64)]).into_owned();
        return Err(FileError::BadMagic { path: p, found }.into());
    }
    let h_start = magic_end + 1;
    let bad_header = |message: String| FileError::BadHeader { path: p.clone(), message };
    let h_end = line_end(h_start).ok_or_else(|| bad_header("no end of header line".into()))?;
    let header: Header = serde_json::from_slice(&bytes[h_start..h_end]).map_err(|e| bad_header(e.to_string()))?;
    let data = &bytes[h_end + 1..];
    let corrupt = |message: String| FileError::Corrupt { path: p.clone(), message };
    if header.n_weights.checked_mul(4) != Some(data.len()) {
        return Err(
            corrupt(format!("{} weight bytes, header says {} weights × 4", data.len(), header.n_weights)).into()
        );
    }
    let sum = format!("{:016x}", fnv1a64(data));
    if sum != header.checksum {
        return Err(corrupt(format!("checksum {sum}, header says {}", header.checksum)).into());
    }
    let weights: Vec<f32> = data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect();
    if let Some(i) = weights.iter().position(|w| !w.is_finite()) {
        return Err(corrupt(format!("weight {i} is {}", weights[i])).into());
    }
    Ok((TileKeeper::with_weights(header.config, scene, weights)?, header.meta))
}
