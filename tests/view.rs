//! `penplot view`: the real binary serving the viewer on the loopback interface, read over HTTP
//! and — where Chromium is installed (`.ci/run` installs it; Debian: `apt-get install chromium`) —
//! in a real headless browser, whose screenshots are checked against the PNG preview. Every test
//! waits on events (a line the server prints, a response, a browser's exit), never on time.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A running `penplot view`, killed when dropped.
struct View {
    child: Child,
    url: String,
    stderr: std::process::ChildStderr,
}

impl Drop for View {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `penplot view ARGS --no-open` (on a port the system picks unless ARGS say) and waits for
/// the address it prints.
fn view(args: &[&str], cwd: &Path) -> View {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_penplot"));
    cmd.arg("view").args(args).arg("--no-open");
    if !args.contains(&"--listen") {
        cmd.args(["--listen", "127.0.0.1:0"]);
    }
    let mut child = cmd.current_dir(cwd).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let stderr = child.stderr.take().unwrap();
    assert!(line.starts_with("http://127.0.0.1:"), "the address, first: {line:?}");
    View { child, url: line.trim().to_string(), stderr }
}

/// `GET path` from the viewer: (status, body).
fn get(url: &str, path: &str) -> (u16, String) {
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    let mut s = TcpStream::connect(host).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n").unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let (head, body) = text.split_once("\r\n\r\n").unwrap();
    let status = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (status, body.to_string())
}

/// A raw request `head` (its request line and headers, without the blank line) to the viewer:
/// (status, body).
fn raw(url: &str, head: &str) -> (u16, String) {
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    let mut s = TcpStream::connect(host).unwrap();
    write!(s, "{head}\r\nConnection: close\r\n\r\n").unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let (head, body) = text.split_once("\r\n\r\n").unwrap();
    (head.split_whitespace().nth(1).unwrap().parse().unwrap(), body.to_string())
}

/// The session's token, as the page the viewer serves holds it.
fn token(url: &str) -> String {
    let page = get(url, "/").1;
    let needle = "name=\"penplot-token\" content=\"";
    let at = page.find(needle).unwrap() + needle.len();
    page[at..at + page[at..].find('"').unwrap()].to_string()
}

/// `POST /control?do=what` as the viewer's own page sends it, with the token: the live state.
fn control(url: &str, what: &str) -> serde_json::Value {
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    let head = format!(
        "POST /control?do={what} HTTP/1.1\r\nHost: {host}\r\nOrigin: http://{host}\r\nX-Penplot-Token: {}\r\nContent-Length: 0",
        token(url)
    );
    let (status, body) = raw(url, &head);
    assert_eq!(status, 200, "{body}");
    json(&body)
}

fn json(s: &str) -> serde_json::Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("{e}: {}", &s[..s.len().min(300)]))
}

/// The pen-down length of the drawing as the page gets it, summed here from its coordinates.
fn drawn_mm(d: &serde_json::Value) -> f64 {
    let mut total = 0.0;
    for l in d["layers"].as_array().unwrap() {
        for p in l["paths"].as_array().unwrap() {
            let v: Vec<f64> = p.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            total += v
                .chunks(2)
                .zip(v.chunks(2).skip(1))
                .map(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]))
                .sum::<f64>();
        }
    }
    total
}

fn stats(input: &str, extra: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["stats", input, "--json"])
        .args(extra)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    json(&String::from_utf8_lossy(&out.stdout))
}

