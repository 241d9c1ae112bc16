//! README's "Guarantees", each held against the real binary:
//! outputs never replace what they point at, results are not overwritten
//! without `--force`, `--resume` refuses another run's settings and ends with
//! the bytes of the uninterrupted run wherever it was killed, a checkpoint is
//! one file that resume verifies, the whole scene is checked on load, and
//! messages name what the user wrote. No GPU needed: oracle mode, `calib`
//! and `perceive`.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{fails, omnikeeper};

fn ok(out: &Output) {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

fn fixture() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ball_near.png").display().to_string()
}

fn perceive_mask(mask: &Path, extra: &[&str]) -> Output {
    let image = fixture();
    let mut args = vec!["perceive", image.as_str(), "--mask", mask.to_str().unwrap()];
    args.extend_from_slice(extra);
    omnikeeper(&args)
}

#[cfg(unix)]
#[test]
fn outputs_write_through_links_and_refuse_special_files() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    // A link: the target gets the mask, the link stays a link.
    let target = dir.path().join("target.png");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.path().join("link.png");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    ok(&perceive_mask(&link, &["--force"]));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(image::open(&target).is_ok(), "the link's target holds the new PNG");
    // A FIFO is refused and stays a FIFO.
    let fifo = dir.path().join("fifo.png");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let msg = fails(&perceive_mask(&fifo, &["--force"]));
    assert!(msg.contains("fifo.png") && msg.contains("a FIFO"), "{msg}");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    // A read-only file is refused and unchanged (also for root).
    let ro = dir.path().join("ro.png");
    std::fs::write(&ro, b"keep").unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o444)).unwrap();
    let msg = fails(&perceive_mask(&ro, &["--force"]));
    assert!(msg.contains("read-only"), "{msg}");
    assert_eq!(std::fs::read(&ro).unwrap(), b"keep");
    // A device is refused, never replaced by a file.
    let msg = fails(&perceive_mask(Path::new("/dev/null"), &["--force"]));
    assert!(msg.contains("/dev/null") && msg.contains("a device"), "{msg}");
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    // A replaced file keeps its permissions.
    let private = dir.path().join("private.png");
    std::fs::write(&private, b"x").unwrap();
    std::fs::set_permissions(&private, std::fs::Permissions::from_mode(0o600)).unwrap();
    ok(&perceive_mask(&private, &["--force"]));
    assert_eq!(std::fs::metadata(&private).unwrap().permissions().mode() & 0o777, 0o600);
}

#[test]
fn results_are_not_overwritten_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let mask = dir.path().join("mask.png");
    ok(&perceive_mask(&mask, &[]));
    let before = std::fs::read(&mask).unwrap();
    let msg = fails(&perceive_mask(&mask, &[]));
    assert!(msg.contains("mask.png") && msg.contains("--force"), "{msg}");
    assert_eq!(std::fs::read(&mask).unwrap(), before);
    ok(&perceive_mask(&mask, &["--force"]));
    // calib follows the same rule.
    let calib = dir.path().join("cam.yaml").display().to_string();
    ok(&omnikeeper(&["calib", "--focal", "10", "--format", "opencv", "-o", &calib]));
    assert!(fails(&omnikeeper(&["calib", "--focal", "12", "--format", "opencv", "-o", &calib])).contains("--force"));
    // A finished training run is not replaced by another one.
    let run = dir.path().join("run");
    ok(&train(&run, &["--trials", "20", "--seed", "1"]));
    let q = std::fs::read(run.join("qtable.bin")).unwrap();
    let msg = fails(&train(&run, &["--trials", "20", "--seed", "2"]));
    assert!(msg.contains("holds a run") && msg.contains("--resume") && msg.contains("--force"), "{msg}");
    assert_eq!(std::fs::read(run.join("qtable.bin")).unwrap(), q);
    ok(&train(&run, &["--trials", "20", "--seed", "2", "--force"]));
    assert_ne!(std::fs::read(run.join("qtable.bin")).unwrap(), q);
}

/// `train` in oracle mode into `out` with small defaults, `extra` last.
fn train_cmd(out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_omnikeeper"));
    c.args(["train", "--attention", "on", "--envs", "6", "--eval-trials", "15"]);
    if !extra.contains(&"--obs") {
        c.args(["--obs", "oracle"]);
    }
    c.arg("--out").arg(out).args(extra);
    c
}

