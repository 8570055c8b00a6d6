//! What goes to the terminal: messages on standard error that never panic, output lines that end
//! quietly on a closed pipe, the plot's progress bar and Ctrl-C, and the desktop's browser.

/// A line on standard error. A closed terminal (SIGHUP) fails the write; that is not a reason to
/// panic with the pen down, so the error is dropped.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// [`say!`] without the newline.
macro_rules! say_part {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($arg)*);
    }};
}

/// Opens `url` in the desktop's browser, if there is one to ask (`xdg-open`, `open`, `start`);
/// the address is printed either way.
pub(super) fn open_browser(url: &str) {
    let tries: &[(&str, &[&str])] = if cfg!(target_os = "macos") {
        &[("open", &[])]
    } else if cfg!(windows) {
        &[("cmd", &["/C", "start", ""])]
    } else {
        &[("xdg-open", &[])]
    };
    for (cmd, pre) in tries {
        let spawned = std::process::Command::new(cmd)
            .args(*pre)
            .arg(url)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn();
        if spawned.is_ok() {
            return;
        }
    }
}

/// Prints a line on standard output; a closed pipe (`penplot stats … | head`) ends quietly instead
/// of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout(), $($arg)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
        }
    }};
}

/// Set by Ctrl-C; a plot in progress stops safely when it sees it.
pub(super) static STOP_NOTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
pub(super) static CANCEL: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The program's [`penplot::session::Observer`]: a progress bar with the stroke and the time left,
/// notes printed above it, and Ctrl-C.
pub(super) struct Terminal {
    pub(super) bar: indicatif::ProgressBar,
    /// The page following the plot (`--view`): its Pause and Stop, and where the plot is.
    pub(super) live: Option<std::sync::Arc<penplot::view::Live>>,
    /// Each pen's layer name (its colour with `--layers color`, an Inkscape label), for the
    /// pen-change question.
    pub(super) pen_names: std::collections::BTreeMap<u32, String>,
}

/// Drops what was typed at the terminal and not yet read, so that a key pressed while the plot
/// ran does not answer the question asked next.
#[cfg(unix)]
fn discard_typed_ahead() {
    // SAFETY: tcflush only discards the queued input of descriptor 0; it touches no memory.
    unsafe {
        libc::tcflush(0, libc::TCIFLUSH);
    }
}

#[cfg(not(unix))]
fn discard_typed_ahead() {}

impl penplot::session::Observer for Terminal {
    fn cancelled(&self) -> bool {
        CANCEL.load(std::sync::atomic::Ordering::SeqCst) || self.live.as_ref().is_some_and(|l| l.stopped())
    }
    fn hold(&self) -> bool {
        self.live.as_ref().is_some_and(|l| l.paused())
    }
    fn progress(&mut self, p: &penplot::session::Progress) {
        if let Some(l) = &self.live {
            l.update(p);
        }
        self.bar.set_length(p.total as u64);
        self.bar.set_position(p.sent as u64);
        self.bar.set_message(format!(
            "stroke {} of {}, about {} left",
            p.stroke,
            p.strokes,
            human_time(p.time_left_s)
        ));
    }
    fn note(&mut self, message: &str) {
        self.bar.suspend(|| say!("penplot: {message}"));
    }
    fn pen_change(&mut self, pen: u32) -> bool {
        // The pen is up and the carriage parked: ask for the pen (Enter goes on, `q` stops; an
        // input that is not a terminal or has ended goes on at once).
        use std::io::IsTerminal;
        if !std::io::stdin().is_terminal() {
            let what = self.pen_names.get(&pen).map(|n| format!(" ({n})")).unwrap_or_default();
            self.note(&format!("pen change: pen {pen}{what} (not asked: standard input is not a terminal)"));
            return true;
        }
        let what = self.pen_names.get(&pen).map(|n| format!(" ({n})")).unwrap_or_default();
        let mut line = String::new();
        let mut read = Ok(0);
        self.bar.suspend(|| {
            discard_typed_ahead();
            say_part!(
                "penplot: load pen {pen}{what}, then press Enter (q and Enter, or Ctrl-D, stops; --resume goes on from here): "
            );
            read = std::io::stdin().read_line(&mut line);
        });
        // The end of input (Ctrl-D) or a read that failed answers nothing: stop, resumably.
        let answered = matches!(read, Ok(n) if n > 0);
        answered && !CANCEL.load(std::sync::atomic::Ordering::SeqCst) && line.trim() != "q"
    }
}

pub(super) fn human_time(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{} h {:02} min", s / 3600, s / 60 % 60)
    } else if s >= 60 {
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        format!("{s} s")
    }
}

pub(super) fn warn(warnings: &[String]) {
    for w in warnings {
        say!("penplot: warning: {w}");
    }
}
