//! penplot against the real Grbl 1.1h firmware (`../shared/firmware/grbl`, its parser, planner and
//! stepper timing run on this machine by the grbl-sim harness), on a pseudo-terminal.
//!
//! The firmware is built once into `target/tmp/grbl-patched-<hash of the edits>` (a lock directory keeps parallel test
//! runs from building it twice), from a copy of its sources with three faults of the host harness
//! put right ([`HARNESS_EDITS`]: interrupts that could interleave with the main program, dwells on
//! the wall clock, a sleep per byte received), and runs with its clock sped up (`-t`); everything
//! is checked on the
//! firmware's own execution log (`SIM_EXEC_LOG`: every planner block the stepper starts, with the
//! position in steps and the pen's PWM, and every machine state change), never on wall time. Each
//! test waits on events — a line from the firmware, a line in its log, the exit of a process — and
//! never sleeps to synchronise. Where the firmware cannot be built (no firmware sources, no C
//! compiler or make) each test prints one line saying why and passes; where it should build and
//! does not, the tests fail.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, IntoRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Grbl's steps per mm on every axis in the shipped settings (`$100`–`$102`).
const STEPS_PER_MM: f64 = 250.0;
/// Planner blocks (Grbl 1.1 on an ATmega328p).
const PLANNER: usize = 16;
/// The firmware's clock runs this many times faster than the wall clock (as far as the host keeps up).
const SPEEDUP: &str = "10";
/// Grbl's `sys.state` values in the execution log.
const STATE_ALARM: u32 = 1;
const STATE_HOLD: u32 = 16;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn firmware_sources() -> PathBuf {
    std::env::var_os("PENPLOT_GRBL_FIRMWARE")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("../shared/firmware/grbl"))
}

fn on_path(tool: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(tool).is_file()))
}

/// The built firmware's folder (`grbl_sim.exe`, `EEPROM.DAT`), or why there is none: `Ok(Err(why))`
/// where this machine cannot build it (the tests skip), `Err(why)` where it should have and did
/// not (the tests fail).
fn firmware() -> Result<Result<&'static Path, &'static str>, &'static str> {
    static BUILT: OnceLock<Result<Result<PathBuf, String>, String>> = OnceLock::new();
    BUILT
        .get_or_init(|| {
            let src = firmware_sources();
            if !src.join("build.sh").is_file() {
                return Ok(Err(format!("no Grbl firmware sources at {}", src.display())));
            }
            if !on_path("cc") && !on_path("gcc") {
                return Ok(Err("no C compiler (cc) to build the Grbl firmware".into()));
            }
            if !on_path("make") {
                return Ok(Err("no make to build the Grbl firmware".into()));
            }
            // Named by the edits, so a change to them builds afresh.
            let mut h = std::collections::hash_map::DefaultHasher::new();
            std::hash::Hash::hash(&(HARNESS_EDITS, ISR_LOCK, SIM_WAIT), &mut h);
            let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
                .join(format!("grbl-patched-{:016x}", std::hash::Hasher::finish(&h)));
            let exe = out.join("grbl_sim.exe");
            // Built before from these edits (the sources are read-only): reuse it.
            if exe.is_file() && out.join("EEPROM.DAT").is_file() {
                return Ok(Ok(out));
            }
            // One build at a time across test processes: a lock directory.
            let lock = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("grbl.lock");
            let waited = Instant::now();
            while std::fs::create_dir(&lock).is_err() {
                if exe.is_file() {
                    return Ok(Ok(out));
                }
                if waited.elapsed() > Duration::from_secs(300) {
                    let _ = std::fs::remove_dir(&lock); // a stale lock
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            let tmp =
                PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("grbl.build.{}", std::process::id()));
            let result = build_patched(&src, &tmp).and_then(|()| {
                let _ = std::fs::remove_dir_all(&out);
                std::fs::rename(&tmp, &out).map(|_| out.clone()).map_err(|e| e.to_string())
            });
            let _ = std::fs::remove_dir(&lock);
            result.map(Ok)
        })
        .as_ref()
        .map(|r| r.as_deref().map_err(String::as_str))
        .map_err(String::as_str)
}

/// Edits to a copy of the firmware's sources that put right three faults of the grbl-sim host
/// harness (the firmware's own code is untouched but for where it takes the lock below).
///
/// First, the one thing an AVR gives Grbl that the harness does not: an interrupt never runs
/// while the main program is inside `cli()`, and the main program never runs while an interrupt
/// does. The harness runs the interrupts in a second host thread, so without help the two
/// interleave: a flag set by the stepper interrupt (`EXEC_CYCLE_STOP`) is lost to the main
/// program's read-modify-write of the same byte, and the machine stays in Run with its stepper
/// stopped; the serial interrupt switches its transmitter off just after the main program queued a
/// byte, and once the transmit buffer is full Grbl answers nothing again. Both were seen here (a
/// demo stuck in Run for twenty minutes; a CI run where Grbl stopped answering mid-plot).
///
/// The build copies the sources and adds one recursive lock: the harness holds it while an
/// interrupt runs; the main program holds it where Grbl relies on interrupts being held off (its
/// `cli()` sections, queueing a byte with the transmitter's enable, waking the stepper).
/// Each edit must match exactly where it is expected, so a change of firmware fails loudly.
const HARNESS_EDITS: &[(&str, &str, &str, usize)] = &[
    ("grbl/system.c", "  cli();\n", "  sim_isr_enter();\n", 8),
    ("grbl/system.c", "  SREG = sreg;\n", "  sim_isr_exit(); (void)sreg;\n", 8),
    ("grbl/serial.c", "  // Store data and advance head\n", "  sim_isr_enter();\n", 1),
    ("grbl/serial.c", "  UCSR0B |=  (1 << UDRIE0);\n", "  UCSR0B |=  (1 << UDRIE0);\n  sim_isr_exit();\n", 1),
    (
        "grbl/stepper.c",
        "  TIMSK1 |= (1<<OCIE1A);\n",
        "  sim_isr_enter(); TIMSK1 |= (1<<OCIE1A); sim_isr_exit();\n",
        1,
    ),
    (
        "grbl/stepper.c",
        "  TIMSK1 &= ~(1<<OCIE1A); // Disable Timer1 interrupt\n",
        "  sim_isr_enter(); TIMSK1 &= ~(1<<OCIE1A); sim_isr_exit();\n",
        1,
    ),
    ("grbl/sim/avr/interrupt.c", "compa_vect[i]();", "sim_isr_enter(); compa_vect[i](); sim_isr_exit();", 1),
    ("grbl/sim/avr/interrupt.c", "compb_vect[i]();", "sim_isr_enter(); compb_vect[i](); sim_isr_exit();", 1),
    ("grbl/sim/avr/interrupt.c", "ovf_vect[i]();", "sim_isr_enter(); ovf_vect[i](); sim_isr_exit();", 1),
    (
        "grbl/sim/serial.c",
        "interrupt_SERIAL_UDRE();",
        "sim_isr_enter(); interrupt_SERIAL_UDRE(); sim_isr_exit();",
        1,
    ),
    (
        "grbl/sim/serial.c",
        "interrupt_SERIAL_RX();",
        "sim_isr_enter(); interrupt_SERIAL_RX(); sim_isr_exit();",
        1,
    ),
    // Grbl's main loop reads its receive buffer a byte at a time; the harness made it sleep before
    // each byte (to give the interrupt thread a turn on one core), which costs it 50–100 µs of the
    // host's clock a byte — on the firmware's clock, running faster, a few milliseconds a line that
    // an AVR spends far less on. Only seen where the firmware waits on its main loop: after each
    // pen change's dwell (20 ms each in the wireframe test).
    (
        "grbl/sim/serial.c",
        "  platform_sleep(0);\n  return orig_serial_read();",
        "  return orig_serial_read();",
        1,
    ),
    // Dwells (`G4`, and the delays of Grbl's own code) on the firmware's clock: the harness slept
    // the wall-clock time its nominal speed-up gives, so on a machine slower than that a `G4 P0.15`
    // took a third of its time on the firmware's clock (found by the wireframe test: 6 % short).
    (
        "grbl/sim/util/delay.c",
        "platform_sleep(i*1000/sim.speedup);",
        "sim_wait_ticks((uint64_t)i * (F_CPU / 1000));",
        1,
    ),
    (
        "grbl/sim/util/delay.c",
        "platform_sleep(i/sim.speedup);",
        "sim_wait_ticks((uint64_t)i * (F_CPU / 1000000));",
        1,
    ),
    // Limit switches for homing: with `SIM_SWITCH_STEPS` set, an axis's switch is closed from
    // that many steps (its position) upward — where a homing cycle, seeking toward +, finds it,
    // pulls off and finds it again. The harness has no switches otherwise (every one reads closed).
    (
        "grbl/limits.c",
        "  uint8_t limit_state = 0;\n  uint8_t pin = (LIMIT_PIN & LIMIT_MASK);\n",
        "  uint8_t limit_state = 0;\n  if (sim_switch_steps() > 0) {\n    uint8_t i;\n    for (i = 0; i < N_AXIS; i++) { if (sys_position[i] >= sim_switch_steps()) { limit_state |= (1 << i); } }\n    return limit_state;\n  }\n  uint8_t pin = (LIMIT_PIN & LIMIT_MASK);\n",
        1,
    ),
];

