//! The simulated Grbl 1.1h ([`GrblSim`]): the firmware's main loop, real-time commands, state
//! machine, receive buffer, planner and stepper on a simulated 16 MHz clock.
//!
//! Bytes reach it at the serial line's rate (10 bits a byte at the profile's baud) into Grbl's
//! 128-byte receive buffer; a byte that finds it full is lost and the overflow recorded. The
//! serial interrupt picks off the real-time commands (`?`, `!`, `~`, Ctrl-X and the 1.1
//! extended ones: 0x84 safety door, 0x85 jog cancel, 0x90–0x9D feed, rapid and spindle
//! overrides, 0x9E spindle stop, 0xA0 flood coolant). The main loop reads the buffer a character
//! at a time through Grbl's line filter ([`crate::lang::grbl::LineReader`]), and parses each line
//! with Grbl's parser ([`crate::lang::grbl::GcState::execute`]) and `$` command rules; it answers
//! `ok` once a line's last block is in the 16-block planner, waiting while the planner is full,
//! while a spindle change or dwell waits for the motion before it, and while a hold is in force —
//! as the firmware does. The planner and stepper are Grbl's own ([`crate::motion::grbl`]), so the
//! motion takes the firmware's time, and a status report gives the position of the motors, the
//! state (`Idle`, `Run`, `Hold:0`/`Hold:1`, `Jog`, `Home`, `Alarm`, `Check`, `Door:n`, `Sleep`),
//! the buffers, the feed and spindle speed, and the work offset and overrides by Grbl's own
//! report counters. Resets (`ALARM:3` in motion, the banner, the Alarm lock and `$X`), check
//! mode, soft limits (`ALARM:2`), program ends, feed holds and their deceleration, the stepper's
//! idle lock, probing without a probe and homing against switches at the home corner follow the
//! firmware.
//!
//! Left out: the limit, probe and control pins are never triggered (no `Pn:`), so there are no
//! hard limits and a probe never trips; homing finds its switches at once, in a time estimated
//! from the seek and feed rates; the safety door never stays open; no parking; the laser is not
//! switched off during a hold; line numbers and the debug report are not compiled in (as in the
//! firmware's default build); the transmit side of the serial line is instant.
//!
//! Its clock runs `speed` times faster than the wall clock; faults ([`Faults`]) are injected by
//! the bytes received, as for the other simulated devices.

use crate::device::sim::Faults;
use crate::lang::grbl::{
    self as g, alarm, cond, msg, state, status, Action, Context, Eeprom, GcState, LineReader, ReadLine,
    Settings, Stored, SystemCommand,
};
use crate::motion::grbl::{
    spindle_pwm, step_control as sc, Overrides, Planner, SpindleSync, Stepper, Tick, F_CPU,
};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// Grbl's receive buffer.
const RX_BUFFER_SIZE: usize = 128;
const MS: u64 = F_CPU / 1000;

const EXEC_STATUS_REPORT: u8 = 1 << 0;
const EXEC_CYCLE_START: u8 = 1 << 1;
const EXEC_CYCLE_STOP: u8 = 1 << 2;
const EXEC_FEED_HOLD: u8 = 1 << 3;
const EXEC_RESET: u8 = 1 << 4;
const EXEC_SAFETY_DOOR: u8 = 1 << 5;
const EXEC_MOTION_CANCEL: u8 = 1 << 6;
const EXEC_SLEEP: u8 = 1 << 7;

const SUSPEND_HOLD_COMPLETE: u8 = 1 << 0;
const SUSPEND_RESTART_RETRACT: u8 = 1 << 1;
const SUSPEND_RETRACT_COMPLETE: u8 = 1 << 2;
const SUSPEND_INITIATE_RESTORE: u8 = 1 << 3;
const SUSPEND_RESTORE_COMPLETE: u8 = 1 << 4;
const SUSPEND_SAFETY_DOOR_AJAR: u8 = 1 << 5;
const SUSPEND_MOTION_CANCEL: u8 = 1 << 6;
const SUSPEND_JOG_CANCEL: u8 = 1 << 7;

const OVR_STOP_ENABLED: u8 = 1 << 0;
const OVR_STOP_INITIATE: u8 = 1 << 1;
const OVR_STOP_RESTORE: u8 = 1 << 2;
const OVR_STOP_RESTORE_CYCLE: u8 = 1 << 3;

const SPINDLE_STATE_CW: u8 = 1 << 0;
const SPINDLE_STATE_CCW: u8 = 1 << 1;

/// A simulated Grbl 1.1h controller: see the [module documentation](self).
#[derive(Clone, Debug)]
pub struct GrblSim {
    /// How many times faster than real time its clock runs: its motion, its dwells and its serial
    /// line alike.
    pub speed: f64,
    /// The serial line's baud rate (10 bits a byte).
    pub baud: u32,
    /// The settings it starts with (its EEPROM).
    pub settings: Settings,
    /// Faults to inject (positions in bytes received). An RS-232 error here is an `error:20`
    /// reply for the next G-code line (not executed), after which the parser pauses 200 ms of
    /// wall time, so that the host hears of it while the machine is still drawing.
    pub faults: Faults,
    /// Where to record every change of the machine state, as Grbl's `sys.state` bits
    /// ([`crate::lang::grbl::state`]) with the seconds on its clock: the simulator's execution log,
    /// as the firmware's host harness keeps one (`SIM_EXEC_LOG`), for a test to wait on.
    pub log: Option<StateLog>,
}

/// A shared record of a simulated Grbl's state changes: (seconds on its clock, `sys.state`).
pub type StateLog = std::sync::Arc<std::sync::Mutex<Vec<(f64, u8)>>>;

/// What the Grbl simulator saw.
#[derive(Clone, Debug, Default)]
pub struct GrblSimReport {
    /// The G-code lines carried out, in order, as received (trimmed): taken without error and all
    /// of their motion executed (not in check mode; a reset discards what was not finished).
    pub executed: Vec<String>,
    /// Whether the receive buffer overflowed (a byte arrived with 128 waiting).
    pub overflowed: bool,
    /// Resets received (Ctrl-X).
    pub resets: usize,
    /// Feed holds received (`!`).
    pub holds: usize,
    /// Lines answered `error:N`.
    pub errors: usize,
    /// Planner blocks the stepper finished.
    pub blocks: usize,
    /// Seconds on its clock from the start of the first block to the last time the machine came
    /// to rest: the time the job took on the machine.
    pub job_s: f64,
    /// Seconds on its clock in all.
    pub clock_s: f64,
}

impl GrblSim {
    /// A fault-free Grbl with the firmware's default settings and a 115,200-baud line, its clock
    /// `speed` times faster than real time.
    pub fn new(speed: f64) -> GrblSim {
        GrblSim { speed, baud: 115_200, settings: Settings::generic(), faults: Faults::default(), log: None }
    }

    /// A fault-free Grbl with `profile`'s settings ([`Settings::of`]) and baud rate.
    pub fn of(profile: &crate::profile::Profile, speed: f64) -> GrblSim {
        GrblSim {
            speed,
            baud: profile.serial.baud,
            settings: Settings::of(profile),
            faults: Faults::default(),
            log: None,
        }
    }

