//! The real binary on bad input: each rejected value exits non-zero with a
//! one-line message naming it, never a panic.

mod common;

use std::path::Path;
use std::process::Command;

use common::{fails, omnikeeper};

fn scene_with(dir: &Path, section: &str, line: &str) -> String {
    let text = omni_keeper::scene::DEFAULT_SCENE_TOML;
    let header = format!("[{section}]\n");
    let at = text.find(&header).expect("section exists") + header.len();
    let key = line.split('=').next().unwrap().trim();
    // Drop the existing line of that key within the section, then add ours.
    let (head, tail) = text.split_at(at);
    let mut lines: Vec<&str> = tail.lines().collect();
    if let Some(k) =
        lines.iter().take_while(|l| !l.starts_with('[')).position(|l| l.split('=').next().unwrap().trim() == key)
    {
        lines.remove(k);
    }
    let body = format!("{head}{line}\n{}\n", lines.join("\n"));
    let path = dir.join(format!("{section}-{key}.toml"));
    std::fs::write(&path, body).unwrap();
    path.display().to_string()
}

#[test]
fn impossible_scene_values_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png").display().to_string();
    for (section, line, key) in [
        ("mirror", "a2_mm2 = -1.0", "mirror.a2_mm2"),
        ("mirror", "b2_mm2 = nan", "mirror.b2_mm2"),
        ("camera", "focal_mm = 55.0", "camera.focal_mm"),
        ("ball", "radius_mm = 0.0", "ball.radius_mm"),
        ("robot", "height_mm = 400.0", "robot.height_mm"),
        ("camera", "supersampling = 0", "camera.supersampling"),
        ("mirror", "colour = 3", "colour"),
    ] {
        let scene = scene_with(dir.path(), section, line);
        let msg = fails(&omnikeeper(&["render", "--scene", &scene, "-o", &out]));
        assert!(msg.contains(key), "`{line}`: {msg}");
    }
    let msg = fails(&omnikeeper(&["render", "--scene", "/no/such/scene.toml", "-o", &out]));
    assert!(msg.contains("/no/such/scene.toml"), "{msg}");
    assert!(!Path::new(&out).exists(), "nothing written on error");
}

#[test]
fn bad_command_line_values_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png").display().to_string();
    let msg = fails(&omnikeeper(&["render", "--focal", "55", "-o", &out]));
    assert!(msg.contains("55") && msg.contains("zoom range"), "{msg}");
    // A ball inside the robot body, and one off the field.
    let msg = fails(&omnikeeper(&["render", "--robot", "0,500,90", "--ball", "100,500", "-o", &out]));
    assert!(msg.contains("overlaps the robot"), "{msg}");
    let msg = fails(&omnikeeper(&["render", "--ball", "9000,100", "-o", &out]));
    assert!(msg.contains("9000") && msg.contains("outside the field"), "{msg}");
    // A command's own settings are named as given, never as the scene key
    // they override, and a number is quoted short.
    for (args, named, not) in [
        (vec!["--size", "1x1"], "--size 1x1: does not suit this scene", "scene key `mirror"),
        (vec!["--size", "16384x16"], "--size 16384x16: does not suit this scene", "panicked"),
        (vec!["--spp", "0"], "--spp 0: must be in 1..=8", "camera.supersampling"),
        (vec!["--noise=-1"], "--noise -1: must be a finite number", "camera.noise_sigma"),
        (vec!["--focal", "1e308"], "--focal 1e308: focal length 1e308 mm outside zoom range", "00000000"),
    ] {
        let mut a = vec!["render", "-o", &out];
        a.extend(&args);
        let msg = fails(&omnikeeper(&a));
        assert!(msg.contains(named) && !msg.contains(not), "{args:?}: {msg}");
    }
    // clap's own errors name the bad value too (exit code 2).
    let o = omnikeeper(&["render", "--ball", "1,x", "-o", &out]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("`x` is not a number"));
}

#[test]
fn unwritable_output_fails_cleanly() {
    if common::gpu().is_none() {
        return;
    }
    let msg = fails(&omnikeeper(&["render", "--size", "80x60", "-o", "/no/such/dir/frame.png"]));
    assert!(msg.contains("/no/such/dir/frame.png"), "{msg}");
}