fn train(out: &Path, extra: &[&str]) -> Output {
    train_cmd(out, extra).output().unwrap()
}

#[test]
fn resume_refuses_other_settings_naming_the_field_and_both_values() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ok(&train(&run, &["--trials", "30", "--eval-every", "10", "--seed", "3"]));
    let msg = fails(&train(&run, &["--trials", "30", "--eval-every", "10", "--seed", "4", "--resume"]));
    assert!(msg.contains("seed = 3") && msg.contains("this one 4"), "{msg}");
    let msg = fails(&train(&run, &["--trials", "30", "--eval-every", "15", "--seed", "3", "--resume"]));
    assert!(msg.contains("eval_every = 10") && msg.contains("this one 15"), "{msg}");
    let msg = fails(&train(
        &run,
        &["--trials", "30", "--eval-every", "10", "--seed", "3", "--resume", "--obs", "oracle-mask"],
    ));
    assert!(msg.contains("obs") && msg.contains("oracle-mask"), "{msg}");
    let scene = dir.path().join("alpha.toml");
    let text = omni_keeper::scene::DEFAULT_SCENE_TOML.replace("alpha = 0.25", "alpha = 0.5");
    assert_ne!(text, omni_keeper::scene::DEFAULT_SCENE_TOML, "the default scene sets alpha = 0.25");
    std::fs::write(&scene, text).unwrap();
    let msg = fails(&train(
        &run,
        &["--trials", "30", "--eval-every", "10", "--seed", "3", "--resume", "--scene", scene.to_str().unwrap()],
    ));
    assert!(msg.contains("scene.learning.alpha = 0.25") && msg.contains("this one 0.5"), "{msg}");
    // The same settings resume a finished run: nothing to do, a sensible report.
    let out = train(&run, &["--trials", "30", "--eval-every", "10", "--seed", "3", "--resume"]);
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("30 trials") || text.contains("trial 30"), "{text}");
}