    /// Serves `port` until `stop()` and nothing is left to do (or the machine waits on the
    /// host: a hold, an alarm), or the link closes (the machine then finishes what it planned).
    pub fn run<P: Read + Write>(&self, port: &mut P, stop: impl Fn() -> bool) -> GrblSimReport {
        let f = &self.faults;
        let speed = if self.speed.is_finite() && self.speed > 0.0 { self.speed } else { 1.0 };
        let mut m = Machine::new(self.settings.clone(), f.seed, f.corrupt_every, byte_ticks(self.baud));
        m.log = self.log.clone();
        m.power_on();
        let start = Instant::now();
        let clock = |start: &Instant| (start.elapsed().as_secs_f64() * speed * F_CPU as f64) as u64;
        let wall_ticks = |ms: u64| (ms as f64 / 1000.0 * speed * F_CPU as f64) as u64;
        let mut inbuf = [0u8; 1024];
        let mut received = 0usize;
        let (mut error_done, mut power_done, mut wedge_done) = (false, false, false);
        let mut stalls = f.stall_at.clone();
        let mut rng = crate::rng::Rng(f.seed ^ 0x6B1);
        let mut flush = |m: &mut Machine, port: &mut P| -> bool {
            if m.out.is_empty() {
                return true;
            }
            if f.reply_delay_ms > 0 {
                std::thread::sleep(Duration::from_millis((rng.next_f64() * f.reply_delay_ms as f64) as u64));
            }
            let out = std::mem::take(&mut m.out);
            port.write_all(&out).and_then(|_| port.flush()).is_ok()
        };
        if !flush(&mut m, port) {
            return m.report();
        }
        loop {
            let Some(n) = crate::device::sim::read_some(port, &mut inbuf) else {
                m.finish();
                break;
            };
            let now = clock(&start);
            let mut unplug = false;
            for &b in &inbuf[..n] {
                received += 1;
                if f.unplug_at.is_some_and(|u| received >= u) {
                    unplug = true;
                    break;
                }
                if !power_done && f.power_cycle_at.is_some_and(|p| received >= p) {
                    power_done = true;
                    m.advance_to(now);
                    m.out.clear();
                    if !crate::device::sim::power_off(port, f.off_ms) {
                        m.finish();
                        return m.report();
                    }
                    m.power_cycle(clock(&start));
                    break;
                }
                if !error_done && f.error_at.is_some_and(|e| received >= e) {
                    error_done = true;
                    m.refuse_next = Some(wall_ticks(200));
                }
                if let Some(k) = stalls.iter().position(|&s| received >= s) {
                    stalls.remove(k);
                    m.advance_to(now);
                    m.stall(wall_ticks(f.stall_ms));
                }
                if !wedge_done && f.wedged_at.is_some_and(|w| received >= w) {
                    wedge_done = true;
                    m.advance_to(now);
                    m.wedged = true;
                }
                m.send(b, now);
            }
            if unplug {
                m.finish();
                break;
            }
            m.advance_to(clock(&start));
            if !flush(&mut m, port) {
                m.finish();
                break;
            }
            if stop() && !m.busy() {
                break;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        m.report()
    }
}

/// Clock ticks a byte takes on the line: 10 bits at the AVR's nearest baud rate (`serial_init`
/// with the 2× mode above 57,600 baud).
fn byte_ticks(baud: u32) -> u64 {
    let baud = baud.max(300) as u64;
    if baud < 57_600 {
        let ubrr = (F_CPU / (8 * baud)).saturating_sub(1) / 2;
        10 * 16 * (ubrr + 1)
    } else {
        let ubrr = (F_CPU / (4 * baud)).saturating_sub(1) / 2;
        10 * 8 * (ubrr + 1)
    }
}

/// A line being carried out, for the report's executed lines.
#[derive(Clone, Debug)]
struct Entry {
    tag: u64,
    text: String,
    /// Planner blocks of it not yet finished by the stepper.
    open: usize,
    /// Its reply has been sent.
    done: bool,
    /// Whether it counts (not in check mode).
    record: bool,
}

/// What the main loop has still to do, in order.
#[derive(Clone, Debug)]
enum Step {
    /// Start the main loop after a reset: banner, Alarm lock or startup lines.
    Boot,
    /// A line read from the buffer: (filtered, as received).
    Line(Vec<u8>, String),
    /// A startup line.
    Startup(usize),
    /// One of a line's actions.
    Act(Action, u64),
    /// `protocol_buffer_synchronize` (whether its cycle start was given).
    Sync(bool),
    /// Dwell steps of 50 ms left.
    Dwell(u32),
    /// Bytes to send.
    Say(Vec<u8>),
    /// `ok` (which the faults may garble).
    Ok,
    /// The line with this tag has been answered.
    Done(u64),
    /// Set the spindle at once (after a sync).
    SpindleNow(u8, f32),
    /// Set the coolant at once (after a sync).
    CoolantNow(u8),
    /// Write coordinate data (after a sync).
    WriteCoord(usize, [f32; 3]),
    /// The work offset changed (after a sync).
    WcoNow,
    /// Store a startup line (after its line has run).
    StoreStartup(usize, String),
    /// A soft-limit stop: wait for the hold to end, then the alarm.
    SoftLimit,
    /// A probe cycle after its sync.
    Probe([f32; 3], g::PlanData, bool, bool, u64),
    /// Waiting for the probe's move to end.
    ProbeWait(bool),
    /// A homing cycle's end, at this clock.
    Homed(u64),
    /// Restore defaults ($RST), then reset.
    Restore(u8),
}

/// The firmware.
struct Machine {
    now: u64,
    byte_ticks: u64,
    settings: Settings,
    eeprom: Eeprom,
    gc: GcState,
    state: u8,
    suspend: u8,
    step_control: u8,
    abort: bool,
    critical: bool,
    soft_limit: bool,
    rt_state: u8,
    rt_alarm: u8,
    rt_motion_ovr: u8,
    rt_acc_ovr: u8,
    ovr: Overrides,
    spindle_ovr: u8,
    spindle_stop_ovr: u8,
    report_wco_counter: u8,
    report_ovr_counter: u8,
    sys_position: [i32; 3],
    probe_position: [i32; 3],
    probe_succeeded: bool,
    /// `sys.spindle_speed`.
    spindle_speed: f32,
    /// The spindle's PWM output enabled, and its direction (`spindle_get_state`).
    spindle_on: bool,
    spindle_ccw: bool,
    coolant: u8,
    planner: Planner,
    stepper: Stepper,
    stepper_on: bool,
    next_tick: u64,
    /// When a stepper stop (its idle lock) ends in a cycle stop.
    cycle_stop_at: Option<u64>,
    /// The main loop is held (an interrupt's delay, the alarm message's) until then.
    frozen_until: u64,
    /// The main loop waits (a dwell step) until then.
    wait_until: u64,
    /// The parser waits (after a refused line, a fault) until then.
    parse_paused_until: u64,
    /// A wait of the safety door's restore (spindle spin-up, coolant) until then, and its stage.
    door_wait_until: u64,
    door_stage: u8,
    /// Sleeping: only a reset ends it.
    sleeping: bool,
    rx: VecDeque<u8>,
    reader: LineReader,
    raw: Vec<u8>,
    /// Bytes on the line: when each arrives.
    wire: VecDeque<(u64, u8)>,
    wire_free: u64,
    steps: VecDeque<Step>,
    program: VecDeque<Entry>,
    next_tag: u64,
    out: Vec<u8>,
    rng: crate::rng::Rng,
    corrupt_every: u64,
    /// A fault: refuse the next G-code line, then pause the parser this many ticks.
    refuse_next: Option<u64>,
    /// A fault: the stepper is stopped for good (until a reset).
    wedged: bool,
    rep: GrblSimReport,
    first_block_at: Option<u64>,
    rest_at: u64,
    log: Option<StateLog>,
    logged: Option<u8>,
}

impl Machine {
    fn new(settings: Settings, seed: u64, corrupt_every: u64, byte_ticks: u64) -> Machine {
        let eeprom = Eeprom::default();
        Machine {
            now: 0,
            byte_ticks,
            gc: GcState::new(&eeprom, [0.0; 3]),
            eeprom,
            settings,
            state: state::IDLE,
            suspend: 0,
            step_control: 0,
            abort: false,
            critical: false,
            soft_limit: false,
            rt_state: 0,
            rt_alarm: 0,
            rt_motion_ovr: 0,
            rt_acc_ovr: 0,
            ovr: Overrides::default(),
            spindle_ovr: 100,
            spindle_stop_ovr: 0,
            report_wco_counter: 0,
            report_ovr_counter: 0,
            sys_position: [0; 3],
            probe_position: [0; 3],
            probe_succeeded: false,
            spindle_speed: 0.0,
            spindle_on: false,
            spindle_ccw: false,
            coolant: 0,
            planner: Planner::default(),
            stepper: Stepper::default(),
            stepper_on: false,
            next_tick: 0,
            cycle_stop_at: None,
            frozen_until: 0,
            wait_until: 0,
            parse_paused_until: 0,
            door_wait_until: 0,
            door_stage: 0,
            sleeping: false,
            rx: VecDeque::new(),
            reader: LineReader::default(),
            raw: Vec::new(),
            wire: VecDeque::new(),
            wire_free: 0,
            steps: VecDeque::new(),
            program: VecDeque::new(),
            next_tag: 1,
            out: Vec::new(),
            rng: crate::rng::Rng(seed ^ 0x6B1),
            corrupt_every,
            refuse_next: None,
            wedged: false,
            rep: GrblSimReport::default(),
            first_block_at: None,
            rest_at: 0,
            log: None,
            logged: None,
        }
    }

    /// Records a change of state in the log.
    fn note_state(&mut self) {
        if self.logged != Some(self.state) {
            self.logged = Some(self.state);
            if let Some(log) = &self.log {
                if let Ok(mut l) = log.lock() {
                    l.push((self.now as f64 / F_CPU as f64, self.state));
                }
            }
        }
    }

    fn say(&mut self, line: &str) {
        self.out.extend_from_slice(line.as_bytes());
        self.out.extend_from_slice(b"\r\n");
    }

    fn report(mut self) -> GrblSimReport {
        self.rep.clock_s = self.now as f64 / F_CPU as f64;
        self.rep.job_s = match self.first_block_at {
            Some(a) if self.rest_at > a => (self.rest_at - a) as f64 / F_CPU as f64,
            _ => 0.0,
        };
        self.rep
    }

    /// Power on: the machine at 0, Idle (Alarm where homing is on: `HOMING_INIT_LOCK`).
    fn power_on(&mut self) {
        self.state = if self.settings.homing { state::ALARM } else { state::IDLE };
        self.reinit();
    }

    /// A power cycle at `now`: everything but the EEPROM and the settings is lost.
    fn power_cycle(&mut self, now: u64) {
        let mut fresh = Machine::new(self.settings.clone(), 0, self.corrupt_every, self.byte_ticks);
        fresh.eeprom = self.eeprom.clone();
        fresh.rng = self.rng.clone();
        fresh.rep = std::mem::take(&mut self.rep);
        fresh.first_block_at = self.first_block_at;
        fresh.rest_at = self.rest_at;
        fresh.now = now;
        fresh.wire_free = now;
        fresh.next_tag = self.next_tag;
        fresh.log = self.log.take();
        *self = fresh;
        self.power_on();
    }

    /// The main program's reset (`main()`'s loop after an abort).
    fn reinit(&mut self) {
        // The state carries over (an Alarm stays); the rest of `sys` is cleared.
        self.suspend = 0;
        self.step_control = 0;
        self.abort = false;
        self.critical = false;
        self.soft_limit = false;
        self.ovr = Overrides::default();
        self.spindle_ovr = 100;
        self.spindle_stop_ovr = 0;
        self.report_wco_counter = 0;
        self.report_ovr_counter = 0;
        self.probe_position = [0; 3];
        self.probe_succeeded = false;
        self.spindle_speed = 0.0;
        self.rt_state = 0;
        self.rt_alarm = 0;
        self.rt_motion_ovr = 0;
        self.rt_acc_ovr = 0;
        self.sleeping = false;
        self.door_stage = 0;
        self.rx.clear();
        self.reader.clear();
        self.raw.clear();
        self.gc = GcState::new(&self.eeprom, self.position_mm());
        self.spindle_on = false;
        self.coolant = 0;
        self.planner.reset();
        self.stepper.reset();
        self.stepper_on = false;
        self.wedged = false;
        self.cycle_stop_at = None;
        self.planner.sync_position(self.sys_position);
        self.steps.clear();
        self.program.clear();
        self.wait_until = 0;
        // st_reset's st_go_idle holds the main program for the idle lock.
        if self.settings.idle_lock_ms != 0xff || self.state == state::SLEEP {
            self.frozen_until = self.frozen_until.max(self.now + self.settings.idle_lock_ms as u64 * MS);
        }
        self.steps.push_back(Step::Boot);
    }

    fn position_mm(&self) -> [f32; 3] {
        let mut p = [0.0f32; 3];
        for (i, p) in p.iter_mut().enumerate() {
            *p = self.sys_position[i] as f32 / self.settings.steps_per_mm[i];
        }
        p
    }

    /// A byte the host wrote at `now`: it arrives after the bytes before it, a byte time later.
    fn send(&mut self, b: u8, now: u64) {
        let at = self.wire_free.max(now) + self.byte_ticks;
        self.wire_free = at;
        self.wire.push_back((at, b));
    }

    /// The stepper stops for `ticks` (a stall fault).
    fn stall(&mut self, ticks: u64) {
        if self.stepper_on {
            self.next_tick = self.next_tick.max(self.now) + ticks;
        }
    }

    /// Whether the machine has anything to do without the host.
    fn busy(&self) -> bool {
        if self.wedged {
            return !self.wire.is_empty();
        }
        if !self.wire.is_empty() || self.cycle_stop_at.is_some() || self.stepper_on {
            return true;
        }
        if self.critical || self.sleeping || self.suspend != 0 {
            return false;
        }
        !self.steps.is_empty() || !self.rx.is_empty() || self.now < self.frozen_until
    }

    /// The link is gone: the machine goes on with what it holds (on its clock) until it rests.
    fn finish(&mut self) {
        let limit = self.now + 3600 * F_CPU;
        while self.busy() && self.now < limit {
            let next = self.next_event().unwrap_or(limit).min(limit).max(self.now + 1);
            self.advance_to(next);
        }
    }

    fn next_event(&self) -> Option<u64> {
        let mut t: Option<u64> = None;
        let mut at = |x: u64| t = Some(t.map_or(x, |t: u64| t.min(x)));
        if let Some(&(a, _)) = self.wire.front() {
            at(a);
        }
        if self.stepper_on && !self.wedged {
            at(self.next_tick);
        }
        if let Some(c) = self.cycle_stop_at {
            at(c);
        }
        for w in [self.frozen_until, self.wait_until, self.parse_paused_until, self.door_wait_until] {
            if w > self.now {
                at(w);
            }
        }
        t
    }

    /// Runs the machine to clock `t`.
    fn advance_to(&mut self, t: u64) {
        while let Some(next) = self.next_event().filter(|&n| n <= t) {
            self.now = self.now.max(next);
            while let Some(&(a, b)) = self.wire.front() {
                if a > self.now {
                    break;
                }
                self.wire.pop_front();
                self.receive(b);
                self.run_main();
            }
            if self.stepper_on && !self.wedged && self.next_tick <= self.now {
                self.run_stepper(t);
            }
            if self.cycle_stop_at.is_some_and(|c| c <= self.now) {
                self.cycle_stop_at = None;
                self.rt_state |= EXEC_CYCLE_STOP;
            }
            self.run_main();
        }
        self.now = self.now.max(t);
    }

    /// Step interrupts from `next_tick` up to `t`, until a segment ends (the main program then
    /// refills the buffer) or the stepper stops.
    fn run_stepper(&mut self, t: u64) {
        loop {
            self.now = self.now.max(self.next_tick);
            let before = self.stepper.segments_left();
            match self.stepper.tick(&mut self.sys_position) {
                Tick::Idle => {
                    self.go_idle();
                    return;
                }
                Tick::Stepped => {
                    self.spindle_on = self.stepper.pwm != 0;
                    self.next_tick = self.now + self.stepper.period.max(1) as u64;
                }
            }
            let finished = std::mem::take(&mut self.stepper.finished);
            for tag in finished {
                self.rep.blocks += 1;
                if let Some(e) = self.program.iter_mut().find(|e| e.tag == tag) {
                    e.open = e.open.saturating_sub(1);
                }
                self.collect();
            }
            if self.stepper.segments_left() != before || self.next_tick > t {
                return;
            }
        }
    }

    /// `st_go_idle` from the step interrupt: the motors' idle lock holds the program, then the
    /// cycle stops.
    fn go_idle(&mut self) {
        self.stepper_on = false;
        let lock = if (self.settings.idle_lock_ms != 0xff || self.rt_alarm != 0 || self.state == state::SLEEP)
            && self.state != state::HOMING
        {
            self.settings.idle_lock_ms as u64 * MS
        } else {
            0
        };
        self.frozen_until = self.frozen_until.max(self.now + lock);
        self.cycle_stop_at = Some(self.now + lock);
    }

    fn wake_up(&mut self) {
        if !self.stepper_on {
            self.stepper_on = true;
            self.next_tick = self.now;
            self.first_block_at.get_or_insert(self.now);
        }
    }

    /// Executed lines leave the program queue in order.
    fn collect(&mut self) {
        while self.program.front().is_some_and(|e| e.done && e.open == 0) {
            if let Some(e) = self.program.pop_front() {
                if e.record {
                    self.rep.executed.push(e.text);
                }
            }
        }
    }

    /// The serial receive interrupt.
    fn receive(&mut self, b: u8) {
        match b {
            0x18 => {
                self.rep.resets += 1;
                self.mc_reset();
            }
            b'?' => self.rt_state |= EXEC_STATUS_REPORT,
            b'~' => self.rt_state |= EXEC_CYCLE_START,
            b'!' => {
                self.rep.holds += 1;
                self.rt_state |= EXEC_FEED_HOLD;
            }
            0x80..=0xff => match b {
                0x84 => self.rt_state |= EXEC_SAFETY_DOOR,
                0x85 if self.state & state::JOG != 0 => self.rt_state |= EXEC_MOTION_CANCEL,
                0x90..=0x97 => self.rt_motion_ovr |= 1 << (b - 0x90),
                0x99..=0x9e => self.rt_acc_ovr |= 1 << (b - 0x99),
                0xa0 => self.rt_acc_ovr |= 1 << 6,
                _ => {}
            },
            _ => {
                if self.rx.len() < RX_BUFFER_SIZE {
                    self.rx.push_back(b);
                } else {
                    self.rep.overflowed = true;
                }
            }
        }
    }

    /// `mc_reset`.
    fn mc_reset(&mut self) {
        if self.rt_state & EXEC_RESET != 0 {
            return;
        }
        self.rt_state |= EXEC_RESET;
        self.spindle_on = false;
        self.coolant = 0;
        if self.state & (state::CYCLE | state::HOMING | state::JOG) != 0
            || self.step_control & (sc::EXECUTE_HOLD | sc::EXECUTE_SYS_MOTION) != 0
        {
            if self.state == state::HOMING {
                if self.rt_alarm == 0 {
                    self.rt_alarm = alarm::HOMING_FAIL_RESET;
                }
            } else {
                self.rt_alarm = alarm::ABORT_CYCLE;
            }
            self.stepper_on = false;
            self.frozen_until = self.frozen_until.max(self.now + self.settings.idle_lock_ms as u64 * MS);
        }
    }

    fn prep(&mut self) {
        let sp = SpindleSync { settings: Some(&self.settings), ovr: self.spindle_ovr };
        self.stepper.prep_buffer(
            &mut self.planner,
            &mut self.step_control,
            self.ovr,
            sp,
            &mut self.spindle_speed,
        );
    }

    /// `spindle_set_state`.
    fn spindle_set(&mut self, st: u8, rpm: f32) {
        if st == 0 {
            self.spindle_speed = 0.0;
            self.spindle_on = false;
        } else {
            self.spindle_ccw = st == cond::SPINDLE_CCW;
            let rpm = if self.settings.laser && st == cond::SPINDLE_CCW { 0.0 } else { rpm };
            let (pwm, speed) = spindle_pwm(rpm, &self.settings, self.spindle_ovr);
            self.spindle_speed = speed;
            self.spindle_on = pwm != 0;
        }
        self.report_ovr_counter = 0;
    }

    fn coolant_set(&mut self, mode: u8) {
        self.coolant = mode & cond::COOLANT_FLOOD;
        self.report_ovr_counter = 0;
    }

    fn auto_cycle_start(&mut self) {
        if self.planner.current().is_some() {
            self.rt_state |= EXEC_CYCLE_START;
        }
    }

    fn set_idle(&mut self) {
        if self.state != state::IDLE {
            self.rest_at = self.now;
        }
        self.state = state::IDLE;
    }

    /// `protocol_exec_rt_system`.
    fn exec_rt(&mut self) {
        if self.rt_alarm != 0 {
            let a = self.rt_alarm;
            self.state = state::ALARM;
            if self.first_block_at.is_some() {
                self.rest_at = self.now;
            }
            self.say(&format!("ALARM:{a}"));
            // report_alarm_message's delay_ms(500).
            self.frozen_until = self.frozen_until.max(self.now + 500 * MS);
            if a == alarm::HARD_LIMIT || a == alarm::SOFT_LIMIT {
                self.say(&format!("[MSG:{}]", g::message(msg::CRITICAL_EVENT)));
                self.rt_state &= !EXEC_RESET;
                self.critical = true;
            }
            self.rt_alarm = 0;
            return;
        }
        let rt = self.rt_state;
        if rt != 0 {
            if rt & EXEC_RESET != 0 {
                self.abort = true;
                return;
            }
            if rt & EXEC_STATUS_REPORT != 0 {
                self.status_report();
                self.rt_state &= !EXEC_STATUS_REPORT;
            }
            if rt & (EXEC_MOTION_CANCEL | EXEC_FEED_HOLD | EXEC_SAFETY_DOOR | EXEC_SLEEP) != 0 {
                if self.state & (state::ALARM | state::CHECK_MODE) == 0 {
                    if self.state & (state::CYCLE | state::JOG) != 0
                        && self.suspend & (SUSPEND_MOTION_CANCEL | SUSPEND_JOG_CANCEL) == 0
                    {
                        self.stepper.update_plan_block_parameters(&mut self.planner);
                        self.step_control = sc::EXECUTE_HOLD;
                        if self.state == state::JOG && rt & EXEC_SLEEP == 0 {
                            self.suspend |= SUSPEND_JOG_CANCEL;
                        }
                    }
                    if self.state == state::IDLE {
                        self.suspend = SUSPEND_HOLD_COMPLETE;
                    }
                    if rt & EXEC_MOTION_CANCEL != 0 && self.state & state::JOG == 0 {
                        self.suspend |= SUSPEND_MOTION_CANCEL;
                    }
                    if rt & EXEC_FEED_HOLD != 0
                        && self.state & (state::SAFETY_DOOR | state::JOG | state::SLEEP) == 0
                    {
                        self.state = state::HOLD;
                    }
                    if rt & EXEC_SAFETY_DOOR != 0 {
                        self.say(&format!("[MSG:{}]", g::message(msg::SAFETY_DOOR_AJAR)));
                        if self.suspend & SUSPEND_JOG_CANCEL == 0 {
                            if self.state == state::SAFETY_DOOR
                                && self.suspend & SUSPEND_INITIATE_RESTORE != 0
                            {
                                self.suspend &= !(SUSPEND_RETRACT_COMPLETE
                                    | SUSPEND_INITIATE_RESTORE
                                    | SUSPEND_RESTORE_COMPLETE);
                                self.suspend |= SUSPEND_RESTART_RETRACT;
                                self.door_stage = 0;
                            }
                            if self.state != state::SLEEP {
                                self.state = state::SAFETY_DOOR;
                            }
                        }
                        self.suspend |= SUSPEND_SAFETY_DOOR_AJAR;
                    }
                }
                if rt & EXEC_SLEEP != 0 {
                    if self.state == state::ALARM {
                        self.suspend |= SUSPEND_RETRACT_COMPLETE | SUSPEND_HOLD_COMPLETE;
                    }
                    self.state = state::SLEEP;
                }
                self.rt_state &= !(EXEC_MOTION_CANCEL | EXEC_FEED_HOLD | EXEC_SAFETY_DOOR | EXEC_SLEEP);
            }
            if rt & EXEC_CYCLE_START != 0 {
                if rt & (EXEC_FEED_HOLD | EXEC_MOTION_CANCEL | EXEC_SAFETY_DOOR) == 0 {
                    if self.state == state::SAFETY_DOOR && self.suspend & SUSPEND_SAFETY_DOOR_AJAR == 0 {
                        if self.suspend & SUSPEND_RESTORE_COMPLETE != 0 {
                            self.state = state::IDLE;
                        } else if self.suspend & SUSPEND_RETRACT_COMPLETE != 0 {
                            self.suspend |= SUSPEND_INITIATE_RESTORE;
                        }
                    }
                    if self.state == state::IDLE
                        || (self.state & state::HOLD != 0 && self.suspend & SUSPEND_HOLD_COMPLETE != 0)
                    {
                        if self.state == state::HOLD && self.spindle_stop_ovr != 0 {
                            self.spindle_stop_ovr |= OVR_STOP_RESTORE_CYCLE;
                        } else {
                            self.step_control = 0;
                            if self.planner.current().is_some() && self.suspend & SUSPEND_MOTION_CANCEL == 0 {
                                self.suspend = 0;
                                self.state = state::CYCLE;
                                self.prep();
                                self.wake_up();
                            } else {
                                self.suspend = 0;
                                self.set_idle();
                            }
                        }
                    }
                }
                self.rt_state &= !EXEC_CYCLE_START;
            }
            if rt & EXEC_CYCLE_STOP != 0 {
                if self.state & (state::HOLD | state::SAFETY_DOOR | state::SLEEP) != 0
                    && !self.soft_limit
                    && self.suspend & SUSPEND_JOG_CANCEL == 0
                {
                    self.planner.cycle_reinitialize(&mut self.stepper);
                    if self.step_control & sc::EXECUTE_HOLD != 0 {
                        self.suspend |= SUSPEND_HOLD_COMPLETE;
                    }
                    self.step_control &= !(sc::EXECUTE_HOLD | sc::EXECUTE_SYS_MOTION);
                    self.rest_at = self.now;
                } else {
                    if self.suspend & SUSPEND_JOG_CANCEL != 0 {
                        self.step_control = 0;
                        self.planner.reset();
                        self.stepper.reset();
                        self.gc.position = self.position_mm();
                        self.planner.sync_position(self.sys_position);
                    }
                    if self.suspend & SUSPEND_SAFETY_DOOR_AJAR != 0 {
                        self.suspend &= !SUSPEND_JOG_CANCEL;
                        self.suspend |= SUSPEND_HOLD_COMPLETE;
                        self.state = state::SAFETY_DOOR;
                    } else {
                        self.suspend = 0;
                        self.set_idle();
                    }
                }
                self.rt_state &= !EXEC_CYCLE_STOP;
            }
        }
        let ovr = self.rt_motion_ovr;
        if ovr != 0 {
            self.rt_motion_ovr = 0;
            let mut f = self.ovr.feed as i32;
            if ovr & 1 != 0 {
                f = 100;
            }
            if ovr & 2 != 0 {
                f += 10;
            }
            if ovr & 4 != 0 {
                f -= 10;
            }
            if ovr & 8 != 0 {
                f += 1;
            }
            if ovr & 16 != 0 {
                f -= 1;
            }
            let f = f.clamp(10, 200) as u8;
            let mut r = self.ovr.rapid;
            if ovr & 32 != 0 {
                r = 100;
            }
            if ovr & 64 != 0 {
                r = 50;
            }
            if ovr & 128 != 0 {
                r = 25;
            }
            if f != self.ovr.feed || r != self.ovr.rapid {
                self.ovr = Overrides { feed: f, rapid: r };
                self.report_ovr_counter = 0;
                self.planner.update_velocity_profile(self.ovr);
                self.planner.cycle_reinitialize(&mut self.stepper);
            }
        }
        let acc = self.rt_acc_ovr;
        if acc != 0 {
            self.rt_acc_ovr = 0;
            let mut s = self.spindle_ovr as i32;
            if acc & 1 != 0 {
                s = 100;
            }
            if acc & 2 != 0 {
                s += 10;
            }
            if acc & 4 != 0 {
                s -= 10;
            }
            if acc & 8 != 0 {
                s += 1;
            }
            if acc & 16 != 0 {
                s -= 1;
            }
            let s = s.clamp(10, 200) as u8;
            if s != self.spindle_ovr {
                self.spindle_ovr = s;
                if self.state == state::IDLE {
                    self.spindle_set(self.gc.modal.spindle, self.gc.spindle_speed);
                } else {
                    self.step_control |= sc::UPDATE_SPINDLE_PWM;
                }
                self.report_ovr_counter = 0;
            }
            if acc & 32 != 0 && self.state == state::HOLD {
                if self.spindle_stop_ovr == 0 {
                    self.spindle_stop_ovr = OVR_STOP_INITIATE;
                } else if self.spindle_stop_ovr & OVR_STOP_ENABLED != 0 {
                    self.spindle_stop_ovr |= OVR_STOP_RESTORE;
                }
            }
            if acc & 64 != 0
                && (self.state == state::IDLE || self.state & (state::CYCLE | state::HOLD | state::JOG) != 0)
            {
                let c = self.gc.modal.coolant ^ cond::COOLANT_FLOOD;
                self.coolant_set(c);
                self.gc.modal.coolant = c;
            }
        }
        if self.state
            & (state::CYCLE | state::HOLD | state::SAFETY_DOOR | state::HOMING | state::SLEEP | state::JOG)
            != 0
        {
            self.prep();
        }
    }

    /// One pass of `protocol_exec_rt_suspend`'s loop; whether the suspend still holds the program.
    fn exec_suspend(&mut self) {
        if self.suspend & SUSPEND_HOLD_COMPLETE == 0 {
            return;
        }
        let (restore_cond, restore_speed) = match self.planner.current() {
            None => (self.gc.modal.spindle | self.gc.modal.coolant, self.gc.spindle_speed),
            Some(b) => (b.condition & (cond::SPINDLE_CW | cond::SPINDLE_CCW) | self.coolant, b.spindle_speed),
        };
        let spindle_of = |c: u8| c & (cond::SPINDLE_CW | cond::SPINDLE_CCW);
        if self.state & (state::SAFETY_DOOR | state::SLEEP) != 0 {
            if self.suspend & SUSPEND_RETRACT_COMPLETE == 0 {
                self.spindle_stop_ovr = 0;
                self.spindle_set(0, 0.0);
                self.coolant_set(0);
                self.suspend &= !SUSPEND_RESTART_RETRACT;
                self.suspend |= SUSPEND_RETRACT_COMPLETE;
                return;
            }
            if self.state == state::SLEEP {
                if !self.sleeping {
                    self.say(&format!("[MSG:{}]", g::message(msg::SLEEP_MODE)));
                    self.spindle_set(0, 0.0);
                    self.coolant_set(0);
                    self.sleeping = true;
                }
                return;
            }
            // The door never stays open here.
            self.suspend &= !SUSPEND_SAFETY_DOOR_AJAR;
            if self.suspend & SUSPEND_INITIATE_RESTORE != 0 {
                if self.now < self.door_wait_until {
                    return;
                }
                if self.door_stage == 0 {
                    self.door_stage = 1;
                    if self.gc.modal.spindle != 0 && self.suspend & SUSPEND_RESTART_RETRACT == 0 {
                        if self.settings.laser {
                            self.step_control |= sc::UPDATE_SPINDLE_PWM;
                        } else {
                            self.spindle_set(spindle_of(restore_cond), restore_speed);
                            self.door_wait_until = self.now + 4000 * MS;
                            return;
                        }
                    }
                }
                if self.door_stage == 1 {
                    self.door_stage = 2;
                    if self.gc.modal.coolant != 0 && self.suspend & SUSPEND_RESTART_RETRACT == 0 {
                        self.coolant_set(restore_cond & cond::COOLANT_FLOOD);
                        self.door_wait_until = self.now + 1000 * MS;
                        return;
                    }
                }
                self.door_stage = 0;
                if self.suspend & SUSPEND_RESTART_RETRACT == 0 {
                    self.suspend |= SUSPEND_RESTORE_COMPLETE;
                    self.rt_state |= EXEC_CYCLE_START;
                }
            }
        } else if self.spindle_stop_ovr != 0 {
            if self.spindle_stop_ovr & OVR_STOP_INITIATE != 0 {
                if self.gc.modal.spindle != 0 {
                    self.spindle_set(0, 0.0);
                    self.spindle_stop_ovr = OVR_STOP_ENABLED;
                } else {
                    self.spindle_stop_ovr = 0;
                }
            } else if self.spindle_stop_ovr & (OVR_STOP_RESTORE | OVR_STOP_RESTORE_CYCLE) != 0 {
                if self.gc.modal.spindle != 0 {
                    self.say(&format!("[MSG:{}]", g::message(msg::SPINDLE_RESTORE)));
                    if self.settings.laser {
                        self.step_control |= sc::UPDATE_SPINDLE_PWM;
                    } else {
                        self.spindle_set(spindle_of(restore_cond), restore_speed);
                    }
                }
                if self.spindle_stop_ovr & OVR_STOP_RESTORE_CYCLE != 0 {
                    self.rt_state |= EXEC_CYCLE_START;
                }
                self.spindle_stop_ovr = 0;
            }
        } else if self.step_control & sc::UPDATE_SPINDLE_PWM != 0 {
            self.spindle_set(spindle_of(restore_cond), restore_speed);
            self.step_control &= !sc::UPDATE_SPINDLE_PWM;
        }
    }

    /// The main program, as far as it can go now.
    fn run_main(&mut self) {
        self.main_pass();
        self.note_state();
    }

    fn main_pass(&mut self) {
        loop {
            if self.now < self.frozen_until {
                return;
            }
            if self.critical {
                if self.rt_state & EXEC_RESET == 0 {
                    return;
                }
                self.critical = false;
            }
            self.exec_rt();
            if self.now < self.frozen_until {
                return;
            }
            if self.abort {
                self.reinit();
                continue;
            }
            if self.critical {
                continue;
            }
            if self.suspend != 0 {
                let before = (self.suspend, self.state, self.rt_state, self.door_stage);
                self.exec_suspend();
                if self.suspend != 0 {
                    if (self.suspend, self.state, self.rt_state, self.door_stage) == before {
                        return;
                    }
                    continue;
                }
                continue;
            }
            if self.now < self.wait_until {
                return;
            }
            if let Some(step) = self.steps.pop_front() {
                if let Err(step) = self.step(step) {
                    self.steps.push_front(step);
                    return;
                }
                continue;
            }
            if self.now < self.parse_paused_until {
                return;
            }
            match self.rx.pop_front() {
                Some(c) => self.read_char(c),
                None => {
                    self.auto_cycle_start();
                    self.exec_rt();
                    if self.abort || !self.steps.is_empty() {
                        continue;
                    }
                    return;
                }
            }
        }
    }

    fn read_char(&mut self, c: u8) {
        if c != b'\n' && c != b'\r' {
            self.raw.push(c);
        }
        if let Some(line) = self.reader.push(c) {
            let raw = String::from_utf8_lossy(&std::mem::take(&mut self.raw)).trim().to_string();
            match line {
                ReadLine::Overflow => {
                    self.rep.errors += 1;
                    self.steps.push_back(Step::Say(format!("error:{}\r\n", status::OVERFLOW).into_bytes()));
                }
                ReadLine::Line(l) => self.steps.push_back(Step::Line(l, raw)),
            }
        }
    }

    fn error(&mut self, code: u8) {
        self.rep.errors += 1;
        self.say(&format!("error:{code}"));
    }

    fn ok(&mut self) {
        let mut ok = *b"ok\r\n";
        if self.corrupt_every > 0 && (self.rng.next_f64() * self.corrupt_every as f64) < 1.0 {
            ok[1] = b'#';
        }
        self.out.extend_from_slice(&ok);
    }

    /// Queues `steps` to run next, before anything queued.
    fn next(&mut self, steps: Vec<Step>) {
        for s in steps.into_iter().rev() {
            self.steps.push_front(s);
        }
    }

    /// Does one step; `Err(step)` when it must wait.
    fn step(&mut self, step: Step) -> Result<(), Step> {
        match step {
            Step::Boot => {
                self.say("");
                self.say(&format!("Grbl {} ['$' for help]", g::VERSION));
                if self.state & (state::ALARM | state::SLEEP) != 0 {
                    self.say(&format!("[MSG:{}]", g::message(msg::ALARM_LOCK)));
                    self.state = state::ALARM;
                } else {
                    self.set_idle();
                    self.next((0..g::N_STARTUP_LINE).map(Step::Startup).collect());
                }
            }
            Step::Startup(n) => {
                let line = self.eeprom.startup[n].clone();
                if !line.is_empty() {
                    let ctx = Context { settings: &self.settings, eeprom: &self.eeprom, check_mode: false };
                    match self.gc.execute(line.as_bytes(), &ctx) {
                        Err(code) => self.say(&format!(">{line}:error:{code}")),
                        Ok(actions) => {
                            let tag = self.next_tag;
                            self.next_tag += 1;
                            let mut s: Vec<Step> = actions.into_iter().map(|a| Step::Act(a, tag)).collect();
                            s.push(Step::Say(format!(">{line}:ok\r\n").into_bytes()));
                            self.next(s);
                        }
                    }
                }
            }
            Step::Line(l, raw) => self.line(l, raw),
            Step::Act(a, tag) => return self.act(a, tag).map_err(|a| Step::Act(a, tag)),
            Step::Sync(started) => {
                if !started {
                    self.auto_cycle_start();
                }
                if self.planner.current().is_some() || self.state == state::CYCLE {
                    return Err(Step::Sync(true));
                }
            }
            Step::Dwell(n) => {
                if n > 0 {
                    self.wait_until = self.now + 50 * MS;
                    self.steps.push_front(Step::Dwell(n - 1));
                }
            }
            Step::Say(b) => self.out.extend_from_slice(&b),
            Step::Ok => self.ok(),
            Step::Done(tag) => {
                if let Some(e) = self.program.iter_mut().find(|e| e.tag == tag) {
                    e.done = true;
                }
                self.collect();
            }
            Step::SpindleNow(st, rpm) => self.spindle_set(st, rpm),
            Step::CoolantNow(c) => self.coolant_set(c),
            Step::WriteCoord(i, d) => {
                if let Some(c) = self.eeprom.coord.get_mut(i) {
                    *c = d;
                }
            }
            Step::WcoNow => self.report_wco_counter = 0,
            Step::StoreStartup(n, line) => {
                if let Some(s) = self.eeprom.startup.get_mut(n) {
                    *s = line;
                }
            }
            Step::SoftLimit => {
                // limits_soft_check: a hold in motion, to rest, then the reset and the alarm.
                if self.state == state::CYCLE {
                    self.rt_state |= EXEC_FEED_HOLD;
                    return Err(Step::SoftLimit);
                }
                if self.state != state::IDLE && self.state & (state::HOLD | state::JOG) != 0 {
                    return Err(Step::SoftLimit);
                }
                self.mc_reset();
                self.rt_alarm = alarm::SOFT_LIMIT;
            }
            Step::Probe(target, pl, away, no_error, tag) => {
                self.probe_succeeded = false;
                if away {
                    // A probe that never trips reads tripped to a cycle that moves away from it.
                    self.rt_alarm = alarm::PROBE_FAIL_INITIAL;
                    self.gc.position = self.position_mm();
                    return Ok(());
                }
                if self.planner.full() {
                    return Err(Step::Probe(target, pl, away, no_error, tag));
                }
                if self.planner.buffer_line(target, &pl, tag, &self.settings, self.ovr, &mut self.stepper) {
                    self.opened(tag);
                }
                self.rt_state |= EXEC_CYCLE_START;
                self.steps.push_front(Step::ProbeWait(no_error));
            }
            Step::ProbeWait(no_error) => {
                if self.state != state::IDLE {
                    return Err(Step::ProbeWait(no_error));
                }
                if no_error {
                    self.probe_position = self.sys_position;
                } else {
                    self.rt_alarm = alarm::PROBE_FAIL_CONTACT;
                }
                self.exec_rt();
                self.stepper.reset();
                self.planner.reset();
                self.planner.sync_position(self.sys_position);
                if self.settings.idle_lock_ms != 0xff {
                    self.frozen_until =
                        self.frozen_until.max(self.now + self.settings.idle_lock_ms as u64 * MS);
                }
                let p = self.probe_mm();
                self.out
                    .extend_from_slice(format!("[PRB:{}:{}]\r\n", p, self.probe_succeeded as u8).as_bytes());
            }
            Step::Homed(at) => {
                if self.now < at {
                    self.wait_until = at;
                    return Err(Step::Homed(at));
                }
                for i in 0..3 {
                    let mm = if self.settings.homing_dir_mask & (1 << i) != 0 {
                        self.settings.max_travel[i] + self.settings.homing_pulloff
                    } else {
                        -self.settings.homing_pulloff
                    };
                    self.sys_position[i] = (mm * self.settings.steps_per_mm[i]).round() as i32;
                }
                self.gc.position = self.position_mm();
                self.planner.sync_position(self.sys_position);
                self.set_idle();
                self.next((0..g::N_STARTUP_LINE).map(Step::Startup).chain([Step::Ok]).collect());
            }
            Step::Restore(k) => {
                match k {
                    b'$' => self.settings = Settings::generic(),
                    b'#' => self.eeprom.coord = Eeprom::default().coord,
                    _ => {
                        self.settings = Settings::generic();
                        self.eeprom = Eeprom::default();
                    }
                }
                self.say(&format!("[MSG:{}]", g::message(msg::RESTORE_DEFAULTS)));
                self.mc_reset();
                self.ok();
            }
        }
        Ok(())
    }

    fn probe_mm(&self) -> String {
        let inches = self.settings.report_inches;
        (0..3)
            .map(|i| g::coord(self.probe_position[i] as f32 / self.settings.steps_per_mm[i], inches))
            .collect::<Vec<_>>()
            .join(",")
    }

    fn opened(&mut self, tag: u64) {
        if let Some(e) = self.program.iter_mut().find(|e| e.tag == tag) {
            e.open += 1;
        }
    }

    /// A line read from the buffer, dispatched as `protocol_main_loop` does.
    fn line(&mut self, l: Vec<u8>, raw: String) {
        if l.is_empty() {
            self.ok();
            return;
        }
        if l[0] == b'$' {
            self.system(l);
            return;
        }
        if self.state & (state::ALARM | state::JOG) != 0 {
            self.error(status::SYSTEM_GC_LOCK);
            return;
        }
        if let Some(pause) = self.refuse_next.take() {
            self.error(status::GCODE_UNSUPPORTED_COMMAND);
            self.parse_paused_until = self.now + pause;
            return;
        }
        let check = self.state == state::CHECK_MODE;
        let ctx = Context { settings: &self.settings, eeprom: &self.eeprom, check_mode: check };
        match self.gc.execute(&l, &ctx) {
            Err(code) => self.error(code),
            Ok(actions) => {
                let tag = self.next_tag;
                self.next_tag += 1;
                self.program.push_back(Entry { tag, text: raw, open: 0, done: false, record: !check });
                let mut s: Vec<Step> = actions.into_iter().map(|a| Step::Act(a, tag)).collect();
                s.push(Step::Ok);
                s.push(Step::Done(tag));
                self.next(s);
            }
        }
    }

    /// One action of a line; `Err(action)` when it must wait.
    fn act(&mut self, a: Action, tag: u64) -> Result<(), Action> {
        let check = self.state == state::CHECK_MODE;
        match a {
            Action::Sync => self.next(vec![Step::Sync(false)]),
            Action::Spindle { state: st, rpm, sync } => {
                if sync {
                    if !check {
                        self.next(vec![Step::Sync(false), Step::SpindleNow(st, rpm)]);
                    }
                } else {
                    self.spindle_set(st, rpm);
                }
            }
            Action::Coolant { mode, sync } => {
                if sync {
                    if !check {
                        self.next(vec![Step::Sync(false), Step::CoolantNow(mode)]);
                    }
                } else {
                    self.coolant_set(mode);
                }
            }
            Action::Dwell(p) => {
                if !check {
                    let n = (1000.0 / 50.0 * p).ceil();
                    let n = if n.is_finite() && n > 0.0 { n.min(65535.0) as u32 } else { 0 };
                    self.next(vec![Step::Sync(false), Step::Dwell(n)]);
                }
            }
            Action::WriteCoord(i, d) => self.next(vec![Step::Sync(false), Step::WriteCoord(i, d)]),
            Action::Wco => self.next(vec![Step::Sync(false), Step::WcoNow]),
            Action::Line(target, pl) | Action::Jog(target, pl) => {
                let jog = matches!(a, Action::Jog(..));
                if self.settings.soft_limits
                    && self.state != state::JOG
                    && self.settings.outside_travel(&target)
                {
                    self.soft_limit = true;
                    self.next(vec![Step::SoftLimit]);
                    return Ok(());
                }
                if check {
                    return Ok(());
                }
                if self.planner.full() {
                    self.auto_cycle_start();
                    return Err(a);
                }
                if self.planner.buffer_line(target, &pl, tag, &self.settings, self.ovr, &mut self.stepper) {
                    self.opened(tag);
                } else if self.settings.laser && pl.condition & cond::SPINDLE_CW != 0 {
                    self.next(vec![Step::Sync(false), Step::SpindleNow(cond::SPINDLE_CW, pl.spindle_speed)]);
                }
                if jog && self.state == state::IDLE && self.planner.current().is_some() {
                    self.state = state::JOG;
                    self.prep();
                    self.wake_up();
                }
            }
            Action::Probe { target, plan, away, no_error } => {
                if !check {
                    self.next(vec![Step::Sync(false), Step::Probe(target, plan, away, no_error, tag)]);
                }
            }
            Action::Pause => self.rt_state |= EXEC_FEED_HOLD,
            Action::ProgramEnd { machine } => {
                self.ovr = Overrides::default();
                self.spindle_ovr = 100;
                if machine {
                    self.spindle_set(0, 0.0);
                    self.coolant_set(0);
                }
                self.say(&format!("[MSG:{}]", g::message(msg::PROGRAM_END)));
            }
        }
        Ok(())
    }

    /// A `$` line (`system_execute_line`).
    fn system(&mut self, l: Vec<u8>) {
        let cmd = match g::system_command(&l, self.state, &self.settings) {
            Ok(c) => c,
            Err(code) => return self.error(code),
        };
        let inches = self.settings.report_inches;
        match cmd {
            SystemCommand::Help => {
                self.say("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]");
                self.ok();
            }
            SystemCommand::Settings => {
                for s in self.settings.report() {
                    self.say(&s);
                }
                self.ok();
            }
            SystemCommand::Modes => {
                let m = self.gc.report_modes(inches);
                self.say(&m);
                self.ok();
            }
            SystemCommand::Check => {
                if self.state == state::CHECK_MODE {
                    self.mc_reset();
                    self.say(&format!("[MSG:{}]", g::message(msg::DISABLED)));
                } else {
                    self.state = state::CHECK_MODE;
                    self.say(&format!("[MSG:{}]", g::message(msg::ENABLED)));
                }
                self.ok();
            }
            SystemCommand::Unlock => {
                if self.state == state::ALARM {
                    self.say(&format!("[MSG:{}]", g::message(msg::ALARM_UNLOCK)));
                    self.set_idle();
                }
                self.ok();
            }
            SystemCommand::Parameters => {
                let probe = [0, 1, 2].map(|i| self.probe_position[i] as f32 / self.settings.steps_per_mm[i]);
                for s in g::report_parameters(&self.eeprom, &self.gc, probe, self.probe_succeeded, inches) {
                    self.say(&s);
                }
                self.ok();
            }
            SystemCommand::Home => {
                self.state = state::HOMING;
                let s = &self.settings;
                let pos = self.position_mm();
                let far = |i: usize| {
                    if s.homing_dir_mask & (1 << i) != 0 {
                        (pos[i] - s.max_travel[i]).abs()
                    } else {
                        pos[i].abs()
                    }
                };
                // Z first, then X and Y together: each seeks its switch, pulls off, finds it
                // again slowly and pulls off again (with the debounce delays).
                let seek = |d: f32| d as f64 / s.homing_seek.max(1.0) as f64 * 60.0;
                let locate = 2.0 * s.homing_pulloff as f64 / s.homing_feed.max(1.0) as f64 * 60.0
                    + s.homing_pulloff as f64 / s.homing_seek.max(1.0) as f64 * 60.0
                    + 2.0 * s.homing_debounce_ms as f64 / 1000.0;
                let secs = seek(far(2)) + seek(far(0).max(far(1))) + 2.0 * locate;
                let at = self.now + (secs * F_CPU as f64) as u64;
                self.next(vec![Step::Homed(at)]);
            }
            SystemCommand::Sleep => {
                self.rt_state |= EXEC_SLEEP;
                self.ok();
            }
            SystemCommand::BuildInfo => {
                let line = format!("[VER:{}.{}:{}]", g::VERSION, g::VERSION_BUILD, self.eeprom.build_info);
                self.say(&line);
                self.say("[OPT:V,15,128]");
                self.ok();
            }
            SystemCommand::StoreBuildInfo(s) => {
                self.eeprom.build_info = s;
                self.ok();
            }
            SystemCommand::Restore(k) => self.next(vec![Step::Restore(k)]),
            SystemCommand::StartupLines => {
                for n in 0..g::N_STARTUP_LINE {
                    let s = format!("$N{n}={}", self.eeprom.startup[n]);
                    self.say(&s);
                }
                self.ok();
            }
            SystemCommand::StoreStartup(n, line) => {
                let ctx = Context {
                    settings: &self.settings,
                    eeprom: &self.eeprom,
                    check_mode: self.state == state::CHECK_MODE,
                };
                match self.gc.execute(&line, &ctx) {
                    Err(code) => self.error(code),
                    Ok(actions) => {
                        let tag = self.next_tag;
                        self.next_tag += 1;
                        let mut s: Vec<Step> = actions.into_iter().map(|a| Step::Act(a, tag)).collect();
                        s.push(Step::Sync(false));
                        s.push(Step::StoreStartup(n, String::from_utf8_lossy(&line).into_owned()));
                        s.push(Step::Ok);
                        self.next(s);
                    }
                }
            }
            SystemCommand::Set(p, v) => match self.settings.store(p, v) {
                Err(code) => self.error(code),
                Ok(Stored::WcoChanged) => self.next(vec![Step::Sync(false), Step::WcoNow, Step::Ok]),
                Ok(Stored::SpindleInit) => {
                    self.spindle_on = false;
                    self.ok();
                }
                Ok(Stored::Plain) => self.ok(),
            },
            SystemCommand::Jog => {
                let ctx = Context { settings: &self.settings, eeprom: &self.eeprom, check_mode: false };
                match self.gc.execute(&l, &ctx) {
                    Err(code) => self.error(code),
                    Ok(actions) => {
                        let mut s: Vec<Step> = actions.into_iter().map(|a| Step::Act(a, 0)).collect();
                        s.push(Step::Ok);
                        self.next(s);
                    }
                }
            }
        }
    }

    /// `report_realtime_status`.
    fn status_report(&mut self) {
        let s = &self.settings;
        let inches = s.report_inches;
        let mut pos = self.position_mm();
        let name = match self.state {
            state::IDLE => "Idle".to_string(),
            state::CYCLE => "Run".to_string(),
            state::HOLD if self.suspend & SUSPEND_JOG_CANCEL == 0 => {
                format!("Hold:{}", if self.suspend & SUSPEND_HOLD_COMPLETE != 0 { 0 } else { 1 })
            }
            state::HOLD | state::JOG => "Jog".to_string(),
            state::HOMING => "Home".to_string(),
            state::ALARM => "Alarm".to_string(),
            state::CHECK_MODE => "Check".to_string(),
            state::SAFETY_DOOR => {
                let n = if self.suspend & SUSPEND_INITIATE_RESTORE != 0 {
                    3
                } else if self.suspend & SUSPEND_RETRACT_COMPLETE != 0 {
                    if self.suspend & SUSPEND_SAFETY_DOOR_AJAR != 0 {
                        1
                    } else {
                        0
                    }
                } else {
                    2
                };
                format!("Door:{n}")
            }
            state::SLEEP => "Sleep".to_string(),
            _ => String::new(),
        };
        let mpos = s.status_mask & 1 != 0;
        let wco = self.gc.wco();
        if !mpos {
            for i in 0..3 {
                pos[i] -= wco[i];
            }
        }
        let v = |a: &[f32; 3]| a.iter().map(|&x| g::coord(x, inches)).collect::<Vec<_>>().join(",");
        let mut r = format!("<{name}|{}:{}", if mpos { "MPos" } else { "WPos" }, v(&pos));
        if s.status_mask & 2 != 0 {
            r.push_str(&format!("|Bf:{},{}", self.planner.available(), RX_BUFFER_SIZE - self.rx.len()));
        }
        let moving =
            self.state & (state::CYCLE | state::HOMING | state::HOLD | state::JOG | state::SAFETY_DOOR) != 0;
        let feed = if moving { self.stepper.current_speed() } else { 0.0 };
        r.push_str(&format!("|FS:{},{}", g::rate(feed, inches), g::print_float(self.spindle_speed, 0)));
        if self.report_wco_counter > 0 {
            self.report_wco_counter -= 1;
        } else {
            self.report_wco_counter = if moving { 30 - 1 } else { 10 - 1 };
            if self.report_ovr_counter == 0 {
                self.report_ovr_counter = 1;
            }
            r.push_str(&format!("|WCO:{}", v(&wco)));
        }
        if self.report_ovr_counter > 0 {
            self.report_ovr_counter -= 1;
        } else {
            self.report_ovr_counter = if moving { 20 - 1 } else { 10 - 1 };
            r.push_str(&format!("|Ov:{},{},{}", self.ovr.feed, self.ovr.rapid, self.spindle_ovr));
            let sp = if self.spindle_on {
                if self.spindle_ccw {
                    SPINDLE_STATE_CCW
                } else {
                    SPINDLE_STATE_CW
                }
            } else {
                0
            };
            if sp != 0 || self.coolant != 0 {
                r.push_str("|A:");
                if sp != 0 {
                    r.push(if sp == SPINDLE_STATE_CW { 'S' } else { 'C' });
                }
                if self.coolant & cond::COOLANT_FLOOD != 0 {
                    r.push('F');
                }
            }
        }
        r.push('>');
        self.say(&r);
    }
}