/// The lock itself, appended to the harness's system_declares.c (linked into both its programs).
const ISR_LOCK: &str = "
#include <pthread.h>
/* Recursive per thread: an interrupt sets Grbl's flags through the same cli() sections. */
static pthread_mutex_t sim_isr_mutex = PTHREAD_MUTEX_INITIALIZER;
__thread int sim_isr_depth;
void sim_isr_enter(void) { if (sim_isr_depth++ == 0) pthread_mutex_lock(&sim_isr_mutex); }
void sim_isr_exit(void) { if (--sim_isr_depth == 0) pthread_mutex_unlock(&sim_isr_mutex); }
/* Where the limit switches close, in steps (0: no switches), from SIM_SWITCH_STEPS. */
#include <stdlib.h>
long sim_switch_steps(void) {
  static long steps = -1;
  if (steps < 0) { const char *e = getenv(\"SIM_SWITCH_STEPS\"); steps = e ? atol(e) : 0; }
  return steps;
}
";

/// A wait on the firmware's clock, appended to the harness's util/delay.c. Never with the lock
/// held (an interrupt, or a `cli()` section): the clock could not advance.
const SIM_WAIT: &str = "
extern __thread int sim_isr_depth;
void sim_wait_ticks(uint64_t ticks) {
  if (sim_isr_depth > 0) { return; }
  uint64_t end = sim.masterclock + ticks;
  while (*(volatile uint64_t *)&sim.masterclock < end) { platform_sleep(20); }
}
";

fn copy_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_tree(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), &target)?;
            let mut perms = std::fs::metadata(&target)?.permissions();
            #[allow(clippy::permissions_set_readonly_false)] // a private copy, to be edited
            perms.set_readonly(false);
            std::fs::set_permissions(&target, perms)?;
        }
    }
    Ok(())
}

/// Builds the firmware from a copy of `src` with [`HARNESS_EDITS`] applied, into `out`.
fn build_patched(src: &Path, out: &Path) -> Result<(), String> {
    let copy = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("grbl.src.{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&copy);
    copy_tree(src, &copy).map_err(|e| format!("cannot copy the firmware sources: {e}"))?;
    let declare = "#include <stdint.h>\nvoid sim_isr_enter(void);\nvoid sim_isr_exit(void);\nvoid sim_wait_ticks(uint64_t ticks);\nlong sim_switch_steps(void);\n";
    let mut edited: Vec<&str> = Vec::new();
    for &(file, find, replace, times) in HARNESS_EDITS {
        let path = copy.join(file);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{file}: {e}"))?;
        let found = text.matches(find).count();
        if found != times {
            return Err(format!(
                "{file}: expected {times} of {find:?}, found {found}: not the Grbl 1.1h sources"
            ));
        }
        let mut text = text.replace(find, replace);
        if !edited.contains(&file) {
            text.insert_str(0, declare);
            edited.push(file);
        }
        std::fs::write(&path, text).map_err(|e| format!("{file}: {e}"))?;
    }
    for (file, code) in [("grbl/sim/system_declares.c", ISR_LOCK), ("grbl/sim/util/delay.c", SIM_WAIT)] {
        let path = copy.join(file);
        let mut text = std::fs::read_to_string(&path).map_err(|e| format!("{file}: {e}"))?;
        text.push_str(code);
        std::fs::write(&path, text).map_err(|e| format!("{file}: {e}"))?;
    }
    let built = Command::new("bash")
        .arg(copy.join("build.sh"))
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output();
    let _ = std::fs::remove_dir_all(&copy);
    match built {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!(
            "the Grbl firmware did not build: {}",
            String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("")
        )),
        Err(e) => Err(format!("cannot run build.sh: {e}")),
    }
}

/// The firmware eats a core while it runs: one firmware test at a time.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static ONE: Mutex<()> = Mutex::new(());
    ONE.lock().unwrap_or_else(|e| e.into_inner())
}

/// A running firmware on a pseudo-terminal: `port` is the end penplot opens.
struct Firmware {
    child: Child,
    /// The test's own handle on penplot's end: kept open so that the firmware keeps running between
    /// two penplot runs (it stops when the last handle closes).
    tty: TTYPort,
    port: String,
    dir: tempfile::TempDir,
}

fn cloexec(fd: &impl AsRawFd) {
    // SAFETY: fcntl on a descriptor this test owns, setting only FD_CLOEXEC.
    unsafe {
        libc::fcntl(fd.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC);
    }
}

impl Firmware {
    /// Starts the firmware, waits for its banner and applies `settings` (`$120=100`…).
    fn start(build: &Path, settings: &[&str]) -> Firmware {
        Firmware::start_with(build, settings, None)
    }

    /// [`Firmware::start`] with limit switches closing `switch_steps` steps up each axis (for
    /// homing; see [`HARNESS_EDITS`]).
    fn start_with(build: &Path, settings: &[&str], switch_steps: Option<u32>) -> Firmware {
        let dir = tempfile::tempdir().unwrap();
        std::fs::copy(build.join("EEPROM.DAT"), dir.path().join("EEPROM.DAT")).unwrap();
        let (master, mut tty) = TTYPort::pair().expect("a pseudo-terminal");
        // Neither end may leak into other processes (penplot): the firmware's death must close the link.
        cloexec(&master);
        cloexec(&tty);
        let port = tty.name().expect("the pty's name");
        // SAFETY: the descriptor is the master end of the pair, owned from here on by this OwnedFd.
        let master = unsafe { OwnedFd::from_raw_fd(master.into_raw_fd()) };
        let stdout = master.try_clone().unwrap();
        let child = Command::new(build.join("grbl_sim.exe"))
            .args(["-n", "-t", SPEEDUP, "-r", "0", "-s", "/dev/null", "-b", "blocks.out"])
            .current_dir(dir.path())
            .env("SIM_EXEC_LOG", dir.path().join("exec.out"))
            .env("SIM_SWITCH_STEPS", switch_steps.unwrap_or(0).to_string())
            .stdin(Stdio::from(master))
            .stdout(Stdio::from(stdout))
            .stderr(Stdio::null())
            .spawn()
            .expect("grbl_sim.exe starts");
        tty.set_timeout(Duration::from_millis(200)).unwrap();
        let mut fw = Firmware { child, tty, port, dir };
        fw.expect_line(|l| l.starts_with("Grbl 1.1"), "the banner");
        for s in settings {
            fw.tty.write_all(format!("{s}\n").as_bytes()).unwrap();
            fw.expect_line(|l| l == "ok", s);
        }
        fw
    }

    /// Reads the firmware's lines until one matches (it ignores input for its first simulated second
    /// and may run slower than the wall clock on a busy machine: a generous limit, not a timing).
    fn expect_line(&mut self, want: impl Fn(&str) -> bool, what: &str) {
        let limit = Instant::now() + Duration::from_secs(120);
        let mut text = Vec::new();
        let mut b = [0u8; 256];
        while Instant::now() < limit {
            match self.tty.read(&mut b) {
                Ok(n) => text.extend_from_slice(&b[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) => panic!("reading the firmware: {e}"),
            }
            while let Some(i) = text.iter().position(|&c| c == b'\n') {
                let line: Vec<u8> = text.drain(..=i).collect();
                let line = String::from_utf8_lossy(&line).trim().to_string();
                assert!(!line.starts_with("error") && !line.starts_with("ALARM"), "{what}: {line}");
                if want(&line) {
                    return;
                }
            }
        }
        panic!("no answer from the firmware for {what}");
    }

    /// Lets a new penplot open the port: it sets the tty exclusive, which would otherwise stay set
    /// while the test holds it open.
    fn release(&self) {
        // SAFETY: TIOCNXCL on a tty descriptor this test owns.
        unsafe {
            libc::ioctl(self.tty.as_raw_fd(), libc::TIOCNXCL);
        }
    }

    fn penplot(&self, args: &[&str], cwd: &Path) -> Child {
        self.release();
        Command::new(env!("CARGO_BIN_EXE_penplot"))
            .args(args)
            .args(["--port", &self.port])
            .current_dir(cwd)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    }

    fn exec_log(&self) -> String {
        std::fs::read_to_string(self.dir.path().join("exec.out")).unwrap_or_default()
    }

    /// Waits until the execution log satisfies `done` (the firmware flushes it line by line).
    fn wait_log(&self, what: &str, done: impl Fn(&Log) -> bool) -> Log {
        let limit = Instant::now() + Duration::from_secs(300);
        loop {
            let log = Log::parse(&self.exec_log());
            if done(&log) {
                return log;
            }
            assert!(Instant::now() < limit, "the firmware's log never showed {what}");
            std::thread::sleep(Duration::from_millis(5)); // polling a file, not a timing
        }
    }
}

impl Drop for Firmware {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One event of the firmware's execution log.
#[derive(Clone, Debug)]
enum Event {
    /// The stepper started a planner block: firmware time, position (steps), pen PWM.
    Block { t: f64, at: (i64, i64), pwm: i64 },
    /// The machine state changed: firmware time, state, position.
    State { t: f64, state: u32, at: (i64, i64) },
    /// The pen's PWM changed (`M3 S…`/`M5`): firmware time.
    Pen { t: f64 },
}

struct Log {
    events: Vec<Event>,
}

/// An executed block: from, to (steps), pen down, firmware seconds.
type Executed = ((i64, i64), (i64, i64), bool, f64);

impl Log {
    fn parse(text: &str) -> Log {
        let mut events = Vec::new();
        // Only whole lines (the firmware may be writing the last one).
        let whole = text.rfind('\n').map_or("", |i| &text[..i]);
        for l in whole.lines() {
            let f: Vec<&str> = l.split_whitespace().collect();
            let num = |i: usize| f.get(i).and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
            match f.first() {
                Some(&"B") => events.push(Event::Block {
                    t: num(1),
                    at: (num(2) as i64, num(3) as i64),
                    pwm: num(5) as i64,
                }),
                Some(&"S") => events.push(Event::State {
                    t: num(1),
                    state: num(2) as u32,
                    at: (num(3) as i64, num(4) as i64),
                }),
                Some(&"P") => events.push(Event::Pen { t: num(1) }),
                _ => {}
            }
        }
        Log { events }
    }

