//! The viewer: `penplot view INPUT` serves a page on the loopback interface that shows the drawing
//! as it will be plotted — the paper and the device's hard-clip area, each pen's layer in its
//! colour with its own statistics, the pen-up moves, the plot order played back — and re-renders
//! it with other options (tolerance, optimisation, device, paper, `--fit`, `--occlude`, hatched
//! fills) or when the input
//! changes on disk.
//!
//! It is served by penplot itself over plain HTTP/1.1 ([`http`]), one thread per connection, to
//! 127.0.0.1 (or another loopback address) only; the page ([`PAGE`]) is one self-contained HTML
//! file with its script inline and no network dependencies, so any browser on any platform shows
//! it without a GPU toolkit. Its requests:
//!
//! - `GET /` — the page;
//! - `GET /drawing.json?tolerance=MM&optimize=0|1&device=D&paper=P&fit=0|1&occlude=0|1&hatch=0|1[&ready=1]` — the drawing loaded
//!   through the same pipeline as `render` ([`crate::job::load`]) with those options over the
//!   command line's, as [`drawing_json`] writes it; while the input does not load (it vanished, or
//!   is being written), the last good drawing with the error. A drawing to be optimised is served
//!   at once in input order (`"ordering": "pending"`) while its plotting order is worked out in
//!   the background; `/version` then changes and the page asks again (`ready=1` waits for the
//!   order instead);
//! - `GET /version` — the input's modification time and size, which the page polls to reload;
//! - `GET /devices` — the device names for the page's menu;
//! - `GET /report?frame_ms=…` — the page, opened with `?bench=1`, reports the time it took to draw
//!   a frame of the whole drawing (the median of five); `GET /report/wait` answers with that report
//!   once there is one (at most a minute), so a test or a benchmark can wait on the browser.
//!
//! While a plot runs with `penplot plot … --view`, the same page follows it: `GET /live` says
//! where the plot is ([`Live`]: the strokes the device has begun, the time left, paused or not,
//! how it ended; `?after=N&paused=0|1` answers once more than N strokes are drawn, the plot has
//! ended or the pause has changed — a long poll, so a page follows without polling on a clock) and `POST /control?do=pause|resume|stop` acts through the plot session — a stop is
//! the same safe stop as Ctrl-C. A browser that closes changes nothing: the plot goes on.
//!
//! The library never prints: [`Viewer::bind`] says in [`Viewer::note`] when the asked-for port
//! was taken and another chosen, and `main.rs` prints the URL.
//!
//! # Whom it serves
//!
//! A page on any other site the user has open in the same browser can send requests to a server
//! on the loopback interface, and a DNS-rebinding site can even read the answers. So the viewer
//! trusts no page it did not serve:
//!
//! - every request must name the viewer's own address in `Host` (`127.0.0.1:PORT`,
//!   `localhost:PORT` or `[::1]:PORT`), else 421 — a rebound name is refused;
//! - requests that change something (`POST /control`, `GET /report`) must carry the session's
//!   token, a random value written into the page that the viewer served ([`Viewer::token`]), in
//!   the `X-Penplot-Token` header — a header other origins cannot send without a preflight the
//!   viewer never grants — and an `Origin`, when sent, must be the viewer's own; else 403;
//! - the page's query takes device and paper *names* from the known lists, never paths, so no
//!   request reaches the file system beyond the input given on the command line;
//! - everything the page shows is escaped or set as text;
//! - at most [`MAX_CONNECTIONS`] connections are served at once, each with read and write
//!   time-outs; past that a connection is answered 503 and closed, and no request holds the plot
//!   (the plot never waits on the viewer).

pub mod http;

use crate::error::{Error, Result};
use crate::geom::Drawing;
use crate::job::Options;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::{Arc, Mutex};

/// The viewer's page: HTML, CSS and script in one file, no network dependencies.
pub const PAGE: &str = include_str!("page.html");

/// Ports tried after the asked-for one when it is taken.
const PORTS_TRIED: u16 = 20;

/// The most connections served at once; more are answered 503 and closed.
pub const MAX_CONNECTIONS: usize = 64;

/// The placeholder in [`PAGE`] that the session's token replaces.
const TOKEN_SLOT: &str = "__PENPLOT_TOKEN__";

