//! `omnikeeper dataset`: completeness, the index, resuming (skip complete
//! frames, recreate a deleted one byte for byte), determinism by seed, and the
//! id mask against the analytic ball mask. GPU tests: skipped without an adapter.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::SystemTime;

use omni_keeper::app::dataset::{DatasetError, DatasetLabels, FrameFiles, INDEX_CSV, INDEX_HEADER, SCENE_TOML};
use omni_keeper::app::{AppError, CameraArgs, DatasetArgs, DatasetOutcome, dataset};
use omni_keeper::gpu::GpuContext;
use omni_keeper::render::object_id;

/// `a` with the supersampling and noise overridden.
fn with_camera(mut a: DatasetArgs, spp: Option<u32>, noise: Option<f64>) -> DatasetArgs {
    a.camera.spp = spp;
    a.camera.noise = noise;
    a
}

fn args(out: &Path, n: u32, seed: u64, batch: u32) -> DatasetArgs {
    let camera = CameraArgs { size: Some((160, 120)), ..CameraArgs::default() };
    DatasetArgs { scene: None, n, seed, out: out.to_path_buf(), camera, batch }
}

fn run(ctx: &GpuContext, a: &DatasetArgs) -> DatasetOutcome {
    dataset(ctx, a, &AtomicBool::new(false), false).unwrap()
}

/// Every file in `dir` (name → bytes, modification time).
fn snapshot(dir: &Path) -> BTreeMap<String, (Vec<u8>, SystemTime)> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let bytes = std::fs::read(e.path()).unwrap();
            (e.file_name().into_string().unwrap(), (bytes, e.metadata().unwrap().modified().unwrap()))
        })
        .collect()
}

fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    snapshot(dir).into_iter().map(|(k, (b, _))| (k, b)).collect()
}

fn labels(dir: &Path, k: u32) -> DatasetLabels {
    serde_json::from_str(&std::fs::read_to_string(dir.join(FrameFiles::new(k, Some("yaml")).labels)).unwrap()).unwrap()
}

fn tmp() -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("set");
    (d, p)
}