#[test]
fn the_page_gets_the_drawing_the_pipeline_makes_with_the_options_it_asks_for() {
    let v = view(&["examples/demo.toml"], &root());
    let (status, page) = get(&v.url, "/");
    assert_eq!(status, 200);
    assert!(
        page.contains("<canvas") && !page.contains("http://") && !page.contains("https://"),
        "no network"
    );
    let d = json(&get(&v.url, "/drawing.json?ready=1").1);
    let s = stats("examples/demo.toml", &[]);
    assert_eq!(d["stats"]["paths"], s["paths"]);
    let layers = d["layers"].as_array().unwrap();
    assert_eq!(layers.iter().map(|l| l["pen"].as_u64().unwrap()).collect::<Vec<_>>(), [1, 2, 3]);
    let strokes: u64 = layers.iter().map(|l| l["strokes"].as_u64().unwrap()).sum();
    assert_eq!(strokes, s["paths"].as_u64().unwrap());
    // The coordinates the page draws add up to the pen-down length `stats` reports (to the
    // micrometre the JSON rounds to).
    let down = s["pen_down_mm"].as_f64().unwrap();
    assert!(
        (drawn_mm(&d) - down).abs() < 1e-3 * s["segments"].as_f64().unwrap(),
        "{} vs {down}",
        drawn_mm(&d)
    );
    // Live options: a device (its paper's hard-clip area and plot time), no optimisation.
    let d = json(&get(&v.url, "/drawing.json?ready=1&device=hp7475a&optimize=0").1);
    let s = stats("examples/demo.toml", &["--device", "hp7475a", "--no-optimize"]);
    assert_eq!(d["device"], "hp7475a");
    assert_eq!(d["clip"].as_array().unwrap().len(), 4);
    assert!((d["stats"]["plot_time_s"].as_f64().unwrap() - s["plot_time_s"].as_f64().unwrap()).abs() < 1e-9);
    assert!((drawn_mm(&d) - s["pen_down_mm"].as_f64().unwrap()).abs() < 1e-3 * 431.0);
    assert!((d["stats"]["pen_up_mm"].as_f64().unwrap() - s["pen_up_mm"].as_f64().unwrap()).abs() < 1e-9);
    // --fit onto the device's paper: the page is the paper (A4), the drawing within its plottable
    // area (the hard-clip box), nothing beyond it.
    let d = json(&get(&v.url, "/drawing.json?ready=1&device=hp7475a&fit=1").1);
    let (page, clip) = (&d["page"], &d["clip"]);
    assert_eq!(page, &serde_json::json!([297.0, 210.0]), "{page} {clip}");
    assert_eq!(d["outside"], 0, "{clip}");
    let c: Vec<f64> = clip.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    for layer in d["layers"].as_array().unwrap() {
        for path in layer["paths"].as_array().unwrap() {
            let xy: Vec<f64> = path.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            for p in xy.chunks(2) {
                assert!(
                    p[0] >= c[0] - 1e-3 && p[0] <= c[2] + 1e-3 && p[1] >= c[1] - 1e-3 && p[1] <= c[3] + 1e-3,
                    "{p:?} {clip}"
                );
            }
        }
    }
    // A bad option is said, with the last good drawing kept.
    let d = json(&get(&v.url, "/drawing.json?ready=1&tolerance=-1").1);
    assert!(d["error"].as_str().unwrap().contains("tolerance"), "{d}");
    assert!(d["layers"].is_array());
    assert_eq!(get(&v.url, "/nothing").0, 404);
}

#[test]
fn a_taken_port_moves_to_the_next_and_says_so_and_only_loopback_is_served() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let listen = format!("127.0.0.1:{port}");
    let mut v = view(&["examples/demo.toml", "--listen", &listen], &root());
    assert!(!v.url.contains(&format!(":{port}/")), "{}", v.url);
    assert_eq!(get(&v.url, "/version").0, 200);
    let mut line = String::new();
    BufReader::new(&mut v.stderr).read_line(&mut line).unwrap();
    assert!(line.contains(&format!("port {port} is taken")), "{line}");
    // Not loopback: refused, exit 2, one line.
    let out = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["view", "examples/demo.toml", "--no-open", "--listen", "0.0.0.0:0"])
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("127.0.0.1"), "{err}");
}

#[test]
fn an_input_that_turns_invalid_or_vanishes_keeps_the_last_drawing_and_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let svg = tmp.path().join("edit.svg");
    let good = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="50mm" viewBox="0 0 100 50"><path d="M10 10 L90 10" stroke="black"/></svg>"#;
    std::fs::write(&svg, good).unwrap();
    let v = view(&["edit.svg"], tmp.path());
    let first = json(&get(&v.url, "/drawing.json?ready=1").1);
    assert!((drawn_mm(&first) - 80.0).abs() < 1e-6);
    let v0 = json(&get(&v.url, "/version").1)["version"].clone();
    // An editor saves a longer line: a new version, the new drawing.
    std::fs::write(&svg, good.replace("L90 10", "L90 40")).unwrap();
    assert_ne!(json(&get(&v.url, "/version").1)["version"], v0);
    let second = json(&get(&v.url, "/drawing.json?ready=1").1);
    assert!((drawn_mm(&second) - 80f64.hypot(30.0)).abs() < 1e-6);
    // Half-written: the error, and the last good drawing.
    std::fs::write(&svg, "<svg xmlns=").unwrap();
    let bad = json(&get(&v.url, "/drawing.json?ready=1").1);
    assert!(bad["error"].as_str().unwrap().contains("edit.svg"), "{bad}");
    assert!((drawn_mm(&bad) - 80f64.hypot(30.0)).abs() < 1e-6);
    // Gone: the same.
    std::fs::remove_file(&svg).unwrap();
    let gone = json(&get(&v.url, "/drawing.json?ready=1").1);
    assert!(gone["error"].is_string() && gone["layers"].is_array(), "{gone}");
    assert!(json(&get(&v.url, "/version").1)["error"].is_string());
}

