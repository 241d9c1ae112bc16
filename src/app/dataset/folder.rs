//! A dataset folder's own files: each frame's labels and the digests they
//! record, the four file names of a frame, the scene the folder was made
//! with, and the paced rewrites of `index.csv`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{DatasetError, INDEX_CSV, INDEX_HEADER, SCENE_TOML};
use crate::app::AppError;
use crate::calib::CalibFormat;
use crate::labels::FrameLabels;
use crate::render::FrameSpec;
use crate::scene::Scene;

/// The labels file `frame_NNNNNN.json`: the frame's settings and files, the id
/// table of its mask, and (flattened in) its analytic labels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetLabels {
    /// Frame index.
    pub frame: u32,
    /// The dataset seed.
    pub seed: u64,
    /// Seed of this frame's sensor noise.
    pub noise_seed: u32,
    /// Supersamples per pixel along each axis.
    pub supersampling: u32,
    /// Sensor noise σ (8-bit levels).
    pub noise_sigma: f64,
    /// RGB frame (file name in the folder).
    pub image: String,
    /// Object-id mask (file name in the folder).
    pub mask: String,
    /// The calibration at `focal_mm` (file name in the folder): OpenCV's
    /// of a mirror camera with an exact unified model, a calibrated
    /// camera's in its own file's format; none for the others
    /// (docs/design.md §10, §11).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calib: Option<String>,
    /// Name of each mask value: pixel value `v` is object `object_ids[v]`.
    pub object_ids: Vec<String>,
    /// Length and CRC-32 of the image, mask and calibration files, as
    /// written; a resumed run verifies them. Empty in files of older
    /// versions, whose frames are then rendered again.
    #[serde(default)]
    pub files: Vec<FileDigest>,
    #[serde(flatten)]
    pub labels: FrameLabels,
}

/// What a labels file records of one of its frame's files.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileDigest {
    /// File name in the folder.
    pub name: String,
    /// Length (bytes).
    pub bytes: u64,
    /// CRC-32 (IEEE) of the whole file.
    pub crc32: u32,
}

impl FileDigest {
    /// The digest of `dir/name` as it is on disk now.
    pub(super) fn of(dir: &Path, name: &str) -> std::io::Result<Self> {
        let data = std::fs::read(dir.join(name))?;
        Ok(Self { name: name.to_string(), bytes: data.len() as u64, crc32: crc32fast::hash(&data) })
    }
}

/// File names of frame `k`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameFiles {
    pub image: String,
    pub mask: String,
    pub labels: String,
    /// The calibration file, where the camera has an exact central model.
    pub calib: Option<String>,
}

/// A calibration file's extension in a dataset, by its format.
pub fn calib_extension(format: CalibFormat) -> &'static str {
    if format == CalibFormat::OcamCalib { "txt" } else { "yaml" }
}

impl FrameFiles {
    /// The names of frame `k`, with a calibration file of extension `calib`
    /// (`yaml`, `txt`) where there is one.
    pub fn new(k: u32, calib: Option<&str>) -> Self {
        let stem = format!("frame_{k:06}");
        Self {
            image: format!("{stem}.png"),
            mask: format!("{stem}_mask.png"),
            labels: format!("{stem}.json"),
            calib: calib.map(|ext| format!("{stem}_calib.{ext}")),
        }
    }

    /// The names of frame `k` as its labels recorded them.
    pub fn recorded(k: u32, l: &DatasetLabels) -> Self {
        Self::new(k, l.calib.as_deref().and_then(|n| n.rsplit_once('.')).map(|(_, ext)| ext))
    }

    /// Whether all its files exist in `dir` as regular files, not links
    /// (not whether they are intact: see [`intact`]).
    pub fn complete(&self, dir: &Path) -> bool {
        self.all().iter().all(|f| std::fs::symlink_metadata(dir.join(f)).is_ok_and(|m| m.is_file()))
    }