    fn blocks(&self) -> usize {
        self.events.iter().filter(|e| matches!(e, Event::Block { .. })).count()
    }

    fn states(&self) -> Vec<u32> {
        self.events
            .iter()
            .filter_map(|e| if let Event::State { state, .. } = e { Some(*state) } else { None })
            .collect()
    }

    /// Firmware seconds from the start of the first block to the last state change (Idle at the
    /// end of the job): the time the machine took, on its own clock.
    fn executed_seconds(&self) -> f64 {
        let first =
            self.events.iter().find_map(|e| if let Event::Block { t, .. } = e { Some(*t) } else { None });
        let last =
            self.events
                .iter()
                .rev()
                .find_map(|e| if let Event::State { t, .. } = e { Some(*t) } else { None });
        match (first, last) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The stepper's idle time between the first block and the end of the job: `(all, starved)`
    /// in firmware seconds. A pen change makes Grbl wait for its planner to empty (a spindle
    /// change synchronises) and dwell, so an idle spell with a pen change in it is the job's own;
    /// one without is the planner run dry — the stream did not keep it fed.
    fn idle_seconds(&self) -> (f64, f64) {
        let (mut all, mut starved) = (0.0, 0.0);
        let mut since: Option<(f64, bool)> = None; // idle since, a pen change in it
        let (mut started, mut pen_at) = (false, f64::NEG_INFINITY);
        for e in &self.events {
            match *e {
                Event::Block { .. } => started = true,
                Event::Pen { t } => {
                    pen_at = t;
                    if let Some((_, pen)) = since.as_mut() {
                        *pen = true;
                    }
                }
                // The log gives the pen change the tick the idle spell starts in, just before it.
                Event::State { t, state, .. } if started => match (state, since) {
                    (0, None) => since = Some((t, pen_at >= t - 1e-3)),
                    (s, Some((t0, pen))) if s != 0 => {
                        all += t - t0;
                        if !pen {
                            starved += t - t0;
                        }
                        since = None;
                    }
                    _ => {}
                },
                _ => {}
            }
        }
        (all, starved)
    }

    /// Idle after having moved: the firmware has nothing left to do.
    fn finished(&self) -> bool {
        self.blocks() > 0 && matches!(self.events.last(), Some(Event::State { state: 0, .. }))
    }

    /// The executed blocks as segments in steps, `(from, to, pen down, firmware seconds)`: each runs
    /// from where its block started to the last position logged before the next block.
    fn segments(&self) -> Vec<Executed> {
        let mut out: Vec<Executed> = Vec::new();
        let mut open: Option<((i64, i64), bool, f64)> = None;
        let mut last = ((0, 0), 0.0);
        for e in &self.events {
            match *e {
                Event::Block { t, at, pwm } => {
                    if let Some((from, down, t0)) = open.take() {
                        out.push((from, at, down, t - t0));
                    }
                    open = Some((at, pwm > 0, t));
                    last = (at, t);
                }
                Event::State { t, at, .. } => last = (at, t),
                Event::Pen { .. } => {}
            }
        }
        if let Some((from, down, t0)) = open {
            out.push((from, last.0, down, last.1 - t0));
        }
        out
    }
}

/// The pen-down segments of a G-code text, in steps (as Grbl rounds its targets), zero-step ones
/// left out (Grbl plans no block for them).
fn drawn_segments(gcode: &str) -> Vec<((i64, i64), (i64, i64))> {
    let (mut x, mut y, mut down) = (0i64, 0i64, false);
    let mut out = Vec::new();
    for l in gcode.lines() {
        let l = l.split(';').next().unwrap_or("").trim();
        if l.starts_with("M3") {
            down = true;
        } else if l.starts_with("M5") {
            down = false;
        }
        if !(l.starts_with("G0 ") || l.starts_with("G1 ")) {
            continue;
        }
        let word = |c: char| {
            l.split_whitespace().find(|w| w.starts_with(c)).and_then(|w| w[1..].parse::<f64>().ok())
        };
        let nx = word('X').map_or(x, |v| (v * STEPS_PER_MM).round() as i64);
        let ny = word('Y').map_or(y, |v| (v * STEPS_PER_MM).round() as i64);
        if down && l.starts_with("G1") && (nx, ny) != (x, y) {
            out.push(((x, y), (nx, ny)));
        }
        (x, y) = (nx, ny);
    }
    out
}

/// Whether two block starts are the same place, allowing for the few millimetres a loaded host
/// can make the harness's stepper lose (PATCH 5) on a pen-up move, which no segment records.
fn start_near(a: (i64, i64), b: (i64, i64)) -> bool {
    (a.0 - b.0).abs() <= 1000 && (a.1 - b.1).abs() <= 1000
}

/// How far a pen-up travel that moved `moved` steps fell short of the `planned` ones, as a
/// vector (`moved − planned`), where it ran along the planned way and stopped at least half-way
/// and no further than planned — the harness's stepper losing steps (PATCH 5), not a travel
/// elsewhere (`None`: the comparison then stands as it is).
fn travel_loss(moved: (i64, i64), planned: (i64, i64)) -> Option<(i64, i64)> {
    if planned == (0, 0) || moved == planned {
        return None;
    }
    run_along(moved, planned)
        .filter(|s| (0.5..=1.0 + 1e-9).contains(s))
        .map(|_| (moved.0 - planned.0, moved.1 - planned.1))
}

/// How far the steps `moved` run along `planned`, as a fraction of it, where they keep to its
/// line (within 2 steps and 1 % of its length across it); `None` where they leave it.
fn run_along(moved: (i64, i64), planned: (i64, i64)) -> Option<f64> {
    let (d, v) = (planned.0 as f64, planned.1 as f64);
    let (w, z) = (moved.0 as f64, moved.1 as f64);
    let len2 = d * d + v * v;
    let s = (w * d + z * v) / len2.max(1.0);
    let off = (w * v - z * d).abs() / len2.sqrt().max(1.0);
    (off <= 2.0 + 0.01 * len2.sqrt()).then_some(s)
}

/// Whether `x` is a piece of `e` from its start (a block cut short by a hold), compared by shape:
/// its steps run along `e`'s direction, no further than `e`.
fn part_of(x: ((i64, i64), (i64, i64)), e: ((i64, i64), (i64, i64))) -> bool {
    let (w, d) = ((x.1 .0 - x.0 .0, x.1 .1 - x.0 .1), (e.1 .0 - e.0 .0, e.1 .1 - e.0 .1));
    start_near(x.0, e.0) && run_along(w, d).is_some_and(|s| (-0.01..=1.01).contains(&s))
}

/// Checks the firmware drew every pen-down segment of `gcode`, in order, with repeats (a resume
/// drawing again what the planner held) of at most `max_repeats` blocks. Returns (blocks drawn,
/// repeats).
///
/// The harness's stepper sometimes ends a block a few steps short (around its starvation freezes,
/// PATCH 5: seen 240 steps of 62,500 on a 250 mm move), and once in the 10,000 lines on an idle
/// machine one 0.6 mm chord was executed 22 steps off its vector (142, 49 for 133, 69) after 21
/// steps of drift; Grbl's planner does not know, so every later position is off by as much. The
/// check follows that drift: each block is compared from the drifted start, its end within 2 steps
/// plus 25 % of its length. (Consecutive chords of the 10,000-line job differ by 8 steps, so the
/// order is told by the count and the starts, not by a chord's vector alone.) A reset ends the
/// drift — Grbl then plans from the position of its motors — so a block at the segment's own steps
/// is the segment too.
///
/// A pen-up travel can lose steps too (seen: 1,199 of a 19,000-step travel), which moves the next
/// segment's start beyond [`start_near`]. The harness's own step count of the travel says how
/// many: where the travel ran along the way from the last segment's end to this one's start,
/// stopping short ([`travel_loss`]), its shortfall is carried as drift — no wider tolerance.
fn check_drawn(log: &Log, gcode: &str, max_repeats: usize) -> (usize, usize) {
    let want = drawn_segments(gcode);
    // The pen-down blocks, each with the steps the pen-up blocks before it moved in all.
    let mut got = Vec::new();
    let mut travels = Vec::new();
    let mut travel = (0i64, 0i64);
    for s in log.segments() {
        if s.2 && s.0 != s.1 {
            got.push(s);
            travels.push(std::mem::take(&mut travel));
        } else if !s.2 {
            travel = (travel.0 + s.1 .0 - s.0 .0, travel.1 + s.1 .1 - s.0 .1);
        }
    }
    let (mut j, mut repeats) = (0usize, 0usize);
    let mut drift = (0i64, 0i64);
    // Under load the harness's stepper thread has also been seen to step one axis the wrong way
    // for one block (at an apex, where that axis turns; the ISR race of its README), so a block
    // whose start matches and whose per-axis step counts match, whatever their signs, is the
    // segment too: the drift then carries the error into the next comparison.
    let ends_near = |x: ((i64, i64), (i64, i64)), e: ((i64, i64), (i64, i64))| {
        let len = ((e.1 .0 - e.0 .0) as f64).hypot((e.1 .1 - e.0 .1) as f64);
        let tol = 2.0 + 0.25 * len;
        let (dx, dy) = (x.1 .0 - x.0 .0, x.1 .1 - x.0 .1);
        let (ex, ey) = (e.1 .0 - e.0 .0, e.1 .1 - e.0 .1);
        let same = ((dx - ex) as f64).hypot((dy - ey) as f64) <= tol;
        let mirrored = ((dx.abs() - ex.abs()) as f64).hypot((dy.abs() - ey.abs()) as f64) <= tol;
        start_near(x.0, e.0) && (same || mirrored)
    };
    for (k, x) in got.iter().enumerate() {
        let raw = ((x.0 .0, x.0 .1), (x.1 .0, x.1 .1));
        let x = ((x.0 .0 - drift.0, x.0 .1 - drift.1), (x.1 .0 - drift.0, x.1 .1 - drift.1));
        if j < want.len() && ends_near(x, want[j]) {
            drift = (drift.0 + x.1 .0 - want[j].1 .0, drift.1 + x.1 .1 - want[j].1 .1);
            j += 1;
        } else if j < want.len() && drift != (0, 0) && ends_near(raw, want[j]) {
            // The segment at its own steps: a reset (the hold-and-reset of a stop, or one in
            // motion) makes Grbl plan from where its motors are, which ends the drift.
            drift = (raw.1 .0 - want[j].1 .0, raw.1 .1 - want[j].1 .1);
            j += 1;
        } else if j > 0
            && j < want.len()
            && travel_loss(travels[k], (want[j].0 .0 - want[j - 1].1 .0, want[j].0 .1 - want[j - 1].1 .1))
                .is_some_and(|e| {
                    ends_near(((x.0 .0 - e.0, x.0 .1 - e.1), (x.1 .0 - e.0, x.1 .1 - e.1)), want[j])
                })
        {
            // The travel before the segment stopped short, and the segment was drawn from
            // there: the drift is again where the block ended against where the segment ends.
            drift = (drift.0 + x.1 .0 - want[j].1 .0, drift.1 + x.1 .1 - want[j].1 .1);
            j += 1;
        } else if j < want.len() && part_of(x, want[j]) {
            // A block that ended short: cut by a hold (the resume draws it again whole), or —
            // under load — by the harness's stepper losing steps (PATCH 5), after which the
            // firmware goes on with the next segment from where it stopped. The next block tells
            // which: if it is the next segment once the shortfall is carried as drift, this one
            // was the segment, drawn short.
            let d2 = (drift.0 + x.1 .0 - want[j].1 .0, drift.1 + x.1 .1 - want[j].1 .1);
            let next_follows = got.get(k + 1).zip(want.get(j + 1)).is_some_and(|(y, w)| {
                let y = ((y.0 .0 - d2.0, y.0 .1 - d2.1), (y.1 .0 - d2.0, y.1 .1 - d2.1));
                ends_near(y, *w) || part_of(y, *w)
            });
            if next_follows {
                drift = d2;
                j += 1;
            }
        } else if (j.saturating_sub(4 * PLANNER)..j).any(|i| {
            // A repeat after the resume, whose reset may have put the harness's step count back
            // in step with the firmware's position (so compared with and without the drift).
            ends_near(x, want[i]) || part_of(x, want[i]) || ends_near(raw, want[i]) || part_of(raw, want[i])
        }) {
            repeats += 1;
        } else {
            panic!(
                "executed block {k} {x:?} (drift {drift:?}) is not the next segment of the drawing ({j}: {:?}); executed {:?}; wanted {:?}",
                want.get(j),
                &got[..(k + 1).min(got.len())],
                &want[..(j + 3).min(want.len())]
            );
        }
    }
    assert_eq!(j, want.len(), "the firmware drew {j} of the {} pen-down segments", want.len());
    assert!(repeats <= max_repeats, "{repeats} blocks drawn twice (at most {max_repeats})");
    (got.len(), repeats)
}

/// The G-code penplot streams for `input` on `device` (the same conversion as `plot`).
fn gcode_of(input: &str, device: &str, cwd: &Path) -> String {
    let out = cwd.join("job.gcode");
    let o = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["render", input, "--device", device, "-o"])
        .arg(&out)
        .current_dir(cwd)
        .output()
        .unwrap();
    assert!(o.status.success(), "render: {}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(out).unwrap()
}

fn finish(child: Child) -> (i32, String) {
    let o: Output = child.wait_with_output().unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// A scene of straight strokes, written to `dir/name`.
fn scene(dir: &Path, name: &str, strokes: &[Vec<[f64; 2]>]) -> String {
    let mut s = String::from("[page]\nsize = \"a4\"\nlandscape = true\nmargin = 0.0\n");
    for p in strokes {
        let pts: Vec<String> = p.iter().map(|q| format!("[{}, {}]", q[0], q[1])).collect();
        s.push_str(&format!("\n[[curve]]\ntype = \"polyline\"\npoints = [{}]\npen = 1\n", pts.join(", ")));
    }
    std::fs::write(dir.join(name), s).unwrap();
    name.to_string()
}

/// Plots `input` with `plot --device grbl-servo` on a fresh firmware and checks it from the
/// execution log: every pen-down segment drawn in order, no Alarm, the stream never letting the
/// planner run dry, and the plot-time model within 3 % of the firmware's clock.
fn plots_in_its_predicted_time(name: &str, input: &str) {
    let build = firmware_or_fail();
    let _one = serial();
    let t0 = Instant::now();
    let fw = Firmware::start(build, &[]);
    let work = tempfile::tempdir().unwrap();
    let gcode = gcode_of(input, "grbl-servo", work.path());
    let (code, err) = finish(fw.penplot(&["plot", input, "--device", "grbl-servo"], work.path()));
    assert_eq!(code, 0, "{err}");
    let log = fw.wait_log("the end of the job", Log::finished);
    let (blocks, _) = check_drawn(&log, &gcode, 0);
    assert!(!log.states().contains(&STATE_ALARM), "no Alarm");
    let fw_s = log.executed_seconds();
    let predicted = predicted_seconds(&gcode);
    if let Some(d) = std::env::var_os("PENPLOT_FIRMWARE_DUMP") {
        std::fs::write(Path::new(&d).join(format!("{name}.gcode")), &gcode).unwrap();
        std::fs::write(Path::new(&d).join(format!("{name}.exec")), fw.exec_log()).unwrap();
    }
    let (idle, starved) = log.idle_seconds();
    println!(
        "{name}: {blocks} pen-down blocks drawn in order, {} blocks in all, {fw_s:.2} s of firmware time \
         (the model: {predicted:.2} s, {:+.2} %), stepper idle {:.2} % ({starved:.3} s starved), {:.1} s wall",
        log.blocks(),
        100.0 * (predicted / fw_s - 1.0),
        100.0 * idle / fw_s,
        t0.elapsed().as_secs_f64()
    );
    assert!(starved <= 0.01 * fw_s, "the stream let the planner run dry for {starved:.2} s");
    assert!(
        (predicted / fw_s - 1.0).abs() < 0.03,
        "the model says {predicted:.2} s, the firmware took {fw_s:.2} s"
    );
}

#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn the_demo_plots_on_the_real_firmware() {
    let demo = root().join("examples/demo.toml");
    plots_in_its_predicted_time("demo", demo.to_str().unwrap());
}

/// Two wireframes, hidden lines removed and dashed: many short strokes and pen lifts.
#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn a_wireframe_plots_on_the_real_firmware() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("wireframe.toml");
    std::fs::write(
        &scene,
        r#"[page]
size = "a4"
landscape = true

[[wireframe]]
model = "torus"
params = { radius = 30, tube = 10, segments = 24, rings = 12 }
rotate = [60, 0, 20]
projection = "perspective"
camera = { eye = [0, -200, 120], target = [0, 0, 0], up = [0, 0, 1], fov = 40 }
hidden = "remove"
at = [150, 100]
size = 90

[[wireframe]]
model = "cube"
params = { size = 2 }
projection = "isometric"
hidden = "dashed"
at = [60, 60]
size = 50
"#,
    )
    .unwrap();
    plots_in_its_predicted_time("wireframe", scene.to_str().unwrap());
}

/// The plot-time model's seconds for a G-code job on `grbl-servo` (Grbl's planner on the host,
/// with the profile's limits, which are the firmware's settings).
fn predicted_seconds(gcode: &str) -> f64 {
    let p = penplot::profile::Profile::find("grbl-servo").unwrap();
    penplot::motion::gcode_time(gcode, p.gcode.as_ref(), &penplot::motion::Limits::of(&p))
}

/// 10,000 lines of G-code (20 strokes of 500 points: circles of 0.6 mm chords turning 3° a step, with
/// a 90° corner after each, so both the look-ahead and the junction rule matter), streamed
/// with `plot` to the firmware: every block executed in order, none twice, the planner never run
/// dry by the stream (the stepper idle only at pen changes), and the plot-time model close to the
/// firmware's clock.
///
/// The harness runs the firmware's clock as fast as this machine allows (two to three times the
/// wall clock here), so the host must answer `ok`s faster than for a real machine: 200 lines a
/// wall second.
#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn ten_thousand_lines_run_in_order_in_the_predicted_time() {
    let build = firmware_or_fail();
    let _one = serial();
    let fw = Firmware::start(build, &[]);
    let work = tempfile::tempdir().unwrap();
    let strokes: Vec<Vec<[f64; 2]>> = (0..20)
        .map(|k| {
            let (mut x, mut y) = (40.0 + 55.0 * (k % 5) as f64, 35.0 + 45.0 * (k / 5) as f64);
            let mut heading = k as f64;
            (0..500)
                .map(|i| {
                    let p = [x, y];
                    heading += if i % 120 == 119 { std::f64::consts::FRAC_PI_2 } else { 3f64.to_radians() };
                    x += 0.6 * heading.cos();
                    y += 0.6 * heading.sin();
                    p
                })
                .collect()
        })
        .collect();
    let input = scene(work.path(), "arcs.toml", &strokes);
    let gcode = gcode_of(&input, "grbl-servo", work.path());
    let lines = gcode.lines().filter(|l| l.starts_with("G1")).count();
    assert!(lines >= 9_900, "{lines} G1 lines");
    let (code, err) = finish(fw.penplot(&["plot", &input, "--device", "grbl-servo"], work.path()));
    assert_eq!(code, 0, "{err}");
    let log = fw.wait_log("the end of the job", Log::finished);
    let (blocks, repeats) = check_drawn(&log, &gcode, 0);
    assert_eq!(repeats, 0);
    assert!(!log.states().contains(&STATE_ALARM), "no Alarm");
    let fw_s = log.executed_seconds();
    let predicted = predicted_seconds(&gcode);
    if let Some(d) = std::env::var_os("PENPLOT_FIRMWARE_DUMP") {
        std::fs::write(Path::new(&d).join("10k.gcode"), &gcode).unwrap();
        std::fs::write(Path::new(&d).join("10k.exec"), fw.exec_log()).unwrap();
    }
    let (idle, starved) = log.idle_seconds();
    println!(
        "10k lines: {blocks} pen-down blocks drawn in order, {fw_s:.2} s of firmware time (the model: {predicted:.2} s, {:+.2} %), \
         stepper idle {:.2} % ({starved:.3} s starved)",
        100.0 * (predicted / fw_s - 1.0),
        100.0 * idle / fw_s
    );
    assert!(starved <= 0.01 * fw_s, "the stream let the planner run dry for {starved:.2} s");
    assert!(
        (predicted / fw_s - 1.0).abs() < 0.03,
        "the model says {predicted:.2} s, the firmware took {fw_s:.2} s"
    );
}

#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn a_sixty_second_move_is_not_a_dead_link() {
    let build = firmware_or_fail();
    let _one = serial();
    let t0 = Instant::now();
    let fw = Firmware::start(build, &[]);
    let work = tempfile::tempdir().unwrap();
    // The grbl-servo profile with a 4 mm/s pen: one 250 mm stroke is 62.5 s of silence from Grbl.
    let profile = std::fs::read_to_string(root().join("profiles/grbl-servo.toml"))
        .unwrap()
        .replace("name = \"grbl-servo\"", "name = \"grbl-slow\"")
        .replace("pen_down_mm_s = 50.0", "pen_down_mm_s = 4.0");
    std::fs::write(work.path().join("grbl-slow.toml"), profile).unwrap();
    let input = scene(work.path(), "long.toml", &[vec![[20.0, 100.0], [270.0, 100.0]]]);
    let gcode = gcode_of(&input, "./grbl-slow.toml", work.path());
    let (code, err) = finish(fw.penplot(&["plot", &input, "--device", "./grbl-slow.toml"], work.path()));
    assert_eq!(code, 0, "{err}");
    let log = fw.wait_log("the end of the long move", Log::finished);
    check_drawn(&log, &gcode, 0);
    let longest = log.segments().iter().map(|s| s.3).fold(0.0, f64::max);
    // Planned at 62.5 s; the harness's stepper may end it a little short under load (lost steps,
    // see `check_drawn`). What matters is that one silent block lasted far beyond the streamer's
    // 10 s of patience without an answer.
    assert!(longest >= 50.0, "the long move took {longest:.1} s of firmware time");
    println!(
        "long move: {longest:.1} s of firmware time in one block, {:.1} s wall",
        t0.elapsed().as_secs_f64()
    );
}