// In a real browser.

fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"]
        .iter()
        .flat_map(|n| std::env::split_paths(&path).map(move |d| d.join(n)))
        .find(|p| p.is_file())
}

/// Chromium, for the tests that need it (ignored unless asked for: asked for without it, they fail
/// and say why).
macro_rules! chromium_or_skip {
    () => {
        chromium().expect("this test needs Chromium (Debian: apt-get install chromium)")
    };
}

const W: u32 = 1000;
const H: u32 = 720;

/// Headless Chromium's screenshot of `url` at W × H, once the page's script has run.
fn screenshot(chrome: &Path, url: &str, out: &Path) -> tiny_skia::Pixmap {
    let status = Command::new(chrome)
        .args([
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
        ])
        .arg(format!("--window-size={W},{H}"))
        .arg("--virtual-time-budget=8000")
        .arg(format!("--screenshot={}", out.display()))
        .arg(url)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "chromium ran");
    tiny_skia::Pixmap::load_png(out).unwrap()
}

/// The pixels whose colour `keep` takes: their count and box.
fn pixels(p: &tiny_skia::Pixmap, keep: impl Fn([u8; 3]) -> bool) -> (usize, [f64; 4]) {
    let (mut n, mut b) = (0, [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY]);
    for y in 0..p.height() {
        for x in 0..p.width() {
            let c = p.pixel(x, y).unwrap().demultiply();
            if keep([c.red(), c.green(), c.blue()]) {
                n += 1;
                b = [
                    b[0].min(x as f64),
                    b[1].min(y as f64),
                    b[2].max(x as f64 + 1.0),
                    b[3].max(y as f64 + 1.0),
                ];
            }
        }
    }
    (n, b)
}

/// Ink (the darkest channel below 200, on white) that `keep` takes: its count and box.
fn ink(p: &tiny_skia::Pixmap, keep: impl Fn([u8; 3]) -> bool) -> (usize, [f64; 4]) {
    pixels(p, |c| c.iter().min().copied().unwrap_or(255) < 200 && keep(c))
}