    /// Removes those of the four that are symbolic links: a frame's files
    /// are its own, and a write would go through a link into another file
    /// (another frame's, say).
    pub(super) fn unlink(&self, dir: &Path) -> Result<(), DatasetError> {
        for f in self.all() {
            let p = dir.join(f);
            if std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_symlink()) {
                std::fs::remove_file(&p)
                    .map_err(|source| DatasetError::Remove { path: p.display().to_string(), source })?;
            }
        }
        Ok(())
    }

    fn all(&self) -> Vec<&str> {
        let mut v = self.data();
        v.push(&self.labels);
        v
    }

    /// The image, mask and calibration names, in the order of
    /// [`DatasetLabels::files`].
    pub(super) fn data(&self) -> Vec<&str> {
        let mut v = vec![self.image.as_str(), self.mask.as_str()];
        v.extend(self.calib.as_deref());
        v
    }
}

/// Whether frame `k`'s image, mask and calibration in `dir` are the files
/// its labels `l` recorded: same names, lengths and CRC-32s. A file that
/// cannot be read counts as damaged.
pub fn intact(dir: &Path, k: u32, l: &DatasetLabels) -> bool {
    let names = FrameFiles::recorded(k, l);
    let names = names.data();
    l.files.len() == names.len()
        && l.files
            .iter()
            .zip(names)
            .all(|(d, name)| d.name == name && FileDigest::of(dir, name).is_ok_and(|now| now == *d))
}

/// Why a kept frame's labels disagree with what this run would make, if they do.
/// Records the scene in a new dataset folder, or refuses one made with
/// another scene, naming the first key that differs and both values.
pub(super) fn check_same_scene(dir: &Path, scene: &Scene) -> Result<(), AppError> {
    let path = dir.join(SCENE_TOML);
    let text = toml::to_string(scene).expect("a scene serialises");
    let saved = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(crate::io::write_atomic(&path, text.as_bytes())?);
        }
        Err(e) => return Err(DatasetError::Read { path: path.display().to_string(), reason: e.to_string() }.into()),
    };
    if saved == text {
        return Ok(());
    }
    let other =
        |what: String| DatasetError::OtherScene { dir: dir.display().to_string(), what, scene_file: SCENE_TOML };
    let (Ok(a), Ok(b)) = (toml::from_str::<toml::Table>(&saved), toml::from_str::<toml::Table>(&text)) else {
        return Err(other("a scene this run cannot read".into()).into());
    };
    // The first `[section] key` whose value differs.
    let what = a
        .iter()
        .chain(b.iter().filter(|(k, _)| !a.contains_key(*k)))
        .find_map(|(section, _)| {
            let (x, y) = (a.get(section), b.get(section));
            let keys = |t: Option<&toml::Value>| t.and_then(toml::Value::as_table).cloned().unwrap_or_default();
            let (kx, ky) = (keys(x), keys(y));
            kx.keys().chain(ky.keys()).find(|k| kx.get(*k) != ky.get(*k)).map(|k| {
                let show = |v: Option<&toml::Value>| v.map_or("nothing".into(), ToString::to_string);
                format!("another scene: {section}.{k} = {} there, {} in this run", show(kx.get(k)), show(ky.get(k)))
            })
        })
        .unwrap_or_else(|| "another scene".into());
    Err(other(what).into())
}

pub(super) fn mismatch(l: &DatasetLabels, k: u32, seed: u64, scene: &Scene, spec: &FrameSpec) -> Option<String> {
    let f = &l.labels;
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs()));
    let c = &scene.camera;
    if l.frame != k {
        Some(format!("frame index {} (expected {k})", l.frame))
    } else if l.seed != seed {
        Some(format!("seed {} (this run: {seed})", l.seed))
    } else if (f.width_px, f.height_px) != (c.width_px, c.height_px) {
        Some(format!("size {}x{} (this run: {}x{})", f.width_px, f.height_px, c.width_px, c.height_px))
    } else if l.supersampling != c.supersampling {
        Some(format!("--spp {} (this run: {})", l.supersampling, c.supersampling))
    } else if !near(l.noise_sigma, c.noise_sigma) {
        Some(format!("--noise {} (this run: {})", l.noise_sigma, c.noise_sigma))
    } else if !(near(f.focal_mm, spec.focal_mm)
        && near(f.robot.x_mm, spec.pose.x)
        && near(f.robot.y_mm, spec.pose.y)
        && near(f.robot.heading_deg, spec.pose.heading.to_degrees())
        && near(f.ball_world_mm[0], spec.ball[0])
        && near(f.ball_world_mm[1], spec.ball[1])
        && l.noise_seed == spec.noise_seed)
    {
        Some("another start or focal length (another scene?)".into())
    } else {
        None
    }
}