#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn ctrl_c_in_a_long_move_leaves_no_alarm_and_resume_finishes() {
    let build = firmware_or_fail();
    let _one = serial();
    let t0 = Instant::now();
    // A slow deceleration: 0.5 s from 50 mm/s, where a reset before the hold is over is ALARM:3.
    let fw = Firmware::start(build, &["$120=100", "$121=100"]);
    let work = tempfile::tempdir().unwrap();
    // Short strokes, one long stroke (5 s), more short strokes.
    let mut strokes: Vec<Vec<[f64; 2]>> =
        (0..6).map(|i| vec![[20.0 + 5.0 * i as f64, 20.0], [22.0 + 5.0 * i as f64, 30.0]]).collect();
    strokes.push(vec![[20.0, 100.0], [270.0, 100.0]]);
    strokes.extend((0..6).map(|i| vec![[200.0 + 5.0 * i as f64, 150.0], [202.0 + 5.0 * i as f64, 160.0]]));
    let input = scene(work.path(), "stop.toml", &strokes);
    let gcode = gcode_of(&input, "grbl-servo", work.path());
    // The long stroke's start, in steps.
    let long = drawn_segments(&gcode)
        .into_iter()
        .max_by_key(|s| (s.1 .0 - s.0 .0).abs() + (s.1 .1 - s.0 .1).abs())
        .unwrap();
    let args = ["plot", &input, "--device", "grbl-servo", "--checkpoint", "stop.checkpoint"];
    let child = fw.penplot(&args, work.path());
    // Ctrl-C once the stepper is in the long stroke.
    fw.wait_log("the long stroke", |l| {
        // Within 4 mm of its start: the harness's stepper may have drifted a few steps by then, and
        // no other stroke starts within 20 mm of it.
        l.events.iter().any(|e| {
            matches!(e, Event::Block { at, pwm, .. }
                if *pwm > 0 && (at.0 - long.0 .0).abs() <= 1000 && (at.1 - long.0 .1).abs() <= 1000)
        })
    });
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let (code, err) = finish(child);
    assert_eq!(code, 130, "Ctrl-C exits 130: {err}");
    assert!(err.contains("stopped by Ctrl-C"), "{err}");
    let log = Log::parse(&fw.exec_log());
    assert!(log.states().contains(&STATE_HOLD), "the stop was a feed hold in motion: {:?}", log.states());
    assert!(!log.states().contains(&STATE_ALARM), "no Alarm after the stop: {:?}", log.states());
    assert!(work.path().join("stop.checkpoint").is_file(), "a checkpoint was left");
    let blocks_before = log.blocks();
    // --resume finishes the drawing.
    let mut resume = args.to_vec();
    resume.push("--resume");
    let (code, err) = finish(fw.penplot(&resume, work.path()));
    assert_eq!(code, 0, "--resume: {err}");
    let log = fw.wait_log("the end of the resumed plot", |l| l.finished() && l.blocks() > blocks_before);
    assert!(!log.states().contains(&STATE_ALARM), "no Alarm: {:?}", log.states());
    let (drawn, repeats) = check_drawn(&log, &gcode, PLANNER);
    println!(
        "Ctrl-C and --resume: {drawn} pen-down blocks, all {} segments in order, {repeats} drawn again, no Alarm; {:.1} s wall",
        drawn_segments(&gcode).len(),
        t0.elapsed().as_secs_f64()
    );
}