/// The files a finished run is judged by (its checkpoint also records the
/// wall time, which differs).
fn results(dir: &Path) -> Vec<(String, Vec<u8>)> {
    ["qtable.bin", "learning_curve.csv", "learning_curve.png"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"))))
        .collect()
}

/// Starts a run, waits until its checkpoint has changed `checkpoints` times
/// (plus `extra` ms), and kills it with `signal`.
fn start_and_kill(out: &Path, args: &[&str], checkpoints: usize, extra_ms: u64, signal: &str) {
    let mut child = train_cmd(out, args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let stamp = || std::fs::metadata(out.join("checkpoint.bin")).and_then(|m| m.modified()).ok();
    let (start, mut last, mut seen) = (Instant::now(), stamp(), 0);
    while seen < checkpoints {
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint after 120 s");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before checkpoint {checkpoints}: lengthen it");
        let now = stamp();
        if now.is_some() && now != last {
            seen += 1;
            last = now;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(extra_ms));
    let _ = Command::new("kill").args([signal, &child.id().to_string()]).status();
    let _ = child.wait();
    // The checkpoint's third line is its JSON header.
    let bytes = std::fs::read(out.join("checkpoint.bin")).unwrap();
    let header = bytes.split(|&b| b == b'\n').nth(2).unwrap();
    let header: serde_json::Value = serde_json::from_slice(header).unwrap();
    assert_eq!(header["progress"]["finished"], false, "killed after the end");
}

#[test]
fn a_run_killed_anywhere_and_resumed_ends_with_the_same_bytes() {
    // Long enough for several checkpoints before the end: one after an
    // evaluation point waits for 20 times the last one's cost.
    let args = ["--trials", "1500", "--eval-every", "50", "--seed", "7"];
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    ok(&train(&whole, &args));
    let expected = results(&whole);
    // SIGKILL between checkpoints (twice in one run), SIGINT (a checkpoint at
    // the stop), at different points.
    for (k, (signal, points)) in [("-KILL", [(1, 0), (2, 7)]), ("-INT", [(1, 3), (3, 0)])].into_iter().enumerate() {
        let run = dir.path().join(format!("run{k}"));
        let mut resume: Vec<&str> = args.to_vec();
        for (i, &(checkpoints, extra)) in points.iter().enumerate() {
            if i > 0 {
                resume.push("--resume");
            }
            start_and_kill(&run, &resume, checkpoints, extra, signal);
            resume.retain(|a| *a != "--resume");
        }
        resume.push("--resume");
        ok(&train(&run, &resume));
        for ((name, want), (_, got)) in expected.iter().zip(results(&run)) {
            assert!(*want == got, "{signal} at {points:?}: {name} differs from the uninterrupted run's");
        }
        // Nothing half-written is left behind.
        let stray: Vec<PathBuf> = std::fs::read_dir(&run)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(omni_keeper::io::TEMP_PREFIX))
            .collect();
        assert!(stray.is_empty(), "{stray:?}");
    }
}

/// With evaluation points far apart a checkpoint still comes every
/// `--checkpoint-every` seconds: a SIGKILL loses at most that, and the
/// resumed run ends with the uninterrupted run's bytes.
#[test]
fn a_run_checkpoints_by_wall_time_between_evaluation_points() {
    let args =
        ["--obs", "oracle-mask", "--trials", "300", "--eval-every", "300", "--seed", "4", "--checkpoint-every", "0.25"];
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    ok(&train(&whole, &args));
    let run = dir.path().join("run");
    // The first checkpoint follows the trial-0 evaluation; the next ones
    // can only be the clock's.
    start_and_kill(&run, &args, 3, 0, "-KILL");
    let bytes = std::fs::read(run.join("checkpoint.bin")).unwrap();
    let header: serde_json::Value = serde_json::from_slice(bytes.split(|&b| b == b'\n').nth(2).unwrap()).unwrap();
    let done = header["progress"]["trials_done"].as_u64().unwrap();
    assert!(done > 0 && header["progress"]["curve"].as_array().unwrap().len() == 1, "{}", header["progress"]);
    let mut resume = args.to_vec();
    resume.push("--resume");
    ok(&train(&run, &resume));
    for ((name, want), (_, got)) in results(&whole).iter().zip(results(&run)) {
        assert!(*want == got, "killed at trial {done}: {name} differs from the uninterrupted run's");
    }
}

#[test]
fn a_damaged_checkpoint_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let args = ["--trials", "40", "--eval-every", "10", "--seed", "5"];
    ok(&train(&run, &args));
    let good = std::fs::read(run.join("checkpoint.bin")).unwrap();
    let mut resume = args.to_vec();
    resume.push("--resume");
    // One flipped bit in the body, then a cut file.
    let mut bad = good.clone();
    let n = bad.len();
    bad[n - 100] ^= 0x10;
    for damaged in [bad, good[..good.len() / 2].to_vec()] {
        std::fs::write(run.join("checkpoint.bin"), &damaged).unwrap();
        let msg = fails(&train(&run, &resume));
        assert!(msg.contains("checkpoint.bin is damaged") && msg.contains("--force"), "{msg}");
    }
    // eval has no --force: its advice is to train the run again.
    let msg = fails(&omnikeeper(&["eval", "--obs", "oracle", "--run", run.to_str().unwrap(), "--trials", "5"]));
    assert!(msg.contains("checkpoint.bin is damaged") && msg.contains("train it again"), "{msg}");
    // Without a checkpoint there is nothing to resume.
    std::fs::remove_file(run.join("checkpoint.bin")).unwrap();
    assert!(fails(&train(&run, &resume)).contains("holds no checkpoint.bin"));
    // A file where the run's folder should be is named as such.
    let file = dir.path().join("notes.txt");
    std::fs::write(&file, "mine").unwrap();
    let msg = fails(&train(&file, &args));
    assert!(msg.contains("a file, not a folder"), "{msg}");
    assert_eq!(std::fs::read(&file).unwrap(), b"mine");
}