/// A viewer bound to its address, ready to serve.
pub struct Viewer {
    listener: TcpListener,
    addr: SocketAddr,
    token: String,
    note: Option<String>,
    state: Arc<Mutex<State>>,
    report: Arc<(Mutex<Option<String>>, std::sync::Condvar)>,
    live: Arc<Live>,
}

/// A plot the page follows, shared between the plot session (through its observer) and the page.
#[derive(Debug, Default)]
pub struct Live {
    state: Mutex<LiveState>,
    changed: std::sync::Condvar,
    pause: std::sync::atomic::AtomicBool,
    stop: std::sync::atomic::AtomicBool,
}

#[derive(Clone, Debug, Default)]
struct LiveState {
    active: bool,
    drawn: usize,
    stroke: usize,
    strokes: usize,
    sent: usize,
    total: usize,
    time_left_s: f64,
    ended: Option<String>,
    /// A page has been told how the plot ended.
    told_end: bool,
}

impl Live {
    /// Where the plot is now ([`crate::session::Progress`]).
    pub fn update(&self, p: &crate::session::Progress) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        *st = LiveState {
            active: true,
            drawn: p.drawn,
            stroke: p.stroke,
            strokes: p.strokes,
            sent: p.sent,
            total: p.total,
            time_left_s: p.time_left_s,
            ended: None,
            told_end: false,
        };
        self.changed.notify_all();
    }

    /// The plot has ended, as `how` says (done, stopped, the error).
    pub fn end(&self, how: &str) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        st.active = true;
        st.ended = Some(how.to_string());
        self.changed.notify_all();
    }

    /// After [`Live::end`]: waits (at most `limit`) until a page has been told how the plot
    /// ended, so that a page following it — or opening late — shows the end rather than a
    /// vanished server.
    pub fn wait_told(&self, limit: std::time::Duration) {
        let st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let _ = self.changed.wait_timeout_while(st, limit, |s| !s.told_end);
    }

    /// Waits (at most `limit`) until more than `after` strokes are drawn, the plot has ended, or
    /// the pause is no longer `paused`.
    fn wait_past(&self, after: usize, paused: bool, limit: std::time::Duration) {
        let st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let _ = self.changed.wait_timeout_while(st, limit, |s| {
            s.drawn <= after && s.ended.is_none() && self.paused() == paused
        });
    }

    /// Whether the page asked to pause (until it asks to resume).
    pub fn paused(&self) -> bool {
        self.pause.load(std::sync::atomic::Ordering::SeqCst)
    }

    /// Whether the page asked to stop.
    pub fn stopped(&self) -> bool {
        self.stop.load(std::sync::atomic::Ordering::SeqCst)
    }

    /// The state as JSON; `page`: for the page (which then counts as told of an end).
    fn json(&self, page: bool) -> String {
        let st = {
            let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
            if page && st.ended.is_some() && !st.told_end {
                st.told_end = true;
                self.changed.notify_all();
            }
            st.clone()
        };
        serde_json::json!({
            "active": st.active,
            "drawn": st.drawn,
            "stroke": st.stroke,
            "strokes": st.strokes,
            "sent": st.sent,
            "total": st.total,
            "time_left_s": if st.time_left_s.is_finite() { st.time_left_s } else { 0.0 },
            "paused": self.paused(),
            "stopping": self.stopped(),
            "ended": st.ended,
        })
        .to_string()
    }
}

/// What the connections share: the input, the command line's options, the last good drawing.
struct State {
    input: String,
    opts: Options,
    /// The query of the last drawing served and its JSON, while the input is unchanged.
    cache: Option<(String, Version, String)>,
    /// The last drawing that loaded, to show (with the error) while the input does not.
    last_good: Option<String>,
    /// Plotting orders worked out in the background: query key and input version → JSON.
    ordered: std::collections::HashMap<(String, Version), String>,
    /// The orders under way, so each is worked out once.
    ordering: std::collections::HashSet<(String, Version)>,
    /// Bumped when an order is ready: `/version` carries it, so the page reloads to show it.
    generation: u64,
}

/// The input file's modification time (ns since the epoch) and length: a change reloads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Version(u128, u64);

