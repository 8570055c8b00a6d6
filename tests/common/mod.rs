//! Helpers the integration tests share: the release binary run in a folder, under a memory cap
//! and a time limit where asked, and files written for it.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// The crate's root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The penplot binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_penplot")
}

/// Runs penplot with `args` in `dir`.
pub fn run(args: &[&str], dir: &Path) -> Output {
    Command::new(bin()).args(args).current_dir(dir).stdin(Stdio::null()).output().expect("spawn penplot")
}

/// What a capped run ended with.
pub struct Outcome {
    /// The exit code (`None`: killed by a signal, the time limit's included).
    pub code: Option<i32>,
    /// Standard error.
    pub stderr: String,
    /// Standard output.
    pub stdout: String,
}

/// Runs penplot with `args` in `dir` under a 3 GB address-space cap (the shell's `ulimit -v`),
/// killing it after `limit`: a case that hangs fails instead of holding the suite.
pub fn run_capped(args: &[&str], dir: &Path, limit: Duration) -> Outcome {
    let child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 3000000 && exec \"$0\" \"$@\"")
        .arg(bin())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn penplot");
    let pid = child.id();
    let (done, waited) = mpsc::channel::<()>();
    // A watchdog, not a synchronisation: it only acts on a case that hangs.
    let dog = std::thread::spawn(move || {
        if waited.recv_timeout(limit).is_err() {
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
        }
    });
    let out = child.wait_with_output().expect("wait for penplot");
    let _ = done.send(());
    let _ = dog.join();
    Outcome {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
    }
}

/// Writes `data` to `dir/name`.
pub fn write(dir: &Path, name: &str, data: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, data).expect("write a test file");
    p
}

/// Waits until `path` exists while `child` runs (polling the file system: the event is the file's
/// appearance, with a minute's limit for a child that never makes it).
pub fn wait_for_file(path: &Path, child: &mut std::process::Child) {
    let limit = std::time::Instant::now() + Duration::from_secs(60);
    while !path.exists() {
        if let Some(status) = child.try_wait().expect("poll the child") {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut e, &mut err);
            }
            panic!("the process ended ({status}) before {} appeared: {err}", path.display());
        }
        assert!(std::time::Instant::now() < limit, "{} never appeared", path.display());
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Renders the demo scene for `device` into `dir`: the file and its text.
pub fn demo_gcode(dir: &Path, device: &str) -> (PathBuf, String) {
    let out = dir.join("demo.gcode");
    let o = Command::new(bin())
        .args(["render", root().join("examples/demo.toml").to_str().unwrap(), "--device", device, "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "render: {}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    (out, text)
}

/// The polylines of an SVG sheet, as their `points`.
pub fn polylines(svg: &str) -> Vec<String> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|p| p.split("points=\"").nth(1).and_then(|q| q.split('"').next()).map(str::to_string))
        .collect()
}

/// The sheet `gcode` itself draws on `device`'s first paper, as the simulators write theirs.
pub fn expected_sheet(gcode: &str, device: &str) -> String {
    let profile = penplot::profile::Profile::find(device).unwrap();
    let paper = profile.paper(None).unwrap();
    let page = penplot::geom::PageSize::new(paper.size_mm[0], paper.size_mm[1]);
    let map = penplot::profile::PlotterMap::new(&profile, paper, page);
    let d = penplot::session::drawn_sheet(&profile, &map, page, gcode.as_bytes());
    penplot::output::write_svg(&d, false)
}