#[test]
#[ignore = "needs Chromium (Debian: apt-get install chromium); .ci/run installs it and runs the ignored tests"]
fn in_a_browser_the_drawing_lands_where_the_preview_puts_it_and_layers_and_the_scrubber_work() {
    let chrome = chromium_or_skip!();
    let tmp = tempfile::tempdir().unwrap();
    let corpus = root().join("../shared/corpus/svg/vpype/benchmark/multi_skull.svg");
    let input = if corpus.is_file() { corpus } else { root().join("examples/demo.toml") };
    let input = input.to_str().unwrap();
    let v = view(&[input], &root());
    let page = json(&get(&v.url, "/drawing.json?ready=1").1);
    let (pw, ph) = (page["page"][0].as_f64().unwrap(), page["page"][1].as_f64().unwrap());
    let shot = screenshot(&chrome, &format!("{}?embed=1&travel=0", v.url), &tmp.path().join("all.png"));
    // The sheet is the white on the grey: its box in pixels is the page, pw × ph mm.
    let sheet = ink(&shot, |_| true).1;
    let (_, white) = pixels(&shot, |c| c == [255, 255, 255]);
    let s = (white[2] - white[0]) / pw;
    assert!(((white[3] - white[1]) / ph - s).abs() < 0.02 * s, "the sheet keeps its proportions: {white:?}");
    assert!(sheet[0] >= white[0] && sheet[2] <= white[2], "the ink is on the sheet");
    let (ox, oy) = (white[0], white[1]);
    let (n_all, b) = ink(&shot, |_| true);
    assert!(n_all > 1000, "the drawing appears: {n_all} ink pixels");
    let seen = [(b[0] - ox) / s, (b[1] - oy) / s, (b[2] - ox) / s, (b[3] - oy) / s];
    // The PNG preview at 96 dpi: its ink's box in page millimetres.
    let png = tmp.path().join("preview.png");
    let out = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["preview", input, "-o", png.to_str().unwrap(), "--dpi", "96"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (_, pb) = ink(&tiny_skia::Pixmap::load_png(&png).unwrap(), |_| true);
    let mm = 25.4 / 96.0;
    let want = [pb[0] * mm, pb[1] * mm, pb[2] * mm, pb[3] * mm];
    for k in 0..4 {
        assert!(
            (seen[k] - want[k]).abs() < 1.0,
            "ink box {seen:?} mm in the viewer, {want:?} mm in the preview"
        );
    }
    // The scrubber at 50 %: about half the ink.
    let half =
        screenshot(&chrome, &format!("{}?embed=1&travel=0&t=0.5", v.url), &tmp.path().join("half.png"));
    let (n_half, _) = ink(&half, |_| true);
    let share = n_half as f64 / n_all as f64;
    assert!((0.3..0.7).contains(&share), "half the pen-down length shows {share:.2} of the ink");
    println!("viewer: ink box {seen:.1?} mm (preview {want:.1?}); at 50 % {share:.2} of the ink");
}

#[test]
#[ignore = "needs Chromium (Debian: apt-get install chromium); .ci/run installs it and runs the ignored tests"]
fn in_a_browser_a_layer_toggle_removes_its_strokes() {
    let chrome = chromium_or_skip!();
    let tmp = tempfile::tempdir().unwrap();
    let v = view(&["examples/demo.toml"], &root());
    // Pen 2 is drawn in #d62728.
    let red = |c: [u8; 3]| c[0] > 170 && c[1] < 110 && c[2] < 110;
    let all = screenshot(&chrome, &format!("{}?embed=1&travel=0", v.url), &tmp.path().join("all.png"));
    let hidden =
        screenshot(&chrome, &format!("{}?embed=1&travel=0&hide=2", v.url), &tmp.path().join("hide.png"));
    let (red_all, _) = ink(&all, red);
    let (red_hidden, _) = ink(&hidden, red);
    let (n_all, _) = ink(&all, |_| true);
    let (n_hidden, _) = ink(&hidden, |_| true);
    assert!(red_all > 500, "pen 2 drawn: {red_all}");
    assert_eq!(red_hidden, 0, "pen 2 hidden");
    assert!(n_hidden + red_all / 2 < n_all, "the rest stays: {n_hidden} of {n_all}");
}

#[test]
#[ignore = "needs Chromium (Debian: apt-get install chromium); .ci/run installs it and runs the ignored tests"]
fn in_a_browser_a_million_segments_draw_and_the_frame_time_is_measured() {
    let chrome = chromium_or_skip!();
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("hilbert.toml"),
        "[page]\nsize = \"a4\"\n\n[[fractal]]\ntype = \"hilbert\"\ndepth = 10\nsize = 180\n",
    )
    .unwrap();
    let t0 = std::time::Instant::now();
    let v = view(&["hilbert.toml", "--no-optimize"], tmp.path());
    let d = get(&v.url, "/drawing.json?ready=1").1;
    let served = t0.elapsed().as_secs_f64();
    let segments = json(&d)["stats"]["segments"].as_u64().unwrap();
    assert!(segments >= 1_000_000, "{segments}");
    // On the real clock (no virtual time): the page reports its frame time, and the test waits
    // for that report.
    let mut browser = Command::new(&chrome)
        .args(["--headless=new", "--no-sandbox", "--disable-gpu", "--force-device-scale-factor=1"])
        .arg(format!("--window-size={W},{H}"))
        .arg(format!("--user-data-dir={}", tmp.path().join("profile").display()))
        .arg(format!("{}?embed=1&bench=1", v.url))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let report = json(&get(&v.url, "/report/wait").1);
    let _ = browser.kill();
    let _ = browser.wait();
    assert_eq!(report["segments"].as_u64(), Some(segments), "{report}");
    let frame = report["frame_ms"].as_f64().unwrap();
    assert!(frame > 0.0, "{report}");
    println!(
        "{segments} segments: started and served in {served:.2} s; a whole frame drawn in {frame:.1} ms (headless Chromium, software, {}x{} px)",
        report["width"], report["height"]
    );
}

#[test]
#[ignore = "needs ../shared/corpus (the project's shared folder beside the clone); .ci/run runs it"]
fn random_lines_10k_opens_quickly() {
    let corpus = root().join("../shared/corpus/svg/bench/random_lines_10k.svg");
    assert!(corpus.is_file(), "this test needs {}", corpus.display());
    let t0 = std::time::Instant::now();
    let v = view(&[corpus.to_str().unwrap()], &root());
    // The page's first request: the drawing at once, in input order, its order under way.
    let (status, body) = get(&v.url, "/drawing.json");
    let secs = t0.elapsed().as_secs_f64();
    assert_eq!(status, 200);
    let s = stats(corpus.to_str().unwrap(), &[]);
    let first = json(&body);
    let pending = first["ordering"] == "pending";
    let unordered = stats(corpus.to_str().unwrap(), &["--no-optimize"]);
    assert_eq!(&first["stats"]["paths"], if pending { &unordered["paths"] } else { &s["paths"] });
    // Then the plotting order: the same strokes, the travel of the optimised plot.
    let ordered = json(&get(&v.url, "/drawing.json?ready=1").1);
    assert_eq!(ordered["stats"]["paths"], s["paths"]);
    assert!(ordered["ordering"].is_null());
    assert!(
        (ordered["stats"]["pen_up_mm"].as_f64().unwrap() - s["pen_up_mm"].as_f64().unwrap()).abs() < 1e-6
    );
    println!(
        "random_lines_10k.svg: the viewer started and served the drawing in {secs:.2} s ({})",
        if pending { "its plotting order in the background" } else { "ordered" }
    );
}