#[test]
fn render_writes_png_labels_and_mask() {
    if common::gpu().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("f.png");
    let json = dir.path().join("f.json");
    let mask = dir.path().join("m.png");
    let o = omnikeeper(&[
        "render",
        "--size",
        "160x120",
        "--robot",
        "0,600,90",
        "--ball",
        "300,1500",
        "-o",
        png.to_str().unwrap(),
        "--labels",
        json.to_str().unwrap(),
        "--gt-mask",
        mask.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (160, 120));
    let ids = image::open(&mask).unwrap().to_luma8();
    let labels: omni_keeper::labels::FrameLabels =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(labels.ball.visible);
    // The mask's ids are those of the pixel-centre rays also at 2 × 2
    // supersampling, so its ball pixels match the analytic mask's area; the
    // bound is the renderer test's (f32 rounding at the outline).
    let n = ids.pixels().filter(|p| p[0] == omni_keeper::render::object_id::BALL).count() as i64;
    let expected = labels.ball_mask.area_px as i64;
    assert!((n - expected).abs() <= 2 + expected / 50, "ball ids {n} vs analytic {expected}");
}

/// One check, one message for a per-frame focal length, whichever
/// command takes it.
#[test]
fn a_bad_focal_length_reads_the_same_in_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let calib_out = dir.path().join("c.yml").display().to_string();
    let png = dir.path().join("x.png").display().to_string();
    let want = "focal length 55 mm outside zoom range [5, 40] mm";
    for args in [
        vec!["calib", "--focal", "55", "--format", "opencv", "-o", &calib_out],
        vec!["perceive", "--focal", "55", "tests/fixtures/goal_near.png"],
        vec!["render", "--focal", "55", "-o", &png],
    ] {
        let msg = fails(&omnikeeper(&args));
        assert!(msg.ends_with(want), "{args:?}: {msg}");
    }
}

/// Two outputs on one path, an output on the input, an output whose folder
/// does not exist: refused before any work, and nothing is written.
#[test]
fn outputs_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).display().to_string();
    let line = fails(&omnikeeper(&["render", "-o", &d("x.png"), "--labels", &d("x.png")]));
    assert!(line.contains("--output and --labels are the same file"), "{line}");
    assert!(!dir.path().join("x.png").exists());
    // The same file reached through another spelling of its folder.
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let line = fails(&omnikeeper(&["render", "-o", &d("y.png"), "--gt-mask", &d("sub/../y.png")]));
    assert!(line.contains("--output and --gt-mask are the same file"), "{line}");
    let line = fails(&omnikeeper(&["render", "-o", &d("ok.png"), "--labels", "/nonexistent/l.json"]));
    assert!(line.contains("/nonexistent/l.json") && line.contains("does not exist"), "{line}");
    assert!(!dir.path().join("ok.png").exists(), "ok.png written beside a failure");
    // perceive never writes its mask over the image it reads.
    let img = dir.path().join("in.png");
    image::RgbImage::from_pixel(8, 8, image::Rgb([10, 20, 200])).save(&img).unwrap();
    let before = std::fs::read(&img).unwrap();
    let line = fails(&omnikeeper(&["perceive", img.to_str().unwrap(), "--mask", img.to_str().unwrap()]));
    assert!(line.contains("IMAGE and --mask are the same file"), "{line}");
    assert_eq!(std::fs::read(&img).unwrap(), before);
}