fn version_of(path: &str) -> Option<Version> {
    let m = std::fs::metadata(path).ok()?;
    let t = m.modified().ok()?.duration_since(std::time::UNIX_EPOCH).ok()?.as_nanos();
    Some(Version(t, m.len()))
}

impl Viewer {
    /// Binds `listen` (`127.0.0.1:PORT`, `localhost:PORT` or `[::1]:PORT`; port 0 lets the system
    /// choose) for viewing `input` with `opts`. A taken port moves on to the next free one of the
    /// following 20 and says so in [`Viewer::note`]. An address that is not loopback
    /// is refused: the viewer serves files, and only to this machine.
    ///
    /// ```
    /// let v = penplot::view::Viewer::bind("127.0.0.1:0", "examples/demo.toml", Default::default())?;
    /// assert!(v.url().starts_with("http://127.0.0.1:"));
    /// # Ok::<(), penplot::Error>(())
    /// ```
    pub fn bind(listen: &str, input: &str, opts: Options) -> Result<Viewer> {
        let (host, port) = split_listen(listen)?;
        let ip: std::net::IpAddr = match host.as_str() {
            "localhost" => std::net::Ipv4Addr::LOCALHOST.into(),
            h => h.trim_start_matches('[').trim_end_matches(']').parse().map_err(|_| {
                Error::usage(format!("--listen {listen}: not an address (give 127.0.0.1:PORT)"))
            })?,
        };
        if !ip.is_loopback() {
            return Err(Error::usage(format!(
                "--listen {listen}: the viewer serves this machine only; give 127.0.0.1:PORT"
            )));
        }
        let mut note = None;
        let mut bound = None;
        let last = if port == 0 { 0 } else { port.saturating_add(PORTS_TRIED) };
        for p in port..=last {
            match TcpListener::bind(SocketAddr::new(ip, p)) {
                Ok(l) => {
                    if p != port {
                        note = Some(format!("port {port} is taken: the viewer listens on port {p}"));
                    }
                    bound = Some(l);
                    break;
                }
                Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => continue,
                Err(e) => return Err(Error::usage(format!("--listen {listen}: {e}"))),
            }
        }
        let listener = bound.ok_or_else(|| {
            Error::usage(format!(
                "--listen {listen}: ports {port}–{last} are all taken; give another with --listen 127.0.0.1:PORT"
            ))
        })?;
        let addr = listener.local_addr().map_err(|e| Error::usage(format!("--listen {listen}: {e}")))?;
        let state = State {
            input: input.to_string(),
            opts,
            cache: None,
            last_good: None,
            ordered: Default::default(),
            ordering: Default::default(),
            generation: 0,
        };
        let report = Arc::new((Mutex::new(None), std::sync::Condvar::new()));
        let token = new_token();
        Ok(Viewer {
            listener,
            addr,
            token,
            note,
            state: Arc::new(Mutex::new(state)),
            report,
            live: Arc::default(),
        })
    }

    /// The session's token: state-changing requests carry it in `X-Penplot-Token`. The page the
    /// viewer serves holds it; no other page can learn it.
    pub fn token(&self) -> &str {
        &self.token
    }

    /// The page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// The live state a plot session updates and the page's controls set.
    pub fn live(&self) -> Arc<Live> {
        Arc::clone(&self.live)
    }

    /// Something the user should know about the binding (a taken port), if any.
    pub fn note(&self) -> Option<&str> {
        self.note.as_deref()
    }

    /// Loads the drawing once, so that a bad input is refused before the page is offered. The
    /// drawing is shown at once in input order; its plotting order (the tour, the longest part of
    /// a large drawing's load) is worked out in the background and the page reloads to it.
    pub fn check(&self) -> Result<()> {
        // Cached: the page's first request asks for just this, and is not loaded again.
        drawing_of(&self.state, &Query::default()).map(|_| ())
    }