/// Starts `penplot plot examples/demo.toml --device hp7475a --simulate out.svg ARGS --view` in
/// `cwd` and waits for the page's address it prints.
fn plot_view(args: &[&str], cwd: &Path) -> (Child, String) {
    let demo = root().join("examples/demo.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["plot", demo.to_str().unwrap(), "--device", "hp7475a", "--simulate", "out.svg"])
        .args(args)
        .args(["--view", "--no-open", "--listen", "127.0.0.1:0"])
        .current_dir(cwd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut url = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut url).unwrap();
    let url = url.trim().to_string();
    assert!(url.starts_with("http://127.0.0.1:"), "{url}");
    (child, url)
}

/// `penplot plot … --simulate … --view`: the page's live state follows the simulated plot to its
/// end, the strokes drawn never going back.
#[test]
fn plot_view_follows_a_simulated_plot_to_the_end() {
    let tmp = tempfile::tempdir().unwrap();
    let (mut child, url) = plot_view(&["--speed", "20"], tmp.path());
    let strokes = json(&get(&url, "/drawing.json?ready=1").1)["stats"]["paths"].as_u64().unwrap();
    let (mut seen, mut after, mut ended) = (Vec::new(), 0u64, None);
    // Each answer comes once more is drawn, or at the end; the server goes with the process.
    while ended.is_none() {
        let host = url.trim_start_matches("http://").trim_end_matches('/');
        let Ok(mut s) = TcpStream::connect(host) else { break };
        if write!(s, "GET /live?after={after} HTTP/1.1\r\nHost: {host}\r\n\r\n").is_err() {
            break;
        }
        let mut text = String::new();
        if s.read_to_string(&mut text).is_err() || !text.contains("\r\n\r\n") {
            break;
        }
        let l = json(text.split_once("\r\n\r\n").unwrap().1);
        after = l["drawn"].as_u64().unwrap();
        seen.push(after);
        assert_eq!(l["strokes"].as_u64(), Some(strokes), "{l}");
        ended = l["ended"].as_str().map(str::to_string);
    }
    let status = child.wait().unwrap();
    assert!(status.success());
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "never back: {seen:?}");
    assert!(seen.len() >= 3, "followed along: {seen:?}");
    // To the end: every stroke drawn (the stream waits until the plotter's buffer is empty).
    assert_eq!(seen.last().copied(), Some(strokes), "{seen:?}");
    if let Some(e) = &ended {
        assert!(e.contains("done"), "{e}");
    }
}

/// In a browser: a plot followed live is paused from the page (the plotter holds, the page shows
/// what is drawn so far: some of the drawing, not all); with the browser closed it is resumed and
/// goes on; then it is stopped from the page — the same safe stop as Ctrl-C: exit 130, the
/// checkpoint kept.
#[test]
#[ignore = "needs Chromium (Debian: apt-get install chromium); .ci/run installs it and runs the ignored tests"]
fn in_a_browser_plot_view_shows_the_plot_so_far_and_pause_and_stop_act() {
    let chrome = chromium_or_skip!();
    let tmp = tempfile::tempdir().unwrap();
    let demo = root().join("examples/demo.toml");
    let (child, url) = plot_view(&["--checkpoint", "demo.checkpoint"], tmp.path());
    let l = json(&get(&url, "/live?after=3").1);
    assert!(l["drawn"].as_u64().unwrap() > 3 && l["ended"].is_null(), "{l}");
    let post = |what: &str| control(&url, what);
    assert_eq!(post("pause")["paused"], true);
    let shot = screenshot(&chrome, &format!("{url}?embed=1&travel=0"), &tmp.path().join("live.png"));
    let (n_live, _) = ink(&shot, |_| true);
    let v = view(&[demo.to_str().unwrap(), "--device", "hp7475a"], &root());
    let whole = screenshot(&chrome, &format!("{}?embed=1&travel=0", v.url), &tmp.path().join("whole.png"));
    let (n_whole, _) = ink(&whole, |_| true);
    assert!(n_live > 100 && n_live < n_whole, "the plot so far: {n_live} ink pixels of {n_whole}");
    // The browser has closed (its screenshot taken): resumed, the plot goes on — more is drawn.
    let drawn = post("resume")["drawn"].as_u64().unwrap();
    assert!(json(&get(&url, &format!("/live?after={drawn}")).1)["drawn"].as_u64().unwrap() > drawn);
    assert_eq!(post("stop")["stopping"], true);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(tmp.path().join("demo.checkpoint").is_file(), "the checkpoint is kept");
    println!("live view paused with {n_live} of {n_whole} ink pixels drawn; stopped from the page: exit 130");
}