#[test]
fn dataset_is_complete_indexed_and_resumes() {
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    let n = 6;
    // Batches of 4: one full batch and one partial one.
    let out = run(&ctx, &args(&dir, n, 11, 4));
    assert_eq!(out.rendered, (0..n).collect::<Vec<_>>());
    assert_eq!(out.skipped, 0);
    assert_eq!(out.index, dir.join(INDEX_CSV));

    // Exactly the four files per frame plus the index and the scene: no
    // temporary file left.
    let mut want: Vec<String> = (0..n)
        .flat_map(|k| {
            let f = FrameFiles::new(k, Some("yaml"));
            [f.image, f.mask, f.labels, f.calib.unwrap()]
        })
        .collect();
    want.push(INDEX_CSV.into());
    want.push(SCENE_TOML.into());
    want.sort();
    let before = snapshot(&dir);
    assert_eq!(before.keys().cloned().collect::<Vec<_>>(), want);

    let csv = std::fs::read_to_string(dir.join(INDEX_CSV)).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(INDEX_HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), n as usize, "{csv}");
    for (k, row) in (0..n).zip(&rows) {
        let l = labels(&dir, k);
        let f = FrameFiles::new(k, Some("yaml"));
        assert_eq!(row.len(), INDEX_HEADER.split(',').count());
        assert_eq!(row[0], k.to_string());
        assert_eq!(&row[10..], [f.image.as_str(), &f.mask, &f.labels, f.calib.as_deref().unwrap()]);
        // The index repeats the labels (both print the same f64; serde_json's
        // default parser may be 1 ulp off, hence 1e-12 relative).
        let num = |i: usize| row[i].parse::<f64>().unwrap();
        let same = |a: f64, b: f64| assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} vs {b}");
        same(num(1), l.labels.focal_mm);
        same(num(2), l.labels.robot.x_mm);
        same(num(3), l.labels.robot.y_mm);
        same(num(4), l.labels.robot.heading_deg);
        same(num(5), l.labels.ball_world_mm[0]);
        same(num(6), l.labels.ball_world_mm[1]);
        assert_eq!(row[7], l.labels.ball.visible.to_string());
        assert_eq!(row[8], l.labels.goal.visible.to_string());
        assert_eq!(row[9], l.labels.ball_mask.area_px.to_string());
        // Labels: this frame, the id table, 160x120, a focal length in the zoom range
        // and a docs/design.md §7 start (robot inside the 2287.5 mm start circle, ball on it).
        assert_eq!((l.frame, l.seed, l.labels.width_px, l.labels.height_px), (k, 11, 160, 120));
        assert_eq!(l.object_ids, object_id::NAMES);
        assert_eq!(
            (l.image.as_str(), l.mask.as_str(), l.calib.as_deref()),
            (f.image.as_str(), &*f.mask, f.calib.as_deref())
        );
        assert!((5.0..=40.0).contains(&l.labels.focal_mm));
        let [bx, by] = l.labels.ball_world_mm;
        assert!((bx.hypot(by) - 2287.5).abs() < 1e-6 && by > 0.0, "ball ({bx}, {by})");
        assert!(l.labels.robot.x_mm.hypot(l.labels.robot.y_mm) <= 2287.5);
        // The calibration is the one of this frame's focal length and size.
        let calib = String::from_utf8(before[f.calib.as_ref().unwrap()].0.clone()).unwrap();
        assert!(calib.contains(&format!("focal length f = {} mm", row[1])), "{calib}");
        assert!(calib.contains("image_width: 160\nimage_height: 120\n"));
        let mask = image::load_from_memory(&before[&f.mask].0).unwrap();
        assert_eq!((mask.width(), mask.height()), (160, 120));
        assert!(mask.as_luma8().is_some(), "the mask is 8-bit greyscale");
    }
    // Focal lengths are drawn per frame, not shared.
    let mut focals: Vec<String> = rows.iter().map(|r| r[1].to_string()).collect();
    focals.dedup();
    assert_eq!(focals.len(), n as usize);

    // A rerun skips every frame and rewrites none of their files.
    let again = run(&ctx, &args(&dir, n, 11, 4));
    assert!(again.rendered.is_empty());
    assert_eq!(again.skipped, n);
    let after = snapshot(&dir);
    for (name, (bytes, mtime)) in &before {
        assert_eq!(&after[name].0, bytes, "{name} changed");
        if name != INDEX_CSV {
            assert_eq!(after[name].1, *mtime, "{name} was rewritten");
        }
    }

    // Without frame 3's labels, frame 3 (only) is rendered again, byte for byte,
    // whatever the batch size.
    std::fs::remove_file(dir.join(FrameFiles::new(3, Some("yaml")).labels)).unwrap();
    let again = run(&ctx, &args(&dir, n, 11, 1));
    assert_eq!(again.rendered, vec![3]);
    assert_eq!(again.skipped, n - 1);
    let after = snapshot(&dir);
    assert_eq!(after.keys().collect::<Vec<_>>(), before.keys().collect::<Vec<_>>());
    let f3 = FrameFiles::new(3, Some("yaml"));
    for (name, (bytes, mtime)) in &before {
        assert_eq!(&after[name].0, bytes, "{name} differs after recreating frame 3");
        let of_frame_3 = [&f3.image, &f3.mask, &f3.labels, f3.calib.as_ref().unwrap()].contains(&name);
        if !of_frame_3 && name != INDEX_CSV {
            assert_eq!(after[name].1, *mtime, "{name} was rewritten");
        }
    }

    // Another seed into the same folder is refused, and touches nothing.
    let err = dataset(&ctx, &args(&dir, n, 12, 4), &AtomicBool::new(false), false).unwrap_err();
    assert!(matches!(err, AppError::Dataset(DatasetError::Mismatch { .. })), "{err}");
    assert!(err.to_string().contains("seed 11 (this run: 12)"), "{err}");
    assert_eq!(contents(&dir), after.into_iter().map(|(k, (b, _))| (k, b)).collect());
}