    /// Serves until the process ends, one thread per connection. Returns only if the listener
    /// fails.
    pub fn serve(self) -> Result<()> {
        let ctx = Arc::new(Context {
            state: self.state,
            report: self.report,
            live: self.live,
            port: self.addr.port(),
            page: PAGE.replace(TOKEN_SLOT, &self.token),
            token: self.token,
        });
        let open = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        for conn in self.listener.incoming() {
            use std::sync::atomic::Ordering::SeqCst;
            let Ok(mut conn) = conn else { continue };
            let timeout = Some(std::time::Duration::from_secs(10));
            let _ = conn.set_read_timeout(timeout);
            let _ = conn.set_write_timeout(timeout);
            if open.fetch_add(1, SeqCst) >= MAX_CONNECTIONS {
                open.fetch_sub(1, SeqCst);
                let _ = conn.set_write_timeout(Some(std::time::Duration::from_millis(200)));
                let _ = http::respond(&mut conn, 503, "text/plain", b"busy: too many connections\n");
                continue;
            }
            let (ctx, open_here) = (Arc::clone(&ctx), Arc::clone(&open));
            // A thread that cannot be had is a connection refused, never a panic.
            let spawned = std::thread::Builder::new().name("penplot-view".into()).spawn(move || {
                handle(conn, &ctx);
                open_here.fetch_sub(1, SeqCst);
            });
            if spawned.is_err() {
                open.fetch_sub(1, SeqCst);
            }
        }
        Err(Error::device("the viewer's listener closed".to_string()))
    }
}

fn split_listen(listen: &str) -> Result<(String, u16)> {
    let (host, port) = listen
        .rsplit_once(':')
        .ok_or_else(|| Error::usage(format!("--listen {listen}: give HOST:PORT, e.g. 127.0.0.1:7878")))?;
    let port = port
        .parse::<u16>()
        .map_err(|_| Error::usage(format!("--listen {listen}: the port is a number from 0 to 65535")))?;
    Ok((host.to_string(), port))
}

fn lock(state: &Mutex<State>) -> std::sync::MutexGuard<'_, State> {
    state.lock().unwrap_or_else(|p| p.into_inner())
}

/// The options a page asks for, over the command line's.
#[derive(Clone, Debug, Default, PartialEq)]
struct Query {
    tolerance: Option<f64>,
    optimize: Option<bool>,
    device: Option<String>,
    paper: Option<String>,
    fit: Option<bool>,
    /// `occlude=0|1`: filled SVG shapes hide what they cover (`--occlude`).
    occlude: Option<bool>,
    /// `hatch=0|1`: filled SVG shapes are hatched (`--fill hatch`, at the command line's spacing
    /// or [`crate::ops::hatch::DEFAULT_SPACING_MM`]).
    hatch: Option<bool>,
    /// `ready=1`: only the ordered drawing, waited for (for tests and benchmarks).
    ready: bool,
}

impl Query {
    fn parse(query: &str) -> std::result::Result<Query, String> {
        let mut q = Query::default();
        for (k, v) in http::query_pairs(query) {
            let flag = |v: &str| match v {
                "1" | "true" | "on" => Ok(true),
                "0" | "false" | "off" => Ok(false),
                _ => Err(format!("{k}={v}: give 0 or 1")),
            };
            match k.as_str() {
                "tolerance" if !v.is_empty() => {
                    let t: f64 = v.parse().map_err(|_| format!("tolerance={v}: not a number"))?;
                    q.tolerance = Some(t);
                }
                "optimize" => q.optimize = Some(flag(&v)?),
                "fit" => q.fit = Some(flag(&v)?),
                "occlude" => q.occlude = Some(flag(&v)?),
                "hatch" => q.hatch = Some(flag(&v)?),
                "device" => q.device = Some(v).filter(|v| !v.is_empty()),
                "paper" => q.paper = Some(v).filter(|v| !v.is_empty()),
                "ready" => q.ready = flag(&v)?,
                _ => {}
            }
        }
        Ok(q)
    }

    fn key(&self) -> String {
        format!("{self:?}")
    }
}

/// The `--device` value for a device the page names: the command line's own, or a profile of that
/// name among those `penplot devices` lists — never a path the page made up.
fn known_device(name: &str, cli: &Options) -> Result<String> {
    if let Some(own) = &cli.device {
        if own == name || crate::job::device(cli).ok().flatten().is_some_and(|p| p.name == name) {
            return Ok(own.clone());
        }
    }
    for (source, profile) in crate::profile::Profile::all() {
        match (source.split_once(": "), profile) {
            (Some(("shipped", _)), Ok(p)) if p.name == name => return Ok(name.to_string()),
            (Some(("user", path)), Ok(p)) if p.name == name => return Ok(path.to_string()),
            _ => {}
        }
    }
    Err(Error::usage("the page asked for a device that `penplot devices` does not list".to_string()))
}