/// A kept frame's labels: `Ok(None)` when the file is damaged (not UTF-8 or
/// not the labels' JSON), so that the frame is rendered again; an error when
/// it cannot be read at all.
pub(super) fn read_labels(path: &Path) -> Result<Option<DatasetLabels>, DatasetError> {
    let err = |reason: String| DatasetError::Read { path: path.display().to_string(), reason };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    Ok(std::str::from_utf8(&bytes).ok().and_then(|text| serde_json::from_str(text).ok()))
}

/// When `index.csv` is rewritten during a run. A rewrite costs time linear
/// in the rows it holds, so a rewrite after every batch would make the
/// command quadratic in `--n` (in render-thread time and in bytes written).
/// Rewrites during a run are therefore at least [`IndexPace::MIN_GAP`] apart
/// and at least [`IndexPace::COST_FACTOR`] times the last one's duration
/// apart, which holds their cost to a small fixed share of the run at any
/// `--n` (docs/speed.md has the figures).
#[derive(Debug)]
pub(super) struct IndexPace {
    next: std::time::Instant,
}

impl IndexPace {
    /// Least time between two rewrites during a run.
    const MIN_GAP: std::time::Duration = std::time::Duration::from_secs(1);
    /// Least time between two rewrites, in durations of the last one.
    const COST_FACTOR: u32 = 20;

    /// A pace whose first rewrite is due at once.
    pub(super) fn new() -> Self {
        Self { next: std::time::Instant::now() }
    }

    /// Whether a rewrite is due at `now`.
    fn due(&self, now: std::time::Instant) -> bool {
        now >= self.next
    }

    /// Records a rewrite that ended at `end` after taking `took`.
    fn wrote(&mut self, end: std::time::Instant, took: std::time::Duration) {
        self.next = end + Self::MIN_GAP.max(took * Self::COST_FACTOR);
    }

    /// Rewrites the index if one is due (`force`: in any case).
    pub(super) fn write(&mut self, dir: &Path, rows: &[Option<String>], force: bool) -> Result<(), AppError> {
        let start = std::time::Instant::now();
        if force || self.due(start) {
            write_index(dir, rows)?;
            let end = std::time::Instant::now();
            self.wrote(end, end - start);
        }
        Ok(())
    }
}

fn write_index(dir: &Path, rows: &[Option<String>]) -> Result<(), AppError> {
    let mut text = String::from(INDEX_HEADER);
    text.push('\n');
    for r in rows.iter().flatten() {
        text.push_str(r);
        text.push('\n');
    }
    crate::io::write_atomic(&dir.join(INDEX_CSV), text.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    /// The rewrite rule: due at once, then not before a second has passed
    /// nor before 20 durations of the last rewrite have.
    #[test]
    fn index_rewrites_are_paced_by_time_and_by_their_own_cost() {
        let t0 = Instant::now();
        let mut pace = IndexPace::new();
        assert!(pace.due(Instant::now()));
        pace.wrote(t0, Duration::from_millis(5));
        assert!(!pace.due(t0 + Duration::from_millis(999)));
        assert!(pace.due(t0 + Duration::from_secs(1)));
        // A slow rewrite (a large index) spaces the next ones out.
        pace.wrote(t0, Duration::from_millis(200));
        assert!(!pace.due(t0 + Duration::from_millis(3999)));
        assert!(pace.due(t0 + Duration::from_secs(4)));
    }
}