#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn a_firmware_that_dies_mid_plot_is_detected() {
    let build = firmware_or_fail();
    let _one = serial();
    let t0 = Instant::now();
    let mut fw = Firmware::start(build, &[]);
    let work = tempfile::tempdir().unwrap();
    let demo = root().join("examples/demo.toml");
    let child = fw.penplot(&["plot", demo.to_str().unwrap(), "--device", "grbl-servo"], work.path());
    fw.wait_log("a few blocks", |l| l.blocks() >= 5);
    fw.child.kill().unwrap();
    fw.child.wait().unwrap();
    let (code, err) = finish(child);
    assert_eq!(code, 3, "a dead firmware is a device failure: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line: {err}");
    assert!(
        lines[0].contains("Grbl") && lines[0].contains("pen"),
        "says what happened and to the pen: {err}"
    );
    println!("killed firmware: exit 3, `{}`; {:.1} s wall", lines[0], t0.elapsed().as_secs_f64());
}

/// A profile whose pen command the firmware does not take (a typo in a user's profile: `M3 S3O`
/// for `M3 S30`): the real Grbl answers `error:N` for it, and the plot stops at once with one line
/// that names the line and the error, the pen lifted; once the profile is fixed, the plot draws
/// every stroke once.
#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn a_line_the_firmware_refuses_stops_the_plot_naming_it() {
    let build = firmware_or_fail();
    let _one = serial();
    let fw = Firmware::start(build, &[]);
    let work = tempfile::tempdir().unwrap();
    let profile = std::fs::read_to_string(root().join("profiles/grbl-servo.toml")).unwrap();
    assert!(profile.contains("pen_down = [\"M3 S30\"]"));
    let typo = work.path().join("my-plotter.toml");
    std::fs::write(
        &typo,
        profile
            .replace("name = \"grbl-servo\"", "name = \"my-plotter\"")
            .replace("pen_down = [\"M3 S30\"]", "pen_down = [\"M3 S3O\"]"),
    )
    .unwrap();
    let input =
        scene(work.path(), "two.toml", &[vec![[20.0, 20.0], [60.0, 20.0]], vec![[20.0, 40.0], [60.0, 40.0]]]);
    let (code, err) = finish(fw.penplot(&["plot", &input, "--device", typo.to_str().unwrap()], work.path()));
    assert_eq!(code, 3, "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line: {err}");
    assert!(
        lines[0].contains("`M3 S3O`") && lines[0].contains("error"),
        "names the line and the error: {err}"
    );
    let log = Log::parse(&fw.exec_log());
    assert!(log.segments().iter().all(|s| !s.2), "nothing was drawn with the pen down: {:?}", log.segments());
    // Nothing was confirmed drawn, so there is no checkpoint and the message says plot again (not
    // `--resume`, which would find none); with the profile fixed, both strokes are drawn once each.
    assert!(!lines[0].contains("--resume"), "{err}");
    std::fs::write(&typo, profile.replace("name = \"grbl-servo\"", "name = \"my-plotter\"")).unwrap();
    let gcode = gcode_of(&input, typo.to_str().unwrap(), work.path());
    let (code, err) = finish(fw.penplot(&["plot", &input, "--device", typo.to_str().unwrap()], work.path()));
    assert_eq!(code, 0, "{err}");
    let log = fw.wait_log("the end of the job", Log::finished);
    let (blocks, repeats) = check_drawn(&log, &gcode, 0);
    assert_eq!((blocks, repeats), (2, 0), "both strokes, once");
    println!("refused line: exit 3, `{}`; with the profile fixed: {blocks} strokes drawn", lines[0]);
}