/// The drawing for `q` over the command line's `base` options, as JSON; `order`: false to leave
/// it in input order for now (the JSON still says what was asked).
fn load_json(input: &str, base: &Options, q: &Query, order: bool) -> Result<String> {
    let mut opts = base.clone();
    if let Some(t) = q.tolerance {
        crate::scene::check_tolerance(t).map_err(|m| Error::usage(format!("tolerance: {m}")))?;
        opts.tolerance = Some(t);
    }
    if let Some(o) = q.optimize {
        opts.optimize = o;
    }
    if let Some(f) = q.fit {
        opts.fit = f;
    }
    if let Some(o) = q.occlude {
        opts.occlude = o;
    }
    match q.hatch {
        Some(false) => opts.fill_hatch = None,
        Some(true) if opts.fill_hatch.is_none() => {
            opts.fill_hatch = Some(crate::ops::hatch::Hatch {
                spacing: crate::ops::hatch::DEFAULT_SPACING_MM,
                ..Default::default()
            })
        }
        _ => {}
    }
    if let Some(name) = &q.device {
        opts.device = Some(known_device(name, base)?);
        opts.paper = None;
    }
    if q.paper.is_some() {
        opts.paper = q.paper.clone();
    }
    let load = Options { optimize: opts.optimize && order, ..opts.clone() };
    let (drawing, warnings) = crate::job::load(input, &load)?;
    drawing_json(&drawing, input, &opts, &warnings)
}

/// What every connection shares.
struct Context {
    state: Arc<Mutex<State>>,
    report: Arc<(Mutex<Option<String>>, std::sync::Condvar)>,
    live: Arc<Live>,
    /// The port served, which `Host` and `Origin` must name.
    port: u16,
    token: String,
    /// [`PAGE`] with the token in it.
    page: String,
}

/// A random token for the session, 128 bits from the system's randomness (the keys of std's
/// `RandomState`, drawn from the OS), in hex.
fn new_token() -> String {
    use std::hash::{BuildHasher, Hasher};
    let mut out = String::new();
    for salt in 0..2u64 {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u64(salt);
        h.write_u128(
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos()),
        );
        out.push_str(&format!("{:016x}", h.finish()));
    }
    out
}

/// Whether `host` (a `Host` header, or an `Origin` without its scheme) names the viewer itself:
/// a loopback name or address with the port served.
fn is_own_host(host: &str, port: u16) -> bool {
    let Some((name, p)) = host.rsplit_once(':') else { return false };
    p.parse::<u16>().ok() == Some(port)
        && matches!(name.to_ascii_lowercase().as_str(), "127.0.0.1" | "localhost" | "[::1]")
}

/// Why a request is refused before it is served, if it is: a `Host` that is not the viewer's
/// (421), or a state change without the session's token or from another origin (403).
fn refusal(req: &http::Request, ctx: &Context, changes_state: bool) -> Option<(u16, &'static str)> {
    if !req.header("host").is_some_and(|h| is_own_host(h, ctx.port)) {
        return Some((421, "this viewer answers only to its own address (Host: 127.0.0.1:PORT)\n"));
    }
    if let Some(origin) = req.header("origin") {
        let own = origin.strip_prefix("http://").is_some_and(|h| is_own_host(h, ctx.port));
        if !own {
            return Some((403, "requests from other sites are refused\n"));
        }
    }
    if changes_state && req.header("x-penplot-token") != Some(ctx.token.as_str()) {
        return Some((403, "this request needs the token of the page the viewer served\n"));
    }
    None
}