/// Counts that size memory are bounded with a message, never an abort.
#[test]
fn counts_that_size_memory_are_bounded() {
    let line = fails(&omnikeeper(&["bench", "--repeats", "18446744073709551615"]));
    assert!(line.contains("--repeats 18446744073709551615 outside 1..=1000"), "{line}");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sv");
    let line = fails(&omnikeeper(&[
        "servo",
        "--robot",
        "0,500,90",
        "--ball",
        "600,1800",
        "--frames",
        "4294967295",
        "--no-frames",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(line.contains("--frames 4294967295 outside 1..=100000"), "{line}");
    assert!(!out.exists());
}

#[test]
fn the_whole_scene_is_checked_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("dt_s = 0.0333", "dt_s = 0.0 #", "sim.dt_s"),
        ("gamma = 0.99", "gamma = 2.0 #", "learning.gamma"),
        ("sectors = 8", "sectors = 0 #", "state.sectors"),
        ("a2_mm2 = 233.3", "a2_mm2 = 1e-6 #", "mirror.a2_mm2"),
        ("height_mm = 250.0", "height_mm = 30.0 #", "mirror.height_mm"),
        ("radius_mm = 100.0", "radius_mm = 5000.0 #", "ball.radius_mm"),
        ("gain_mm_per_px = ", "gain_mm_per_px = 5.0 #", "servo.gain_mm_per_px"),
        // A mirror 100 m up images the whole field into a fraction of a pixel.
        ("height_mm = 250.0", "height_mm = 100000.0 #", "`mirror.height_mm` = 100000: the floor"),
        // Its focus (637 mm) above the goal's roof (600 mm).
        ("height_mm = 250.0", "height_mm = 600.0 #", "`mirror.height_mm` = 600: puts the mirror focus"),
    ];
    let text = omni_keeper::scene::DEFAULT_SCENE_TOML;
    let image = fixture();
    for (k, (from, to, key)) in cases.into_iter().enumerate() {
        assert!(text.contains(from), "the default scene has `{from}`");
        let path = dir.path().join(format!("s{k}.toml"));
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let scene = path.to_str().unwrap();
        let out = dir.path().join(format!("c{k}.yaml"));
        for args in [
            vec!["calib", "--focal", "10", "--format", "opencv", "-o", out.to_str().unwrap(), "--scene", scene],
            vec!["perceive", &image, "--scene", scene],
            vec!["eval", "--policy", "random", "--obs", "oracle", "--trials", "2", "--scene", scene],
            vec!["render", "-o", out.to_str().unwrap(), "--scene", scene],
            vec!["dataset", "--n", "1", "--out", out.to_str().unwrap(), "--scene", scene],
            vec![
                "servo",
                "--robot",
                "0,500,90",
                "--ball",
                "0,1500",
                "--frames",
                "1",
                "--out",
                out.to_str().unwrap(),
                "--scene",
                scene,
            ],
        ] {
            let msg = fails(&omnikeeper(&args));
            assert!(msg.contains(key), "`{to}` in `{}`: {msg}", args[0]);
        }
        assert!(!out.exists(), "nothing written for `{to}`");
    }
}

#[test]
fn a_corrupt_q_table_is_named_without_echoing_its_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let q = dir.path().join("q.bin");
    std::fs::write(&q, [0x89u8, 0x00, 0xff, 0x1b, b'[', b'2', b'J', 0x07, b'\n', 1, 2, 3]).unwrap();
    let msg = fails(&omnikeeper(&["eval", "--obs", "oracle", "--qtable", q.to_str().unwrap(), "--trials", "2"]));
    assert!(msg.contains("not an omni-keeper Q-table") && msg.contains("binary data"), "{msg}");
    assert!(msg.chars().all(|c| !c.is_control()), "{msg:?}");
}

#[test]
fn temp_files_of_killed_writers_are_removed_and_live_ones_kept() {
    let dir = tempfile::tempdir().unwrap();
    // A process id that is not running (above the kernel's pid_max default).
    let dead = dir.path().join(".omnikeeper-tmp-4194999-0-0123456789abcdef");
    // This test process is alive.
    let live = dir.path().join(format!(".omnikeeper-tmp-{}-3-0123456789abcdef", std::process::id()));
    // Files a user wrote, even in the shape of an older program's temp names.
    let users = [".keep.4194999-0.txt", ".my thesis.docx.4000000-2.tmp", ".omnikeeper-tmp-4194999-0-notmine"];
    let users: Vec<PathBuf> = users.iter().map(|n| dir.path().join(n)).collect();
    for p in users.iter().chain([&dead, &live]) {
        std::fs::write(p, b"x").unwrap();
    }
    ok(&perceive_mask(&dir.path().join("mask.png"), &[]));
    assert!(!dead.exists(), "a dead writer's temp file is removed");
    assert!(live.exists());
    for p in &users {
        assert!(p.exists(), "{} was removed", p.display());
    }
    // A legal 255-byte file name is written (its temp sibling's name is short).
    let long = dir.path().join(format!("{}.png", "m".repeat(251)));
    ok(&perceive_mask(&long, &[]));
    assert!(long.exists());
}