/// Plots the demo on `fw`, resets the firmware (Ctrl-X on its line) a fifth of the way, and checks
/// the plot stopped as a device stop with its checkpoint (`checkpoint`, in `work`) kept. Returns the
/// plot's arguments (to resume with) and what it said.
fn reset_in_mid_demo(fw: &mut Firmware, work: &Path, checkpoint: &str) -> (Vec<String>, String) {
    let demo = root().join("examples/demo.toml");
    let args: Vec<String> =
        ["plot", demo.to_str().unwrap(), "--device", "grbl-servo", "--checkpoint", checkpoint]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let child = fw.penplot(&refs, work);
    fw.wait_log("a fifth of the demo", |l| l.blocks() >= 90);
    fw.tty.write_all(&[0x18]).unwrap();
    let (code, err) = finish(child);
    assert_eq!(code, 3, "a reset is a device stop: {err}");
    assert!(work.join(checkpoint).is_file(), "a checkpoint was left: {err}");
    (args, err)
}

/// The firmware reset in mid-plot (Ctrl-X on its line, as a reset button or a power dip does):
/// penplot notices (`ALARM:3`, a reset in motion, or the banner), says so in one line and keeps
/// its checkpoint; `--resume` finds
/// Grbl in Alarm (a reset in motion), unlocks it, and the drawing is finished with every segment
/// drawn, at most the planner's blocks twice.
#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn a_firmware_reset_mid_plot_is_found_and_the_plot_resumes() {
    let build = firmware_or_fail();
    let _one = serial();
    let mut fw = Firmware::start(build, &[]);
    let work = tempfile::tempdir().unwrap();
    let demo = root().join("examples/demo.toml");
    let demo = demo.to_str().unwrap();
    let gcode = gcode_of(demo, "grbl-servo", work.path());
    let (args, err) = reset_in_mid_demo(&mut fw, work.path(), "reset.checkpoint");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line: {err}");
    // Grbl reset in motion says `ALARM:3` before its banner: either is the reset found.
    assert!(
        (lines[0].contains("restarted") || lines[0].contains("ALARM:3")) && lines[0].contains("--resume"),
        "{err}"
    );
    let blocks_before = Log::parse(&fw.exec_log()).blocks();
    let mut resume: Vec<&str> = args.iter().map(String::as_str).collect();
    resume.push("--resume");
    let (code, err) = finish(fw.penplot(&resume, work.path()));
    assert_eq!(code, 0, "--resume: {err}");
    let log = fw.wait_log("the end of the resumed plot", |l| l.finished() && l.blocks() > blocks_before);
    let (drawn, repeats) = check_drawn(&log, &gcode, PLANNER);
    println!(
        "reset mid-plot: `{}`; resumed: {drawn} pen-down blocks, every segment in order, {repeats} drawn again",
        lines[0]
    );
}

/// A machine with homing (`$22=1`) reset in mid-plot cannot vouch for its position, so `--resume`
/// homes it (`$H`) before going on rather than unlocking it. The harness has no limit switches, so
/// the homing cycle fails (`ALARM:8` or `9`): the resume stops with one line saying so, and nothing more
/// is drawn.
#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn a_resume_after_a_reset_homes_a_machine_with_homing() {
    let build = firmware_or_fail();
    let _one = serial();
    let mut fw = Firmware::start(build, &[]);
    let work = tempfile::tempdir().unwrap();
    let (args, _) = reset_in_mid_demo(&mut fw, work.path(), "homing.checkpoint");
    // Homing on, as on a machine with switches (Grbl takes settings in Alarm).
    fw.tty.write_all(b"$22=1\n").unwrap();
    fw.expect_line(|l| l == "ok", "$22=1");
    let drawn_before = Log::parse(&fw.exec_log()).segments().iter().filter(|s| s.2).count();
    let mut resume: Vec<&str> = args.iter().map(String::as_str).collect();
    resume.push("--resume");
    let (code, err) = finish(fw.penplot(&resume, work.path()));
    assert_eq!(code, 3, "homing failed: {err}");
    // One error line (after the line saying where the resume starts); the harness's switch
    // inputs make the cycle fail at the pull-off (ALARM:8) or the search (ALARM:9).
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
    assert_eq!(lines.len(), 1, "one line: {err}");
    assert!(lines[0].contains("homing ($H) failed (ALARM:"), "says homing failed and why: {err}");
    let drawn_after = Log::parse(&fw.exec_log()).segments().iter().filter(|s| s.2).count();
    assert_eq!(drawn_after, drawn_before, "nothing drawn without a position");
    println!("homing resume: exit 3, `{}`", lines[0]);
}

/// Soft limits (`$20=1`, which needs homing, `$22=1`) on the real firmware: after a reset in
/// mid-plot, `--resume` homes the machine (switches one millimetre up each axis, so homing
/// succeeds and puts the machine at −1 mm, Grbl's travel being negative from home) and the
/// resume's first move, to positive coordinates, is outside the travel: Grbl raises `ALARM:2` on
/// that line, and the plot stops with one line naming the alarm and the line, its checkpoint kept.
#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn a_soft_limit_stops_the_plot_naming_the_line() {
    let build = firmware_or_fail();
    let _one = serial();
    // Homing seeks slowly ($25, mm/min): the switch is 3 s of firmware time away, the end of the
    // search quarter of an hour. The cycle's main loop sees the switch by polling; starved by the
    // host (the harness's PATCH 5), at the default 500 mm/min it could miss the whole search
    // (ALARM:9, once in CI). A homing the harness fails that way is its own flake, not the
    // behaviour under test: the scenario runs once more on a fresh firmware, and the soft limit
    // is asserted on a run whose homing succeeded.
    let mut attempt = 0;
    let (fw, work, code, err) = loop {
        attempt += 1;
        let mut fw = Firmware::start_with(build, &[], Some(250));
        let work = tempfile::tempdir().unwrap();
        let (args, _) = reset_in_mid_demo(&mut fw, work.path(), "soft.checkpoint");
        for s in ["$22=1", "$20=1", "$25=20"] {
            fw.tty.write_all(format!("{s}\n").as_bytes()).unwrap();
            fw.expect_line(|l| l == "ok", s);
        }
        let mut resume: Vec<&str> = args.iter().map(String::as_str).collect();
        resume.push("--resume");
        let (code, err) = finish(fw.penplot(&resume, work.path()));
        if attempt == 1 && err.contains("homing ($H) failed") {
            println!("the harness's homing failed ({}): once more", err.trim());
            continue;
        }
        break (fw, work, code, err);
    };
    assert_eq!(code, 3, "a soft limit is a device stop: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
    assert_eq!(lines.len(), 1, "one line: {err}");
    assert!(lines[0].contains("ALARM:2") && lines[0].contains("soft limit"), "names the alarm: {err}");
    assert!(lines[0].contains("at line `G"), "names the line: {err}");
    assert!(work.path().join("soft.checkpoint").is_file(), "the checkpoint is kept: {err}");
    // Homing ran (Grbl's state 4) and left the machine at −1 mm on each axis (−250 steps).
    let log = Log::parse(&fw.exec_log());
    assert!(log.states().contains(&4), "homed: {:?}", log.states());
    println!("soft limit: exit 3, `{}`", lines[0]);
}

/// The check of what the firmware drew follows a pen-up travel that lost steps by the harness's
/// own count of it, and still refuses a travel that went elsewhere (no firmware needed).
#[test]
fn the_check_follows_a_travel_that_lost_steps_and_refuses_one_that_went_elsewhere() {
    // Two strokes, 80 mm apart: a 19,000-step pen-up travel between them.
    let gcode = "G0 X0 Y0\nM3 S30\nG1 X10 Y0\nM5\nG0 X86 Y0\nM3 S30\nG1 X96 Y0\nM5\n";
    let log = |travel_end: (i64, i64)| {
        let b = |t: f64, at: (i64, i64), pwm: i64| Event::Block { t, at, pwm };
        let d = (travel_end.0 - 21500, travel_end.1);
        Log {
            events: vec![
                b(0.0, (0, 0), 1000),
                b(1.0, (2500, 0), 0),
                // The second stroke starts where the travel ended, and is drawn whole from there.
                b(2.0, travel_end, 1000),
                Event::State { t: 3.0, state: 0, at: (24000 + d.0, d.1) },
            ],
        }
    };
    // Exactly as planned; 1,199 steps short along the way (beyond start_near's 1,000).
    assert_eq!(check_drawn(&log((21500, 0)), gcode, 0).0, 2);
    assert_eq!(check_drawn(&log((20301, 0)), gcode, 0).0, 2);
    // A travel that ran off its way (1,500 steps across it) is not a loss of steps.
    let off = std::panic::catch_unwind(|| check_drawn(&log((20301, 1500)), gcode, 0));
    assert!(off.is_err(), "a travel elsewhere must not pass as lost steps");
}