fn handle(mut conn: TcpStream, ctx: &Context) {
    let (state, report, live) = (&*ctx.state, &*ctx.report, &*ctx.live);
    let Ok(req) = http::read_request(&mut conn) else {
        let _ = http::respond(&mut conn, 400, "text/plain", b"bad request\n");
        return;
    };
    let (path, query) = req.target.split_once('?').unwrap_or((req.target.as_str(), ""));
    let changes_state = matches!((req.method.as_str(), path), ("POST", _) | (_, "/report"));
    if let Some((status, why)) = refusal(&req, ctx, changes_state) {
        let _ = http::respond(&mut conn, status, "text/plain", why.as_bytes());
        return;
    }
    let _ = match (req.method.as_str(), path) {
        ("GET", "/") | ("GET", "/index.html") => {
            http::respond(&mut conn, 200, "text/html; charset=utf-8", ctx.page.as_bytes())
        }
        ("GET", "/version") => {
            let (input, generation) = {
                let st = lock(state);
                (st.input.clone(), st.generation)
            };
            let body = match version_of(&input) {
                Some(Version(t, n)) => format!("{{\"version\":\"{t}-{n}-{generation}\"}}"),
                None => format!(
                    "{{\"version\":null,\"error\":{}}}",
                    json_string(&format!("{input}: cannot be read"))
                ),
            };
            http::respond(&mut conn, 200, "application/json", body.as_bytes())
        }
        ("GET", "/devices") => {
            let names: Vec<String> = crate::profile::Profile::all()
                .into_iter()
                .filter_map(|(_, p)| p.ok())
                .map(|p| json_string(&p.name))
                .collect();
            http::respond(&mut conn, 200, "application/json", format!("[{}]", names.join(",")).as_bytes())
        }
        ("GET", "/drawing.json") => {
            let body = drawing_for(&ctx.state, query);
            http::respond(&mut conn, 200, "application/json", body.as_bytes())
        }
        ("GET", "/live") => {
            // `?after=N&paused=0|1`: answer once more than N strokes are drawn, the plot ends or
            // the pause changes (a long poll).
            let q = http::query_pairs(query);
            let after = q.iter().find(|(k, _)| k == "after").and_then(|(_, v)| v.parse().ok());
            let paused = q.iter().any(|(k, v)| k == "paused" && v == "1");
            if let Some(n) = after {
                live.wait_past(n, paused, std::time::Duration::from_secs(30));
            }
            let page = q.iter().any(|(k, v)| k == "page" && v == "1");
            http::respond(&mut conn, 200, "application/json", live.json(page).as_bytes())
        }
        ("POST", "/control") => {
            use std::sync::atomic::Ordering::SeqCst;
            let what = http::query_pairs(query).into_iter().find(|(k, _)| k == "do").map(|(_, v)| v);
            let guard = live.state.lock().unwrap_or_else(|e| e.into_inner());
            match what.as_deref() {
                Some("pause") => live.pause.store(true, SeqCst),
                Some("resume") => live.pause.store(false, SeqCst),
                Some("stop") => {
                    live.stop.store(true, SeqCst);
                    live.pause.store(false, SeqCst);
                }
                _ => {
                    drop(guard);
                    let _ = http::respond(&mut conn, 400, "text/plain", b"do=pause|resume|stop\n");
                    return;
                }
            }
            live.changed.notify_all();
            drop(guard);
            http::respond(&mut conn, 200, "application/json", live.json(false).as_bytes())
        }
        ("GET", "/report") => {
            let fields: Vec<String> = http::query_pairs(query)
                .into_iter()
                .filter(|(k, _)| k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
                .map(|(k, v)| match v.parse::<f64>() {
                    Ok(x) if x.is_finite() => format!("\"{k}\":{x}"),
                    _ => format!("\"{k}\":{}", json_string(&v)),
                })
                .collect();
            let (slot, ready) = report;
            *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(format!("{{{}}}", fields.join(",")));
            ready.notify_all();
            http::respond(&mut conn, 200, "application/json", b"{}")
        }
        ("GET", "/report/wait") => {
            let (slot, ready) = report;
            let guard = slot.lock().unwrap_or_else(|p| p.into_inner());
            let (guard, _) = ready
                .wait_timeout_while(guard, std::time::Duration::from_secs(60), |r| r.is_none())
                .unwrap_or_else(|p| p.into_inner());
            let body = guard.clone().unwrap_or_else(|| "{\"error\":\"no report within 60 s\"}".into());
            http::respond(&mut conn, 200, "application/json", body.as_bytes())
        }
        ("GET", _) => http::respond(&mut conn, 404, "text/plain", b"not found\n"),
        _ => http::respond(&mut conn, 405, "text/plain", b"GET, or POST /control\n"),
    };
}

/// The drawing for a page's query: from the cache while the input and query are unchanged; on an
/// error, the last good drawing with `"error"` set (or only the error).
fn drawing_for(state: &Arc<Mutex<State>>, query: &str) -> String {
    let q = match Query::parse(query) {
        Ok(q) => q,
        Err(e) => return with_error(lock(state).last_good.as_deref(), &e),
    };
    match drawing_of(state, &q) {
        Ok(json) => json,
        Err(e) => with_error(lock(state).last_good.as_deref(), &e.message),
    }
}

/// The drawing for `q` as JSON: from the cache while the input and the query are unchanged, else
/// loaded (and cached, and kept as the last good one). An optimised drawing not yet ordered is
/// served at once in input order (`"ordering": "pending"`) while a thread works out the order
/// without holding the state; once it is ready `/version` changes and the page asks again.
fn drawing_of(state: &Arc<Mutex<State>>, q: &Query) -> Result<String> {
    let mut st = lock(state);
    let version = version_of(&st.input);
    if let (Some((key, v, json)), Some(now)) = (&st.cache, version) {
        if *key == q.key() && *v == now {
            return Ok(json.clone());
        }
    }
    let optimize = q.optimize.unwrap_or(st.opts.optimize);
    let Some(now) = version.filter(|_| optimize && !q.ready) else {
        let json = load_json(&st.input, &st.opts, q, true)?;
        if let Some(v) = version {
            st.cache = Some((q.key(), v, json.clone()));
        }
        st.last_good = Some(json.clone());
        return Ok(json);
    };
    let slot = (q.key(), now);
    if let Some(json) = st.ordered.remove(&slot) {
        st.cache = Some((q.key(), now, json.clone()));
        st.last_good = Some(json.clone());
        return Ok(json);
    }
    // In input order now (the same strokes, not yet ordered); the order in the background.
    let fast = load_json(&st.input, &st.opts, q, false)?;
    let fast = format!("{{\"ordering\":\"pending\",{}", fast.strip_prefix('{').unwrap_or("}"));
    if st.ordering.insert(slot.clone()) {
        let (shared, input, base, query) = (Arc::clone(state), st.input.clone(), st.opts.clone(), q.clone());
        let spawned = std::thread::Builder::new().name("penplot-order".into()).spawn(move || {
            let json = load_json(&input, &base, &query, true);
            let mut st = lock(&shared);
            st.ordering.remove(&slot);
            if let Ok(json) = json {
                st.ordered.insert(slot, json);
                st.generation += 1;
            }
        });
        if spawned.is_err() {
            // No thread to be had: order it here.
            let json = load_json(&st.input, &st.opts, q, true)?;
            st.ordering.clear();
            st.cache = Some((q.key(), now, json.clone()));
            st.last_good = Some(json.clone());
            return Ok(json);
        }
    }
    st.last_good = Some(fast.clone());
    Ok(fast)
}

/// `json` (an object) with `"error"` set to `message`; `{"error": …}` alone when there is none.
fn with_error(json: Option<&str>, message: &str) -> String {
    match json.and_then(|j| j.strip_prefix('{')) {
        Some(rest) => format!("{{\"error\":{},{rest}", json_string(message)),
        None => format!("{{\"error\":{}}}", json_string(message)),
    }
}

/// A JSON string literal.
pub fn json_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

/// The drawing as the page reads it: the page size, the paper's hard-clip area (with a device),
/// and per layer its pen, label, colour, statistics and strokes as flat `[x0, y0, x1, y1, …]`
/// arrays in page millimetres (to the micrometre), in plot order.
///
/// ```
/// let mut d = penplot::geom::Drawing::new(penplot::geom::PageSize::new(100.0, 50.0));
/// d.add(2, penplot::geom::Polyline::new(vec![(10.0, 10.0).into(), (40.0, 10.0).into()]));
/// let json = penplot::view::drawing_json(&d, "x.svg", &Default::default(), &[])?;
/// let v: serde_json::Value = serde_json::from_str(&json).unwrap();
/// assert_eq!(v["layers"][0]["pen"], 2);
/// assert_eq!(v["layers"][0]["paths"][0], serde_json::json!([10, 10, 40, 10]));
/// assert_eq!(v["layers"][0]["down_mm"], 30.0);
/// # Ok::<(), penplot::Error>(())
/// ```
pub fn drawing_json(drawing: &Drawing, input: &str, opts: &Options, warnings: &[String]) -> Result<String> {
    // The totals of what is sent (labels as `LB`); the page draws labels as the plotter's font.
    let sent = drawing;
    let drawing = &*crate::text::native::lower(drawing);
    use serde_json::{json, Value};
    use std::fmt::Write as _;
    let device = crate::job::device(opts)?;
    let clip_rect = match &device {
        Some(p) => {
            let paper = p.paper_for_page(opts.paper.as_deref(), drawing.page)?;
            Some(crate::profile::PlotterMap::new(p, paper, drawing.page).clip_rect())
        }
        None => None,
    };
    let clip = clip_rect.map_or(Value::Null, |r| json!([r.min.x, r.min.y, r.max.x, r.max.y]));
    // The segments the plotter cannot draw whole: an end beyond its hard-clip area (they would be
    // cut), counted so the page can say so rather than only show them past the dashed line.
    // Within half a plotter unit of the edge is inside, as the writers' refusal counts it.
    let slack = device.as_ref().map_or(1e-9, |p| 0.5 * p.unit_mm);
    let outside = clip_rect.map_or(0, |r| crate::ops::clip::count_outside(drawing, &r, slack));
    // The statistics of what would be plotted: the part within the paper (the count above says
    // what lies beyond it, which `plot` refuses unless asked to cut).
    let total = crate::job::stats(sent, &Options { clip: true, ..opts.clone() })?;
    let mut layers = String::new();
    let mut prev: Option<crate::geom::Point> = None;
    for (i, layer) in drawing.layers.iter().enumerate() {
        let mut one = Drawing::new(drawing.page);
        one.layers.push(layer.clone());
        let s = crate::ops::stats::Stats::of(&one);
        // The pen-up travel into the layer, from the last stroke before it, is the layer's.
        let into = match (prev, layer.paths.first().and_then(|p| p.points.first())) {
            (Some(a), Some(&b)) => a.distance(b),
            _ => 0.0,
        };
        prev = layer.paths.last().and_then(|p| p.points.last()).copied().or(prev);
        let time = device.as_ref().map(|p| crate::ops::plot_time(&one, &p.speed));
        let color = crate::output::svg::PEN_COLORS
            [(layer.pen as usize).saturating_sub(1) % crate::output::svg::PEN_COLORS.len()];
        if i > 0 {
            layers.push(',');
        }
        let head = json!({
            "pen": layer.pen,
            "label": layer.label(),
            "color": color,
            "strokes": layer.paths.len(),
            "segments": s.segments,
            "down_mm": s.pen_down_mm,
            "up_mm": s.pen_up_mm + into,
            "time_s": time,
        });
        let head = head.to_string();
        layers.push_str(&head[..head.len() - 1]);
        layers.push_str(",\"paths\":[");
        for (k, path) in layer.paths.iter().enumerate() {
            if k > 0 {
                layers.push(',');
            }
            layers.push('[');
            for (j, p) in path.points.iter().enumerate() {
                if j > 0 {
                    layers.push(',');
                }
                let _ = write!(layers, "{},{}", round_um(p.x), round_um(p.y));
            }
            layers.push(']');
        }
        layers.push_str("]}");
    }
    let head = json!({
        "input": input,
        "page": [drawing.page.width, drawing.page.height],
        "clip": clip,
        "outside": outside,
        "device": device.as_ref().map(|p| p.name.clone()),
        "paper": opts.paper,
        "tolerance": opts.tolerance,
        "optimize": opts.optimize,
        "fit": opts.fit,
        "occlude": opts.occlude,
        "hatch": opts.fill_hatch.is_some(),
        "warnings": warnings,
        "stats": serde_json::to_value(&total).map_err(|e| Error::input(e.to_string()))?,
    })
    .to_string();
    Ok(format!("{},\"layers\":[{layers}]}}", &head[..head.len() - 1]))
}

/// `v` to the micrometre, as JSON writes it (no `-0`).
fn round_um(v: f64) -> f64 {
    let r = (v * 1000.0).round() / 1000.0;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}