/// Two writers in one folder: the second is refused with the first's pid
/// while the first runs, and the first's run is kept whole.
#[test]
fn a_second_writer_into_a_folder_is_refused_with_the_first_ones_pid() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("cc");
    let mut first = train_cmd(&run, &["--trials", "100000000", "--eval-every", "200"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !run.join("run.json").exists() {
        assert!(first.try_wait().unwrap().is_none(), "the first run ended early");
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint after 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    let msg = fails(&train(&run, &["--trials", "40", "--eval-every", "10", "--seed", "1", "--force"]));
    assert!(msg.contains(&format!("pid {}", first.id())) && msg.contains("being written"), "{msg}");
    let _ = Command::new("kill").args(["-INT", &first.id().to_string()]).status();
    let _ = first.wait();
    // Once the first has stopped, the folder is free again.
    ok(&train(&run, &["--trials", "40", "--eval-every", "10", "--seed", "1", "--force"]));
}

/// Every command's inputs are checked against what it may write (links
/// followed), and an earlier run's files in an output folder are kept
/// without `--force`, whichever of them exists.
#[test]
fn no_output_replaces_an_input_or_an_earlier_output_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| dir.path().join(p).display().to_string();
    for sub in ["x", "r", "t", "dd", "sv", "rr"] {
        std::fs::create_dir(d(sub)).unwrap();
    }
    let scene_text = omni_keeper::scene::DEFAULT_SCENE_TOML;
    // servo and replay: any earlier output is the user's.
    std::fs::write(d("x/servo.png"), "mine").unwrap();
    let servo = |out: &str, extra: &[&str]| {
        let mut a = vec!["servo", "--robot", "0,500,90", "--ball", "600,1800", "--frames", "2", "--out", out];
        a.extend(extra);
        omnikeeper(&a)
    };
    let msg = fails(&servo(&d("x"), &[]));
    assert!(msg.contains("servo.png already exists") && msg.contains("--force"), "{msg}");
    assert_eq!(std::fs::read(d("x/servo.png")).unwrap(), b"mine");
    std::fs::write(d("r/frame_0003.png"), "mine").unwrap();
    let msg = fails(&omnikeeper(&["replay", "--qtable", &d("none.bin"), "--out", &d("r")]));
    assert!(msg.contains("frame_0003.png already exists"), "{msg}");
    // An input inside a folder the command writes.
    for (file, args) in [
        ("t/run.json", vec!["train", "--attention", "on", "--obs", "oracle", "--out", &d("t"), "--force"]),
        ("dd/index.csv", vec!["dataset", "--n", "1", "--out", &d("dd")]),
        ("sv/frame_0000.png", vec!["servo", "--robot", "0,500,90", "--ball", "600,1800", "--out", &d("sv")]),
        ("rr/replay.gif", vec!["replay", "--qtable", &d("none.bin"), "--out", &d("rr"), "--force"]),
    ] {
        std::fs::write(d(file), scene_text).unwrap();
        let mut a = args.clone();
        let scene = d(file);
        a.extend(["--scene", scene.as_str()]);
        let msg = fails(&omnikeeper(&a));
        assert!(msg.contains("lies inside the output folder"), "{}: {msg}", args[0]);
        assert_eq!(std::fs::read_to_string(d(file)).unwrap(), scene_text, "{}", args[0]);
    }
    // An output file over an input file, even with --force.
    ok(&train(&dir.path().join("q"), &["--trials", "10", "--eval-every", "10"]));
    let q = d("q/qtable.bin");
    let before = std::fs::read(&q).unwrap();
    let msg =
        fails(&omnikeeper(&["eval", "--obs", "oracle", "--qtable", &q, "--heatmap", &q, "--force", "--trials", "5"]));
    assert!(msg.contains("same file"), "{msg}");
    assert_eq!(std::fs::read(&q).unwrap(), before);
    std::fs::write(d("sc.toml"), scene_text).unwrap();
    let msg = fails(&omnikeeper(&[
        "calib",
        "--focal",
        "10",
        "--format",
        "opencv",
        "-o",
        &d("sc.toml"),
        "--scene",
        &d("sc.toml"),
        "--force",
    ]));
    assert!(msg.contains("same file"), "{msg}");
    let msg =
        fails(&omnikeeper(&["perceive", &fixture(), "--scene", &d("sc.toml"), "--mask", &d("sc.toml"), "--force"]));
    assert!(msg.contains("same file"), "{msg}");
    assert_eq!(std::fs::read_to_string(d("sc.toml")).unwrap(), scene_text);
}