/// The firmware built, or the reason it cannot be: for the tests that run only when asked
/// (`--ignored`, as `.ci/run` does), which fail with that reason rather than pass unseen.
fn firmware_or_fail() -> &'static Path {
    match firmware() {
        Ok(Ok(dir)) => dir,
        Ok(Err(why)) | Err(why) => panic!("the Grbl firmware cannot be run here: {why}"),
    }
}

/// How much of a status report's text depends on time, and is masked before comparing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Timed {
    /// Nothing: the report must be the firmware's to the character.
    No,
    /// The positions and the feed (the machine is moving, or stopped where timing put it).
    Motion,
    /// That, and which of `WCO:`/`Ov:` the report carries: after a poll of a number of reports
    /// that depends on time, Grbl's report counters do too (until the next reset).
    Counters,
}

/// One step of the probe.
#[derive(Clone, Copy, Debug)]
enum Probe {
    /// Bytes, then the replies up to `ok` or `error:N`.
    Line(&'static str),
    /// `?` and its report.
    Status(Timed),
    /// Real-time bytes that answer nothing, then the wait (on the execution log) until the
    /// machine is in this state (Grbl's `sys.state`).
    Realtime(&'static [u8], u8),
    /// Bytes (maybe none), then the replies up to this line.
    Until(&'static [u8], &'static str),
    /// `?` again until the report shows this; only that report is compared (masked for motion
    /// and counters).
    PollUntil(&'static str),
}

/// The probe: settings, every `$` command, the parser's state, a bad line of every error class,
/// real-time commands (status, hold and resume in motion and at rest, door, overrides, jog
/// cancel), a reset in motion and its alarm, `$X`, check mode, sleep, moves, an arc, offsets.
const PROBE: &[Probe] = {
    use Probe::*;
    use Timed::*;
    &[
        Status(No),
        Status(No),
        Status(No),
        Line("$$\n"),
        Line("$I\n"),
        Line("$G\n"),
        Line("$#\n"),
        Line("$\n"),
        Line("$N\n"),
        Line("$n0=g21 (set mm)\n"),
        Line("$N\n"),
        Line("$N0=\n"),
        Line("$I=penplot\n"),
        Line("$I\n"),
        Line("$120=500\n"),
        Line("$121 = 1000.0\n"),
        Line("$120=1000\n"),
        Line("$100=-5\n"),
        Line("$20=1\n"),
        Line("$0=2\n"),
        Line("$Z\n"),
        Line("$100\n"),
        Line("$x\n"),
        Line("\r"),
        Line("\n"),
        Line("; a comment\n"),
        Line("(a comment) g21\n"),
        Line("G1 X\n"),
        Line("1\n"),
        Line("G99\n"),
        Line("M99\n"),
        Line("G1.5 X1\n"),
        Line("G17 G18\n"),
        Line("G1 X10\n"),
        Line("G0 G1 X1\n"),
        Line("G0 X1 X2\n"),
        Line("G10 L2 P1\n"),
        Line("N99999999\n"),
        Line("G4\n"),
        Line("G10 L2 P7 X1\n"),
        Line("G53 G2 X1 I1 F100\n"),
        Line("G80 X1\n"),
        Line("G2 F100 Z1\n"),
        Line("G2 F100 X10 I1\n"),
        Line("G2 F100 X10 R1\n"),
        Line("G2 F100 X1\n"),
        Line("G0 X1 P1\n"),
        Line("G43.1 X1\n"),
        Line("T300\n"),
        Line("F-5\n"),
        Line("$H\n"),
        Line("G0 X1234567890123456789012345678901234567890123456789012345678901234567890123456789012345\n"),
        Line("G21 G90 G17 G94\n"),
        Line("G10 L2 P1 X0 Y0\n"),
        Status(No),
        Line("G0 X10 Y5\n"),
        Line("G4 P0\n"),
        Status(No),
        Line("$G\n"),
        Line("M3 S500\n"),
        Status(No),
        Line("M5\n"),
        Line("G1 X60 F600\n"),
        Status(Motion),
        Realtime(b"!", STATE_HOLD as u8),
        PollUntil("Hold:0"),
        Realtime(b"~", STATE_CYCLE as u8),
        Status(Counters),
        // A reset in motion: ALARM:3, the banner and the Alarm lock.
        Until(b"\x18", "Grbl 1.1h ['$' for help]"),
        Until(b"", "[MSG:'$H'|'$X' to unlock]"),
        Status(Motion),
        Line("G0 X1\n"),
        Line("$X\n"),
        Status(Motion),
        Line("G0 X0 Y0\n"),
        Line("G4 P0\n"),
        Status(No),
        Line("$C\n"),
        Status(No),
        Line("G1 X10 F100\n"),
        Line("G4 P0.5\n"),
        Line("G1 X\n"),
        Status(No),
        Line("$G\n"),
        // Check mode off is a reset.
        Line("$C\n"),
        Until(b"", "Grbl 1.1h ['$' for help]"),
        Status(No),
        Line("$G\n"),
        Realtime(b"!", STATE_HOLD as u8),
        Status(No),
        Realtime(b"~", 0),
        Status(No),
        Realtime(b"\x84", STATE_DOOR as u8),
        Until(b"", "[MSG:Check Door]"),
        Status(No),
        Realtime(b"~", 0),
        Status(No),
        // Overrides: a line after them makes the firmware act on them before its `ok`.
        Line("\u{91}\n"),
        Status(No),
        Status(No),
        Line("\u{85}\n"),
        Line("$J=G91 X5 F600\n"),
        Status(Motion),
        Realtime(b"\x85", 0),
        Status(Motion),
        Line("G90 G0 X0 Y0\n"),
        Line("G4 P0\n"),
        Line("G2 X20 Y0 I10 J0 F3000\n"),
        Line("G4 P0\n"),
        Status(No),
        Line("G92 X5\n"),
        Status(No),
        Line("$#\n"),
        Line("G92.1\n"),
        Line("$10=0\n"),
        Status(No),
        Line("$10=3\n"),
        Line("M2\n"),
        Status(No),
        Line("$SLP\n"),
        Until(b"", "[MSG:Sleeping]"),
        Status(No),
        Until(b"\x18", "Grbl 1.1h ['$' for help]"),
        Until(b"", "[MSG:'$H'|'$X' to unlock]"),
        Line("$X\n"),
        Status(No),
    ]
};

/// Grbl's `sys.state` for the safety door and a cycle.
const STATE_DOOR: u32 = 64;
const STATE_CYCLE: u32 = 8;

/// A Grbl to probe: its port, and its execution log's state changes.
trait ProbeTarget {
    fn port(&mut self) -> &mut TTYPort;
    /// The state changes logged so far.
    fn states(&self) -> Vec<u32>;
}

impl ProbeTarget for Firmware {
    fn port(&mut self) -> &mut TTYPort {
        &mut self.tty
    }
    fn states(&self) -> Vec<u32> {
        Log::parse(&self.exec_log()).states()
    }
}

/// The simulated Grbl on its own thread, at the far end of a pseudo-terminal.
struct SimGrbl {
    tty: TTYPort,
    log: penplot::device::grbl::StateLog,
    done: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<penplot::device::GrblSimReport>>,
}

impl SimGrbl {
    /// `penplot simulate --device grbl-servo`'s Grbl, its clock `speed` times real time.
    fn start(speed: f64) -> SimGrbl {
        use std::sync::atomic::{AtomicBool, Ordering};
        let (mut master, mut tty) = TTYPort::pair().expect("a pseudo-terminal");
        master.set_timeout(Duration::from_millis(2)).unwrap();
        tty.set_timeout(Duration::from_millis(200)).unwrap();
        let profile = penplot::profile::Profile::find("grbl-servo").unwrap();
        let log = penplot::device::grbl::StateLog::default();
        let grbl = penplot::device::GrblSim {
            log: Some(log.clone()),
            ..penplot::device::GrblSim::of(&profile, speed)
        };
        let done = std::sync::Arc::new(AtomicBool::new(false));
        let d2 = done.clone();
        let thread = std::thread::spawn(move || grbl.run(&mut master, || d2.load(Ordering::SeqCst)));
        SimGrbl { tty, log, done, thread: Some(thread) }
    }

    fn finish(mut self) -> penplot::device::GrblSimReport {
        self.done.store(true, std::sync::atomic::Ordering::SeqCst);
        self.thread.take().map(|t| t.join().unwrap()).unwrap_or_default()
    }
}

impl ProbeTarget for SimGrbl {
    fn port(&mut self) -> &mut TTYPort {
        &mut self.tty
    }
    fn states(&self) -> Vec<u32> {
        self.log.lock().unwrap().iter().map(|&(_, s)| s as u32).collect()
    }
}

/// Reads lines from `t` until one satisfies `end` (a generous limit, not a timing).
fn read_until(
    t: &mut dyn ProbeTarget,
    pending: &mut Vec<u8>,
    end: &dyn Fn(&str) -> bool,
    what: &str,
) -> Vec<String> {
    let mut lines = Vec::new();
    let limit = Instant::now() + Duration::from_secs(120);
    let mut b = [0u8; 512];
    loop {
        while let Some(i) = pending.iter().position(|&c| c == b'\n') {
            let line: Vec<u8> = pending.drain(..=i).collect();
            let line = String::from_utf8_lossy(&line).trim().to_string();
            let last = end(&line);
            lines.push(line);
            if last {
                return lines;
            }
        }
        assert!(Instant::now() < limit, "no answer to {what}: {lines:?}");
        match t.port().read(&mut b) {
            Ok(n) => pending.extend_from_slice(&b[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("reading {what}: {e}"),
        }
    }
}

/// Runs the probe on `t`: every line it answered, with the step it answered.
fn run_probe(t: &mut dyn ProbeTarget) -> Vec<(usize, String)> {
    let mut pending = Vec::new();
    let mut out = Vec::new();
    let send = |t: &mut dyn ProbeTarget, b: &[u8]| {
        t.port().write_all(b).unwrap();
        t.port().flush().unwrap();
    };
    let is_reply = |l: &str| l == "ok" || l.starts_with("error:");
    let is_status = |l: &str| l.starts_with('<');
    for (k, step) in PROBE.iter().enumerate() {
        let what = format!("step {k} {step:?}");
        let lines = match *step {
            Probe::Line(s) => {
                // Bytes above 0x7F are Grbl's extended real-time commands: one byte each.
                let bytes: Vec<u8> = s.chars().map(|c| c as u32 as u8).collect();
                send(t, &bytes);
                read_until(t, &mut pending, &is_reply, &what)
            }
            Probe::Status(_) => {
                send(t, b"?");
                read_until(t, &mut pending, &is_status, &what)
            }
            Probe::Realtime(b, state) => {
                let before = t.states().len();
                send(t, b);
                let limit = Instant::now() + Duration::from_secs(120);
                loop {
                    let s = t.states();
                    if s.len() > before && s.last() == Some(&(state as u32)) {
                        break;
                    }
                    assert!(Instant::now() < limit, "{what}: the state never became {state}: {s:?}");
                    std::thread::sleep(Duration::from_millis(2)); // polling a log, not a timing
                }
                Vec::new()
            }
            Probe::Until(b, last) => {
                send(t, b);
                read_until(t, &mut pending, &|l| l == last, &what)
            }
            Probe::PollUntil(want) => loop {
                send(t, b"?");
                let r = read_until(t, &mut pending, &is_status, &what);
                if r.last().is_some_and(|l| l.contains(want)) {
                    break r;
                }
            },
        };
        out.extend(lines.into_iter().map(|l| (k, l)));
    }
    out
}

/// A reply as compared: the harness's pin states (`Pn:`, every input reading triggered on the
/// host, which no machine without switches shows) left out, and what depends on time masked.
fn masked(line: &str, timed: Timed) -> String {
    let mut fields: Vec<String> = match line.strip_prefix('<').and_then(|l| l.strip_suffix('>')) {
        Some(body) => body.split('|').map(str::to_string).collect(),
        None => return line.to_string(),
    };
    fields.retain(|f| !f.starts_with("Pn:"));
    if timed != Timed::No {
        for f in fields.iter_mut() {
            if let Some(v) = f.strip_prefix("MPos:").or(f.strip_prefix("WPos:")) {
                *f = format!("{}:{}", &f[..4], v.split(',').map(|_| "#").collect::<Vec<_>>().join(","));
            } else if let Some(v) = f.strip_prefix("FS:") {
                *f = format!("FS:#,{}", v.split(',').nth(1).unwrap_or(""));
            }
        }
    }
    if timed == Timed::Counters {
        fields.retain(|f| !(f.starts_with("WCO:") || f.starts_with("Ov:") || f.starts_with("A:")));
    }
    format!("<{}>", fields.join("|"))
}

/// `penplot simulate --device grbl-servo` and the real Grbl 1.1h firmware, sent the same probe
/// (settings, every `$` command, the parser state, a bad line of every error class,
/// real-time commands, a reset in motion, Alarm and `$X`, check mode, moves, a hold, a door, a
/// jog and its cancel, overrides, sleep): their replies are the same line for line, but for the
/// numbers of status reports taken in motion (and, after a poll whose length depends on time,
/// which reports carry the offsets and overrides, until the next reset).
#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn the_simulated_grbl_answers_the_probe_as_the_firmware_does() {
    let build = firmware_or_fail();
    let _one = serial();
    let mut fw = Firmware::start(build, &[]);
    let got_fw = run_probe(&mut fw);
    drop(fw);
    let mut sim = SimGrbl::start(10.0);
    let mut pending = Vec::new();
    read_until(&mut sim, &mut pending, &|l| l.starts_with("Grbl 1.1h"), "the banner");
    let got_sim = run_probe(&mut sim);
    sim.finish();
    let timed_of = |k: usize| match PROBE[k] {
        Probe::Status(t) => t,
        Probe::PollUntil(_) => Timed::Counters,
        _ => Timed::No,
    };
    let sent = PROBE.iter().filter(|p| !matches!(p, Probe::Status(_) | Probe::PollUntil(_))).count();
    assert!(sent >= 60, "the probe sends {sent} lines and commands");
    let n = got_fw.len().max(got_sim.len());
    let mut exact = 0;
    for i in 0..n {
        let (f, s) = (got_fw.get(i), got_sim.get(i));
        let step = f.or(s).map(|x| x.0).unwrap_or(0);
        let timed = timed_of(step);
        let (mf, ms) = (f.map(|x| masked(&x.1, timed)), s.map(|x| masked(&x.1, timed)));
        assert_eq!(
            ms,
            mf,
            "reply {i} (step {step}: {:?}) differs: the firmware said {:?}, the simulator {:?}",
            PROBE[step],
            f.map(|x| &x.1),
            s.map(|x| &x.1)
        );
        if f.map(|x| masked(&x.1, Timed::No)) == s.map(|x| masked(&x.1, Timed::No)) {
            exact += 1;
        }
    }
    println!(
        "probe: {} steps ({sent} lines and commands sent), {n} replies alike ({exact} to the character, {} with time-dependent numbers masked)",
        PROBE.len(),
        n - exact
    );
}

/// Plots the demo with `plot --device grbl-servo` against `penplot simulate --device grbl-servo`
/// (its clock ten times real time); the simulated seconds from the first move to rest, as the
/// simulator reports them, and the sheet it drew.
fn demo_on_the_simulator(work: &Path) -> (f64, String) {
    let link = work.join("grbl-link");
    let sheet = work.join("sim.svg");
    let mut sim = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["simulate", "--device", "grbl-servo", "--pty"])
        .arg(&link)
        .arg("--render")
        .arg(&sheet)
        .args(["--idle", "0.2", "--speed", "10"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(sim.stderr.take().unwrap());
    let mut said = String::new();
    std::io::BufRead::read_line(&mut err, &mut said).unwrap();
    assert!(said.contains("listening") && link.exists(), "{said}");
    let demo = root().join("examples/demo.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args([
            "plot",
            demo.to_str().unwrap(),
            "--device",
            "grbl-servo",
            "--fold-pens",
            "--port",
            link.to_str().unwrap(),
        ])
        .current_dir(work)
        .output()
        .unwrap();
    assert!(o.status.success(), "plot: {}", String::from_utf8_lossy(&o.stderr));
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    assert!(sim.wait().unwrap().success(), "{rest}");
    let took = rest
        .split("took ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("the simulator did not say its time: {rest}"));
    (took, std::fs::read_to_string(&sheet).unwrap())
}

/// `penplot simulate --device grbl-servo` takes the demo in the real firmware's time: the
/// simulated Grbl's own clock, from its first move to rest, within 3 % of the firmware's (its
/// execution log, on its clock), and it draws all 15 strokes.
#[test]
#[ignore = "needs the Grbl firmware built from ../shared/firmware (run by .ci/run)"]
fn the_simulated_grbl_takes_the_demo_in_the_firmwares_time() {
    let build = firmware_or_fail();
    let _one = serial();
    let fw = Firmware::start(build, &[]);
    let work = tempfile::tempdir().unwrap();
    let demo = root().join("examples/demo.toml");
    // One pen: a pen change waits for the host, which the simulator's clock (first move to rest)
    // counts and the firmware's execution log does not; the motion is what is compared.
    let (code, err) = finish(
        fw.penplot(&["plot", demo.to_str().unwrap(), "--device", "grbl-servo", "--fold-pens"], work.path()),
    );
    assert_eq!(code, 0, "{err}");
    let log = fw.wait_log("the end of the job", Log::finished);
    let fw_s = log.executed_seconds();
    drop(fw);
    let (sim_s, sheet) = demo_on_the_simulator(work.path());
    assert_eq!(sheet.matches("<polyline").count(), 15, "every stroke of the demo");
    println!(
        "demo: the firmware {fw_s:.3} s, the simulated Grbl {sim_s:.3} s on their clocks ({:+.2} %)",
        100.0 * (sim_s / fw_s - 1.0)
    );
    assert!((sim_s / fw_s - 1.0).abs() < 0.03, "the simulator took {sim_s:.3} s, the firmware {fw_s:.3} s");
}