/// In a browser: the page of a plot that has just ended shows the whole drawing, as `penplot view`
/// of the same input does (the server stays until a page has been told how the plot ended).
#[test]
#[ignore = "needs Chromium (Debian: apt-get install chromium); .ci/run installs it and runs the ignored tests"]
fn in_a_browser_plot_view_follows_a_simulated_plot_to_the_end() {
    let chrome = chromium_or_skip!();
    let tmp = tempfile::tempdir().unwrap();
    let demo = root().join("examples/demo.toml");
    let (mut child, url) = plot_view(&["--speed", "20"], tmp.path());
    // To the end of the plot (the test's own long polls do not count as the page's), then the
    // page, which the server waits for before it goes: it shows how the plot ended.
    let mut after = 0;
    loop {
        let l = json(&get(&url, &format!("/live?after={after}")).1);
        if l["ended"].is_string() {
            break;
        }
        after = l["drawn"].as_u64().unwrap();
    }
    let end = screenshot(&chrome, &format!("{url}?embed=1&travel=0"), &tmp.path().join("end.png"));
    assert!(child.wait().unwrap().success());
    let v = view(&[demo.to_str().unwrap(), "--device", "hp7475a"], &root());
    let whole = screenshot(&chrome, &format!("{}?embed=1&travel=0", v.url), &tmp.path().join("whole.png"));
    let (n_end, _) = ink(&end, |_| true);
    let (n_whole, _) = ink(&whole, |_| true);
    let share = n_end as f64 / n_whole as f64;
    assert!((0.97..1.03).contains(&share), "at the end the page shows {n_end} ink pixels of {n_whole}");
    println!("live view at the end of the plot: {share:.3} of the whole drawing's ink");
}

/// A plot stopped from its page and resumed with `--view` counts the strokes of the whole job: the
/// resumed page reports every stroke of the drawing as its total, starts from those drawn before
/// the resume (not from none), and ends with all of them drawn.
#[test]
fn a_resumed_plot_view_counts_the_strokes_drawn_before_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (child, url) = plot_view(&["--checkpoint", "demo.checkpoint"], tmp.path());
    let strokes = json(&get(&url, "/drawing.json?ready=1").1)["stats"]["paths"].as_u64().unwrap();
    let l = json(&get(&url, "/live?after=3").1);
    assert!(l["drawn"].as_u64().unwrap() > 3, "{l}");
    control(&url, "stop");
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let (mut child, url) =
        plot_view(&["--checkpoint", "demo.checkpoint", "--resume", "--speed", "20"], tmp.path());
    let first = json(&get(&url, "/live?after=0").1);
    assert_eq!(first["strokes"].as_u64(), Some(strokes), "the whole job's strokes: {first}");
    assert!(first["drawn"].as_u64().unwrap() > 0, "the strokes drawn before the resume: {first}");
    let mut after = first["drawn"].as_u64().unwrap();
    loop {
        let l = json(&get(&url, &format!("/live?after={after}")).1);
        after = l["drawn"].as_u64().unwrap();
        if l["ended"].is_string() {
            break;
        }
    }
    assert_eq!(after, strokes, "every stroke drawn at the end");
    assert!(child.wait().unwrap().success());
}