#[test]
fn same_seed_gives_identical_files_whatever_the_count_batch_or_process() {
    let Some(ctx) = common::gpu() else { return };
    let (_k1, d1) = tmp();
    let (_k2, d2) = tmp();
    let (_k3, d3) = tmp();
    // Sensor noise on, so its per-frame seeds are covered too.
    let a = with_camera(args(&d1, 6, 5, 4), None, Some(3.0));
    run(&ctx, &a);
    // The binary, another batch size.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .args(["dataset", "--n", "6", "--seed", "5", "--size", "160x120", "--noise", "3", "--batch", "3", "--out"])
        .arg(&d2)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout);
    assert!(line.contains("6 rendered, 0 already complete"), "{line}");
    let (c1, c2) = (contents(&d1), contents(&d2));
    assert_eq!(c1.keys().collect::<Vec<_>>(), c2.keys().collect::<Vec<_>>());
    for (name, bytes) in &c1 {
        assert!(c2[name] == *bytes, "{name} differs between two runs with the same seed");
    }
    // Fewer frames, one per batch: the same first frames.
    run(&ctx, &with_camera(args(&d3, 3, 5, 1), None, Some(3.0)));
    for (name, bytes) in contents(&d3) {
        if name != INDEX_CSV {
            assert!(c1[&name] == bytes, "{name} depends on --n or --batch");
        }
    }
    // A different seed gives different frames.
    let l = |d: &Path| labels(d, 0).labels.robot;
    let (_k4, d4) = tmp();
    run(&ctx, &args(&d4, 1, 6, 1));
    assert_ne!(l(&d1), l(&d4));
}

#[test]
fn mask_ball_pixels_match_the_analytic_mask_at_one_spp() {
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    let n = 6;
    run(&ctx, &with_camera(args(&dir, n, 3, 6), Some(1), None));
    let mut seen = 0;
    for k in 0..n {
        let l = labels(&dir, k);
        let mask = image::open(dir.join(&l.mask)).unwrap().into_luma8();
        let gpu = mask.pixels().filter(|p| p.0[0] == object_id::BALL).count() as f64;
        let want = l.labels.ball_mask.area_px as f64;
        // Both test the pixel-centre ray against the sphere; the GPU in f32, the
        // labels in f64, so only pixels whose centre is within rounding of the
        // silhouette can differ: 2 % of the area plus 2 px bounds that.
        let tol = 0.02 * want + 2.0;
        println!("frame {k}: f = {:.2} mm, mask {gpu} px, analytic {want} px", l.labels.focal_mm);
        assert!((gpu - want).abs() <= tol, "frame {k}: mask {gpu} px vs analytic {want} px (tolerance {tol})");
        if want >= 10.0 {
            seen += 1;
        }
    }
    // The seed is chosen so that the check is not empty.
    assert!(seen >= 2, "only {seen} frames show the ball; pick another seed");
}

#[test]
fn mask_summaries_are_those_of_the_ray_traced_labels() {
    // The dataset takes the masks' moments from the closed-form oracle; they
    // must be the ray-traced labels' own (area exact, centroids to rounding).
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    let n = 8;
    let a = args(&dir, n, 5, 4);
    run(&ctx, &a);
    let scene = omni_keeper::app::scene_with_camera(None, &a.camera, None).unwrap();
    let field = omni_keeper::sim::Field::new(&scene).unwrap();
    let mut seen = 0;
    for k in 0..n {
        let got = labels(&dir, k).labels;
        let spec = omni_keeper::app::dataset::frame_spec(&field, &scene, a.seed, k).unwrap();
        let want = omni_keeper::labels::frame_labels(&scene, &spec.pose, spec.ball, spec.focal_mm).unwrap();
        for (what, g, w) in [("ball", got.ball_mask, want.ball_mask), ("goal", got.goal_mask, want.goal_mask)] {
            assert_eq!(g.area_px, w.area_px, "frame {k} {what}");
            let d = (g.centroid_u - w.centroid_u).abs() + (g.centroid_v - w.centroid_v).abs();
            assert!(
                d < 1e-9 && (g.centroid_theta_deg - w.centroid_theta_deg).abs() < 1e-7,
                "frame {k} {what}: {g:?} vs {w:?}"
            );
            seen += (w.area_px > 0) as usize;
        }
        assert_eq!(got.ball, want.ball, "frame {k}");
        assert_eq!(got.goal, want.goal, "frame {k}");
    }
    assert!(seen >= n as usize, "only {seen} non-empty masks");
}