/// Counts have documented bounds with a message naming the value.
#[test]
fn counts_outside_their_bounds_are_refused() {
    let line = fails(&omnikeeper(&["eval", "--policy", "random", "--obs", "oracle", "--trials", "0"]));
    assert!(line.contains("--trials 0 outside 1..=1000000"), "{line}");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let line = fails(&omnikeeper(&[
        "train",
        "--attention",
        "on",
        "--obs",
        "oracle",
        "--envs",
        "10000000",
        "--trials",
        "10",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(line.contains("--envs 10000000 outside 1..=65536"), "{line}");
}

/// Ctrl-C, and SIGTERM (what `kill`, systemd, Slurm and Ray send) alike,
/// stop a run after its checkpoint and exit 130 (128 + SIGINT), the shell's
/// convention, not 1 and not a silent death.
#[test]
fn an_interrupted_run_exits_130_with_its_checkpoint() {
    for signal in ["-INT", "-TERM"] {
        interrupt_a_run(signal, "train", &[], "--resume");
    }
    // compare has no --resume: it says to run the same command again.
    interrupt_a_run("-INT", "compare", &[], "run the same compare command again");
    // With --jobs, a SIGTERM to compare alone reaches its train processes.
    interrupt_a_run("-TERM", "compare", &["--jobs", "2"], "run the same compare command again");
}

fn interrupt_a_run(signal: &str, command: &str, extra: &[&str], advice: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_omnikeeper"));
    cmd.args([command, "--obs", "oracle", "--trials", "100000000", "--eval-every", "200", "--eval-trials", "20"]);
    if command == "train" {
        cmd.args(["--attention", "on"]);
    }
    cmd.args(extra);
    let mut child = cmd.arg("--out").arg(&out).stderr(std::process::Stdio::piped()).spawn().unwrap();
    // Wait for the first checkpoint, then interrupt.
    let first = if command == "train" { out.join("run.json") } else { out.join("seed0-attention-off/run.json") };
    let start = std::time::Instant::now();
    while !first.exists() {
        // A run that died says why at once, instead of a two-minute wait.
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
            panic!("train exited ({status}) before its first checkpoint: {stderr}");
        }
        assert!(start.elapsed().as_secs() < 120, "no checkpoint after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let status = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(130), "{signal}: {stderr}");
    assert!(stderr.contains("interrupted") && stderr.contains(advice), "{signal}: {stderr}");
    assert!(first.with_file_name("qtable.bin").exists());
}

/// A reader that leaves (`| head`) ends the program quietly, as it ends
/// `cat` (128 + SIGPIPE, no panic, no message); a full disk is an error line.
#[test]
fn a_closed_or_full_stdout_ends_quietly_or_with_an_error_line() {
    let image = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ball_near.png");
    // A pipe whose reader is gone before the program starts.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let done = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .args(["perceive", "--json"])
        .arg(&image)
        .stdout(writer)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(141), "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .args(["perceive", "--json"])
        .arg(&image)
        .stdout(full)
        .output()
        .unwrap();
    let line = fails(&out);
    assert!(line.contains("writing the output to stdout") && line.contains("No space left"), "{line}");
}

/// run.json records the backend the frames were rendered on (Q-tables differ
/// between Vulkan and GL); the no-adapter hint names OpenGL only where the
/// search left it out. GPU for the first part; skipped without one.
#[test]
fn runs_record_their_backend_and_the_gl_hint_is_given_only_where_gl_was_not_tried() {
    let out = Command::new(env!("CARGO_BIN_EXE_omnikeeper")).arg("info").env("WGPU_BACKEND", "dx12").output().unwrap();
    let line = fails(&out);
    assert!(line.contains("no GPU adapter found") && line.contains("WGPU_BACKEND=gl"), "{line}");
    let Some(ctx) = common::gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = omnikeeper(&[
        "train",
        "--attention",
        "on",
        "--trials",
        "4",
        "--eval-every",
        "4",
        "--eval-trials",
        "4",
        "--envs",
        "4",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["backend"].as_str(), Some(ctx.summary().backend.as_str()), "{info}");
}

/// `compare --jobs 2` trains its runs in two `train` processes at once and
/// gives the bytes of `--jobs 1`: the same Q-tables and curves, and the same
/// comparison. Oracle mode, no GPU.
#[test]
fn compare_with_two_jobs_gives_the_runs_of_one() {
    let dir = tempfile::tempdir().unwrap();
    let run = |jobs: &str| {
        let out = dir.path().join(format!("jobs{jobs}"));
        let o = omnikeeper(&[
            "compare",
            "--obs",
            "oracle",
            "--learners",
            "paper,tiles",
            "--trials",
            "40",
            "--eval-every",
            "20",
            "--eval-trials",
            "10",
            "--envs",
            "4",
            "--seeds",
            "2",
            "--jobs",
            jobs,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "--jobs {jobs}: {}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let (one, two) = (run("1"), run("2"));
    for f in ["compare.csv", "seed0-attention-off/qtable.bin", "seed1-attention-on/qtable.bin"]
        .into_iter()
        .chain(["seed1-tiles-attention-on/learning_curve.csv", "seed0-attention-on/learning_curve.csv"])
    {
        assert_eq!(std::fs::read(one.join(f)).unwrap(), std::fs::read(two.join(f)).unwrap(), "{f}");
    }
    // Each job's output went to its log beside the run.
    assert!(two.join("seed1-tiles-attention-on.log").exists());
    let summary = |d: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
        for l in v["learners"].as_array_mut().unwrap() {
            l["wall_s"] = serde_json::Value::Null;
        }
        v
    };
    assert_eq!(summary(&one), summary(&two));
    let line = fails(&omnikeeper(&["compare", "--obs", "oracle", "--jobs", "0", "--out", "x"]));
    assert!(line.contains("--jobs must be at least 1"), "{line}");
}

/// `perceive --focal` at a focal length the image was not taken at says why
/// the goal-mouth fit is missing (on stderr: the JSON on stdout stays clean).
#[test]
fn perceive_says_why_a_goal_fit_is_missing() {
    let image = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/goal_near.png");
    let run = |focal: &str| {
        let o = omnikeeper(&["perceive", "--json", image.to_str().unwrap(), "--focal", focal]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (json.get("goal_fit").is_some(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (fit, stderr) = run("10");
    assert!(fit && !stderr.contains("no goal-mouth fit"), "{stderr}");
    let (fit, stderr) = run("30");
    assert!(!fit && stderr.contains("no goal-mouth fit at f = 30 mm"), "{stderr}");
}