/// With `--text native` the page draws labels in the plotter's font, and its totals are those of
/// what is sent: the bytes of the HP-GL with `LB`, as `convert` writes them.
#[test]
fn the_view_of_native_labels_counts_the_bytes_sent() {
    let tmp = tempfile::tempdir().unwrap();
    let text = root().join("examples/text.toml");
    let args = [text.to_str().unwrap(), "--text", "native", "--device", "hp7475a"];
    let v = view(&args, tmp.path());
    let d = json(&get(&v.url, "/drawing.json?ready=1").1);
    let o = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["convert", text.to_str().unwrap(), "-o", "t.hpgl", "--text", "native", "--device", "hp7475a"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sent = std::fs::metadata(tmp.path().join("t.hpgl")).unwrap().len();
    assert_eq!(d["stats"]["bytes"].as_u64(), Some(sent), "{}", d["stats"]);
    assert!(d["layers"][0]["paths"].as_array().is_some_and(|p| !p.is_empty()), "labels drawn on the page");
}

/// The viewer trusts no page it did not serve (#30). A page on another site, or a DNS-rebinding
/// name for 127.0.0.1, sends what a browser lets it: a `Host` that is not the viewer's, an
/// `Origin` of its own, simple requests without the token. None of them reads a file or changes
/// the plot; the viewer's own page (with its token) still can.
#[test]
fn a_page_from_another_site_can_neither_read_a_file_nor_change_a_plot() {
    let tmp = tempfile::tempdir().unwrap();
    // A file a page would like to learn about: parsed as a profile, its values would be quoted.
    std::fs::write(tmp.path().join("secret.toml"), "password = \"hunter2\"\n").unwrap();
    let secret = tmp.path().join("secret.toml");
    let (child, url) = plot_view(&["--checkpoint", "demo.checkpoint"], tmp.path());
    let host = url.trim_start_matches("http://").trim_end_matches('/').to_string();
    let port = host.rsplit_once(':').unwrap().1;
    // DNS rebinding: the right address, another name.
    for h in [format!("evil.example:{port}"), "127.0.0.1".into(), format!("127.0.0.1:{port}0"), String::new()]
    {
        let (status, body) =
            raw(&url, &format!("GET /drawing.json?device={} HTTP/1.1\r\nHost: {h}", secret.display()));
        assert_eq!(status, 421, "Host {h:?}: {body}");
        assert!(!body.contains("hunter2") && !body.contains("password"), "{body}");
        assert_eq!(raw(&url, &format!("GET / HTTP/1.1\r\nHost: {h}")).0, 421, "the page itself, to {h:?}");
    }
    // Two Host headers: neither is believed.
    let (status, _) =
        raw(&url, &format!("GET /version HTTP/1.1\r\nHost: {host}\r\nHost: evil.example:{port}"));
    assert_eq!(status, 421);
    // The right Host, but a path for a device: names only, no file is read.
    for device in
        [secret.display().to_string(), "/dev/zero".into(), "../secret.toml".into(), "secret.toml".into()]
    {
        let (status, body) =
            raw(&url, &format!("GET /drawing.json?device={device} HTTP/1.1\r\nHost: {host}"));
        assert_eq!(status, 200);
        let d = json(&body);
        let err = d["error"].as_str().unwrap_or_default();
        assert!(err.contains("does not list"), "{device}: {err}");
        assert!(!body.contains("hunter2") && !body.contains("password"), "{body}");
        assert!(!err.contains("No such file") && !err.contains("secret"), "{err}");
    }
    // A simple cross-site POST (text/plain, no preflight), with and without its Origin, and a
    // forged token: refused, the plot goes on.
    let tok = token(&url);
    for extra in [
        format!("Origin: http://evil.example\r\nContent-Type: text/plain\r\nX-Penplot-Token: {tok}"),
        "Content-Type: text/plain".to_string(),
        format!("Origin: http://{host}\r\nX-Penplot-Token: 0000"),
        format!("Origin: null\r\nX-Penplot-Token: {tok}"),
    ] {
        for what in ["stop", "pause"] {
            let head =
                format!("POST /control?do={what} HTTP/1.1\r\nHost: {host}\r\n{extra}\r\nContent-Length: 0");
            assert_eq!(raw(&url, &head).0, 403, "{what} with {extra}");
        }
    }
    let l = json(&get(&url, "/live").1);
    assert!(l["ended"].is_null() && l["paused"] == false && l["stopping"] == false, "{l}");
    // The viewer's own page, with its token, stops it: the same safe stop as Ctrl-C.
    assert_eq!(control(&url, "stop")["stopping"], true);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
}

/// More connections than the viewer serves at once, held open without a request, are answered
/// 503 and closed; the viewer goes on serving, and no thread is refused with a panic.
#[test]
fn a_thousand_idle_connections_do_not_take_the_viewer_down() {
    let v = view(&["examples/demo.toml"], &root());
    let host = v.url.trim_start_matches("http://").trim_end_matches('/').to_string();
    let held: Vec<TcpStream> = (0..1000).filter_map(|_| TcpStream::connect(&host).ok()).collect();
    assert!(held.len() > 900, "{} connections", held.len());
    // Some of them have been told the viewer is busy.
    let mut busy = 0;
    for mut s in held.iter().rev().take(50) {
        let _ = s.set_read_timeout(Some(std::time::Duration::from_secs(5)));
        let mut text = String::new();
        let _ = s.read_to_string(&mut text);
        busy += usize::from(text.starts_with("HTTP/1.1 503"));
    }
    assert!(busy > 0, "no connection was turned away");
    drop(held);
    assert_eq!(get(&v.url, "/version").0, 200);
}

/// A profile whose name is markup: the page shows it as text (escaped), never as HTML.
#[test]
fn a_device_name_of_markup_is_served_escaped_to_the_page() {
    let tmp = tempfile::tempdir().unwrap();
    let hp = std::fs::read_to_string(root().join("profiles/hp7475a.toml")).unwrap();
    let evil = hp.replacen("name = \"hp7475a\"", "name = \"<img src=x onerror=alert(1)>\"", 1);
    assert_ne!(evil, hp);
    std::fs::write(tmp.path().join("evil.toml"), evil).unwrap();
    let demo = root().join("examples/demo.toml");
    let v = view(&[demo.to_str().unwrap(), "--device", "evil.toml"], tmp.path());
    let d = json(&get(&v.url, "/drawing.json?ready=1").1);
    assert_eq!(d["device"], "<img src=x onerror=alert(1)>");
    // The page puts every name through esc() or textContent; innerHTML never sees it raw.
    let page = get(&v.url, "/").1;
    assert!(page.contains("${esc(d.device)}"), "the summary escapes the device's name");
    assert!(!page.contains("${d.device}"));
}

/// A drawing beyond the paper is counted on the page, not only drawn past the dashed line; the
/// tolerance field names no scene for an SVG.
#[test]
fn the_page_counts_what_lies_beyond_the_paper() {
    let tmp = tempfile::tempdir().unwrap();
    // 400 mm wide: past an A4 7475A's plottable area; one line inside, one beyond its right edge.
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="400mm" height="100mm" viewBox="0 0 400 100"><path d="M100 10 L150 10" stroke="black"/><path d="M20 50 L390 50" stroke="black"/></svg>"#;
    std::fs::write(tmp.path().join("wide.svg"), svg).unwrap();
    let v = view(&["wide.svg", "--device", "hp7475a"], tmp.path());
    let (_, page) = get(&v.url, "/");
    assert!(page.contains("beyond the paper's plottable area") && !page.contains("placeholder=\"scene\""));
    let d = json(&get(&v.url, "/drawing.json?ready=1").1);
    assert_eq!(d["outside"], 1, "{}", d["clip"]);
    // With --fit (the page's fit box) nothing is beyond it.
    let d = json(&get(&v.url, "/drawing.json?ready=1&fit=1").1);
    assert_eq!(d["outside"], 0);
}

/// The page's occlude and hatch boxes re-render the drawing as `--occlude` and `--fill hatch`.
#[test]
fn the_occlude_and_hatch_boxes_re_render_the_drawing() {
    let tmp = tempfile::tempdir().unwrap();
    // A 180 mm line, and above it a filled 100 × 60 mm square across its middle.
    let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="100mm" viewBox="0 0 200 100"><path d="M10 50 L190 50" stroke="black"/><rect x="50" y="20" width="100" height="60" fill="#cccccc" stroke="black"/></svg>"##;
    std::fs::write(tmp.path().join("cover.svg"), svg).unwrap();
    let v = view(&["cover.svg"], tmp.path());
    let (_, page) = get(&v.url, "/");
    assert!(page.contains("id=\"occlude\"") && page.contains("id=\"hatch\""));
    let plain = json(&get(&v.url, "/drawing.json?ready=1").1);
    assert_eq!((plain["occlude"].as_bool(), plain["hatch"].as_bool()), (Some(false), Some(false)));
    // usvg computes in single precision.
    assert!((drawn_mm(&plain) - 500.0).abs() < 1e-3, "{}", drawn_mm(&plain));
    // Occluded: the square hides the line's middle 100 mm.
    let hidden = json(&get(&v.url, "/drawing.json?ready=1&occlude=1").1);
    assert_eq!(hidden["occlude"].as_bool(), Some(true));
    assert!((drawn_mm(&hidden) - 400.0).abs() < 1e-3, "{}", drawn_mm(&hidden));
    // Hatched at 0.5 mm and 45°: the square's area over the spacing, about 12,000 mm of lines.
    let hatched = json(&get(&v.url, "/drawing.json?ready=1&hatch=1").1);
    assert_eq!(hatched["hatch"].as_bool(), Some(true));
    let lines = drawn_mm(&hatched) - 500.0;
    assert!((lines - 100.0 * 60.0 / 0.5).abs() < 0.02 * 12_000.0, "{lines}");
}