#[test]
fn bad_settings_are_rejected_before_rendering() {
    // No GPU needed: setup runs first.
    let (_keep, dir) = tmp();
    for (a, what) in [
        (args(&dir, 0, 1, 1), "--n 0"),
        (args(&dir, 1_000_001, 1, 1), "--n 1000001"),
        (args(&dir, 3, 1, 0), "--batch"),
        (with_camera(args(&dir, 3, 1, 1), Some(0), None), "--spp 0: must be in 1..=8"),
    ] {
        let e = a.setup().err().unwrap_or_else(|| panic!("{what} accepted"));
        assert!(e.to_string().contains(what), "{e}");
    }
    assert!(!dir.exists());
}

#[test]
fn stop_flag_ends_between_batches_with_a_valid_index() {
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    // Set before the first batch: nothing is rendered, the index is written.
    let err = dataset(&ctx, &args(&dir, 4, 1, 2), &AtomicBool::new(true), false).unwrap_err();
    assert!(matches!(err, AppError::Dataset(DatasetError::Interrupted { done: 0, total: 4, .. })), "{err}");
    assert_eq!(std::fs::read_to_string(dir.join(INDEX_CSV)).unwrap(), format!("{INDEX_HEADER}\n"));
    // The index and the scene the folder is made with.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
    // The same command finishes the job.
    assert_eq!(run(&ctx, &args(&dir, 4, 1, 2)).rendered, vec![0, 1, 2, 3]);
}

#[test]
fn damaged_frames_are_rendered_again_on_resume() {
    // A frame whose four files exist is not necessarily
    // intact. Each kind of damage, one frame each, is found and repaired to
    // the very bytes of the first run; intact frames are not touched.
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    let n = 5;
    let a = args(&dir, n, 9, 5);
    run(&ctx, &a);
    let before = snapshot(&dir);
    let f = |k: u32| FrameFiles::new(k, Some("yaml"));
    let path = |name: &str| dir.join(name);
    // 0: the image cut to half its length (a full disk, a copy stopped short).
    let img = std::fs::read(path(&f(0).image)).unwrap();
    std::fs::write(path(&f(0).image), &img[..img.len() / 2]).unwrap();
    // 1: one byte of the mask flipped, the length unchanged.
    let mut mask = std::fs::read(path(&f(1).mask)).unwrap();
    let mid = mask.len() / 2;
    mask[mid] ^= 0x40;
    std::fs::write(path(&f(1).mask), &mask).unwrap();
    // 3: the labels truncated (no longer JSON).
    let json = std::fs::read(path(&f(3).labels)).unwrap();
    std::fs::write(path(&f(3).labels), &json[..json.len() / 3]).unwrap();
    // 4: the calibration emptied.
    std::fs::write(path(f(4).calib.as_deref().unwrap()), b"").unwrap();
    let again = run(&ctx, &args(&dir, n, 9, 2));
    assert_eq!(again.damaged, vec![0, 1, 3, 4]);
    assert_eq!(again.rendered, vec![0, 1, 3, 4]);
    assert_eq!(again.skipped, 1);
    let after = snapshot(&dir);
    assert_eq!(after.keys().collect::<Vec<_>>(), before.keys().collect::<Vec<_>>());
    for (name, (bytes, mtime)) in &before {
        assert!(after[name].0 == *bytes, "{name} differs after the repair");
        if name.starts_with("frame_000002") {
            assert_eq!(after[name].1, *mtime, "{name} of the intact frame 2 was rewritten");
        }
    }
    // Every frame now verifies: a third run renders nothing.
    let third = run(&ctx, &a);
    assert!(third.rendered.is_empty() && third.damaged.is_empty(), "{:?}", third.rendered);
    // The labels record each file's length and CRC-32 as it stands.
    let l = labels(&dir, 2);
    let names: Vec<&str> = l.files.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names, [f(2).image.as_str(), &f(2).mask, f(2).calib.as_deref().unwrap()]);
    for d in &l.files {
        assert_eq!(d.bytes, before[&d.name].0.len() as u64, "{}", d.name);
    }
}

/// Stopped in the middle of a run (the flag set once the first frame stands):
/// the index lists exactly the complete frames, though it is rewritten only
/// now and then while the frames are written, and the rerun finishes the job.
#[test]
fn stop_in_mid_run_leaves_an_index_of_exactly_the_complete_frames() {
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    let n = 400;
    let stop = AtomicBool::new(false);
    let first = dir.join(FrameFiles::new(0, Some("yaml")).labels);
    let err = std::thread::scope(|sc| {
        sc.spawn(|| {
            while !first.exists() {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        });
        dataset(&ctx, &args(&dir, n, 3, 2), &stop, false).unwrap_err()
    });
    let AppError::Dataset(DatasetError::Interrupted { done, total, .. }) = err else { panic!("{err}") };
    assert_eq!(total, n);
    assert!(done > 0 && done < n, "stopped after {done} of {n} frames");
    let complete: Vec<u32> = (0..n).filter(|&k| FrameFiles::new(k, Some("yaml")).complete(&dir)).collect();
    assert_eq!(complete.len() as u32, done);
    let csv = std::fs::read_to_string(dir.join(INDEX_CSV)).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(INDEX_HEADER));
    let listed: Vec<u32> = lines.map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    assert_eq!(listed, complete);
    assert_eq!(run(&ctx, &args(&dir, n, 3, 2)).rendered.len() as u32, n - done);
}

/// A folder made with one scene is not continued with another: the first
/// differing key is named with both values, and no frame is added.
#[test]
fn a_folder_made_with_another_scene_is_refused_naming_the_key() {
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    run(&ctx, &args(&dir, 2, 1, 2));
    let before = contents(&dir);
    let scene = dir.parent().unwrap().join("ambient.toml");
    let text = omni_keeper::scene::DEFAULT_SCENE_TOML.replace("ambient = 0.45", "ambient = 0.5");
    assert_ne!(text, omni_keeper::scene::DEFAULT_SCENE_TOML, "the default scene sets ambient = 0.45");
    std::fs::write(&scene, text).unwrap();
    let mut other = args(&dir, 4, 1, 2);
    other.scene = Some(scene);
    let e = dataset(&ctx, &other, &AtomicBool::new(false), false).unwrap_err().to_string();
    assert!(e.contains("another scene: light.ambient = 0.45 there, 0.5 in this run"), "{e}");
    assert_eq!(contents(&dir), before);
}

/// A frame that cannot be written fails the command, but every frame that
/// stands is in the index, and the error says how many were kept.
#[test]
fn a_failed_frame_leaves_the_others_indexed_and_says_what_was_kept() {
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    std::fs::create_dir_all(&dir).unwrap();
    // Frame 3's image path is a folder: its write fails.
    std::fs::create_dir(dir.join(FrameFiles::new(3, Some("yaml")).image)).unwrap();
    let e = dataset(&ctx, &args(&dir, 6, 1, 2), &AtomicBool::new(false), false).unwrap_err().to_string();
    assert!(e.contains("5 of 6 frames are complete, listed in") && e.contains("rerun"), "{e}");
    let csv = std::fs::read_to_string(dir.join(INDEX_CSV)).unwrap();
    let frames: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(frames.len(), 5, "{csv}");
    assert!(!csv.lines().skip(1).any(|l| l.starts_with("3,")), "{csv}");
}

/// A frame's file replaced by a link to another frame's is not written
/// through: the link goes, the frame is rendered again, and the other
/// frame's file is untouched.
#[cfg(unix)]
#[test]
fn a_frame_file_that_is_a_link_is_replaced_not_written_through() {
    let Some(ctx) = common::gpu() else { return };
    let (_keep, dir) = tmp();
    run(&ctx, &args(&dir, 8, 1, 4));
    let before = contents(&dir);
    let (six, seven) = (FrameFiles::new(6, Some("yaml")).image, FrameFiles::new(7, Some("yaml")).image);
    std::fs::remove_file(dir.join(&six)).unwrap();
    std::os::unix::fs::symlink(&seven, dir.join(&six)).unwrap();
    let again = run(&ctx, &args(&dir, 8, 1, 4));
    assert_eq!(again.rendered, vec![6]);
    assert!(!std::fs::symlink_metadata(dir.join(&six)).unwrap().file_type().is_symlink());
    assert_eq!(contents(&dir), before, "frame 6 as it was, frame 7 untouched");
}
