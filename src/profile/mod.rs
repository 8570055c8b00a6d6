//! Device profiles as data (docs/devices.md): plotter language, unit, papers with their hard-clip ranges,
//! speeds, serial settings. Shipped profiles are compiled in from `profiles/`; users add their own in
//! the platform config directory (`~/.config/penplot/profiles/` on Linux) or pass a path.

mod flow;
mod plotter_map;
pub use flow::Flow;
pub use plotter_map::PlotterMap;

use crate::error::{Error, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The profiles shipped with penplot, compiled in so the binary works from any directory.
pub const SHIPPED: &[(&str, &str)] = &[
    ("hp7475a", include_str!("../../profiles/hp7475a.toml")),
    ("hp7550a", include_str!("../../profiles/hp7550a.toml")),
    ("hp7440a", include_str!("../../profiles/hp7440a.toml")),
    ("hp7585b", include_str!("../../profiles/hp7585b.toml")),
    ("draftmaster", include_str!("../../profiles/draftmaster.toml")),
    ("roland-dxy", include_str!("../../profiles/roland-dxy.toml")),
    ("grbl-servo", include_str!("../../profiles/grbl-servo.toml")),
    ("grbl-z", include_str!("../../profiles/grbl-z.toml")),
    ("marlin", include_str!("../../profiles/marlin.toml")),
    ("axidraw-v3", include_str!("../../profiles/axidraw-v3.toml")),
    ("axidraw-se-a3", include_str!("../../profiles/axidraw-se-a3.toml")),
    ("axidraw-minikit", include_str!("../../profiles/axidraw-minikit.toml")),
];

/// The most pens a profile may have (HP-GL `SP` takes at most 255 on any HP plotter).
pub const MAX_PENS: u32 = 255;
/// The fastest speed a profile may give, mm/s (10 m/s: beyond any plotter).
pub const MAX_SPEED_MM_S: f64 = 10_000.0;
/// The largest paper a profile may give, mm (a 100 m roll).
pub const MAX_PAPER_MM: f64 = 100_000.0;

/// The plotter language a device speaks.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Language {
    /// HP-GL (HP 7470A/7475A/7550A, Roland DXY).
    Hpgl,
    /// HP-GL/2.
    Hpgl2,
    /// G-code (Grbl, Marlin).
    Gcode,
    /// The EiBotBoard's command set (AxiDraw): the host plans every move ([`crate::motion::ebb`]).
    Ebb,
}

impl std::fmt::Display for Language {
    /// The language as its users write it: `HP-GL`, `HP-GL/2`, `G-code`, `EBB`.
    ///
    /// ```
    /// assert_eq!(penplot::profile::Language::Hpgl2.to_string(), "HP-GL/2");
    /// ```
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(match self {
            Language::Hpgl => "HP-GL",
            Language::Hpgl2 => "HP-GL/2",
            Language::Gcode => "G-code",
            Language::Ebb => "EBB",
        })
    }
}

/// Where plotter (0, 0) is.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Origin {
    /// At the lower-left corner of the hard-clip area (flatbed plotters).
    Corner,
    /// At the centre of the paper (drum plotters such as the 7585B).
    Center,
}

/// A paper the device takes, with its hard-clip range in plotter units, as loaded.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Paper {
    /// Name used with `--paper`.
    pub name: String,
    /// Physical size in mm, as loaded (x along the plotter's x axis).
    pub size_mm: [f64; 2],
    /// Hard-clip range along x, plotter units.
    pub x_range: [i64; 2],
    /// Hard-clip range along y, plotter units.
    pub y_range: [i64; 2],
}

/// Speeds and times for the plot-time model.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Speed {
    /// Pen-down speed, mm/s.
    pub pen_down_mm_s: f64,
    /// Pen-up speed, mm/s.
    pub pen_up_mm_s: f64,
    /// Acceleration, mm/s².
    pub accel_mm_s2: f64,
    /// Time to lift or drop the pen, s.
    pub pen_lift_s: f64,
    /// Time to change pens, s.
    pub pen_change_s: f64,
    /// Per-axis speed limits `[x, y]`, mm/s (a drum plotter's paper axis may be slower).
    #[serde(default)]
    pub axis_mm_s: Option<[f64; 2]>,
    /// Per-axis acceleration limits `[x, y]`, mm/s².
    #[serde(default)]
    pub axis_accel_mm_s2: Option<[f64; 2]>,
    /// Junction deviation, mm (Grbl `$11`): the firmware plans through corners at the speed this
    /// allows ([`crate::motion`]); without it every corner is a stop.
    #[serde(default)]
    pub junction_deviation_mm: Option<f64>,
}

/// Serial-line settings.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Serial {
    /// Baud rate.
    pub baud: u32,
    /// Flow control: `xonxoff`, `hardware`, `buffer-query`, `enq-ack`, `grbl`, `marlin`.
    pub flow: Flow,
    /// Device buffer size in bytes.
    pub buffer: usize,
    /// Bytes kept free in the buffer.
    pub reserve: usize,
}

/// Per-pen settings (HP-GL `VS` and `FS`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PenSetting {
    /// Pen number.
    pub pen: u32,
    /// Velocity in cm/s (`VS v,pen`).
    pub velocity_cm_s: Option<f64>,
    /// Force (`FS f,pen`, 1–8 on the 7550A) where the device has it.
    pub force: Option<u32>,
}

/// A G-code dialect: how the pen goes up and down and what frames a job.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GcodeDialect {
    /// Lines that lift the pen (`M5`, `M280 P0 S90`, `G0 Z5`).
    pub pen_up: Vec<String>,
    /// Lines that lower the pen (`M3 S30`, `M280 P0 S30`, `G1 Z0 F500`).
    pub pen_down: Vec<String>,
    /// Dwell after each pen move, seconds (`G4 P…`; Grbl takes seconds, Marlin milliseconds).
    pub dwell_s: f64,
    /// Whether `G4 P` counts milliseconds (Marlin) rather than seconds (Grbl).
    #[serde(default)]
    pub dwell_in_ms: bool,
    /// Lines before the job (units, absolute mode, homing).
    pub header: Vec<String>,
    /// Lines after the job.
    pub footer: Vec<String>,
    /// Whether G2/G3 arcs are understood.
    #[serde(default)]
    pub arcs: bool,
    /// Decimals written per coordinate.
    #[serde(default = "default_decimals")]
    pub decimals: usize,
}

impl GcodeDialect {
    /// A dialect with only pen commands (no header, footer or dwell), for reading a job's lines.
    ///
    /// ```
    /// let d = penplot::profile::GcodeDialect::with_pens(&["M5".into()], &["M3 S30".into()]);
    /// assert_eq!(d.pen_down, ["M3 S30"]);
    /// ```
    pub fn with_pens(pen_up: &[String], pen_down: &[String]) -> GcodeDialect {
        GcodeDialect {
            pen_up: pen_up.to_vec(),
            pen_down: pen_down.to_vec(),
            dwell_s: 0.0,
            dwell_in_ms: false,
            header: Vec::new(),
            footer: Vec::new(),
            arcs: true,
            decimals: 3,
        }
    }
}

/// The kind of pen-lift servo of an EBB machine (`[ebb] servo`): the maker's `penlift` option.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ServoKind {
    /// The standard hobby servo on pin B1, its pulse sent every 24 ms (8 channels of 3 ms).
    #[default]
    Standard,
    /// The narrow-band brushless servo of newer machines on pin B2, its pulse sent every 3 ms
    /// (one channel).
    NarrowBand,
}

/// A Grbl controller's settings that the speeds do not give (`[grbl]`): its `$$` beyond steps per
/// mm (one over the resolution), rates, accelerations and junction deviation, which come from
/// `resolution_mm` and `[speed]`. What is not given is Grbl 1.1h's default.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GrblSettings {
    /// `$10`, the status report mask (1: MPos; 2: buffer state; 3: both).
    #[serde(default)]
    pub status_mask: Option<u8>,
    /// `$130`–`$132`, the travel of each axis, mm.
    #[serde(default)]
    pub travel_mm: Option<[f64; 3]>,
    /// `$31`, `$30`: the spindle (or servo) range, RPM, `[min, max]`.
    #[serde(default)]
    pub spindle_rpm: Option<[f64; 2]>,
    /// `$32`, laser mode.
    #[serde(default)]
    pub laser: bool,
    /// `$22`, the homing cycle (the simulated machine has switches at its home corner).
    #[serde(default)]
    pub homing: bool,
    /// `$12`, arc tolerance, mm.
    #[serde(default)]
    pub arc_tolerance_mm: Option<f64>,
    /// `$1`, how long the motors stay locked after a move, ms (255: always).
    #[serde(default)]
    pub idle_lock_ms: Option<u8>,
    /// `$102`, Z steps per mm (else X's).
    #[serde(default)]
    pub z_steps_per_mm: Option<f64>,
    /// `$112` in mm/s (else X's rate).
    #[serde(default)]
    pub z_rate_mm_s: Option<f64>,
    /// `$122`, mm/s² (else X's).
    #[serde(default)]
    pub z_accel_mm_s2: Option<f64>,
}

/// An EiBotBoard device (AxiDraw): motors, servo and the planner's extra limits (`[ebb]`).
///
/// The pen servo is described as the maker's software describes it ([`crate::motion::servo`]):
/// its kind, the pen's heights and rates in % ; the `SC` values and the `SP` waits are computed
/// from that model. The explicit `servo_up`, `servo_down`, `servo_rate_up`, `servo_rate_down`,
/// `pen_up_ms` and `pen_down_ms` of older profiles still replace what the model computes.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EbbSettings {
    /// `EM` microstepping mode (1 = 16×, 2 = 8×, 3 = 4×, 4 = 2×, 5 = full steps).
    pub microstepping: u32,
    /// Steps of the XY grid per mm (motor 1 takes x + y of them, motor 2 x − y).
    pub steps_per_mm: f64,
    /// The firmware's highest step rate of one motor, steps/s.
    pub max_step_rate: f64,
    /// Acceleration with the pen up, mm/s² (`speed.accel_mm_s2` is the pen-down one).
    pub pen_up_accel_mm_s2: f64,
    /// The pen-lift servo: `"standard"` (the default) or `"narrow-band"`.
    #[serde(default)]
    pub servo: ServoKind,
    /// The servo's pulse at 0 %, 83.3 ns units (default: the kind's, 9855 or 5400).
    #[serde(default)]
    pub servo_min: Option<u32>,
    /// The servo's pulse at 100 % (default: the kind's, 27831 or 12600).
    #[serde(default)]
    pub servo_max: Option<u32>,
    /// The firmware's servo cycle, ms: a multiple of 3 (the kind's: 24 or 3). The host sends
    /// `SC,8` with `servo_cycle_ms / 3` channels.
    #[serde(default)]
    pub servo_cycle_ms: Option<u32>,
    /// The time to sweep the whole range at 100 % rate, ms (the kind's: 200 or 70).
    #[serde(default)]
    pub servo_sweep_ms: Option<f64>,
    /// Pen-up height, % of the servo's range (the maker's `pen_pos_up`, default 60).
    #[serde(default = "default_pen_pos_up")]
    pub pen_pos_up: f64,
    /// Pen-down height, % (`pen_pos_down`, default 30).
    #[serde(default = "default_pen_pos_down")]
    pub pen_pos_down: f64,
    /// Raising rate, % of full speed (`pen_rate_raise`, default 75).
    #[serde(default = "default_pen_rate_raise")]
    pub pen_rate_raise: f64,
    /// Lowering rate, % (`pen_rate_lower`, default 50).
    #[serde(default = "default_pen_rate_lower")]
    pub pen_rate_lower: f64,
    /// Extra delay after raising the pen, ms (`pen_delay_up`, default 0; may be negative).
    #[serde(default)]
    pub pen_delay_up: i32,
    /// Extra delay after lowering the pen, ms (`pen_delay_down`).
    #[serde(default)]
    pub pen_delay_down: i32,
    /// Override: the servo pen-up position (`SC,4`), 83.3 ns units.
    #[serde(default)]
    pub servo_up: Option<u32>,
    /// Override: the servo pen-down position (`SC,5`).
    #[serde(default)]
    pub servo_down: Option<u32>,
    /// Override: the servo rate raising the pen (`SC,11`), units per servo cycle.
    #[serde(default)]
    pub servo_rate_up: Option<u32>,
    /// Override: the servo rate lowering the pen (`SC,12`).
    #[serde(default)]
    pub servo_rate_down: Option<u32>,
    /// Override: the delay after raising the pen (`SP,1,<ms>`), ms.
    #[serde(default)]
    pub pen_up_ms: Option<u32>,
    /// Override: the delay after lowering the pen (`SP,0,<ms>`), ms.
    #[serde(default)]
    pub pen_down_ms: Option<u32>,
    /// Longest `SM` time slice, ms.
    pub slice_ms: u32,
}

fn default_pen_pos_up() -> f64 {
    60.0
}

fn default_pen_pos_down() -> f64 {
    30.0
}

fn default_pen_rate_raise() -> f64 {
    75.0
}

fn default_pen_rate_lower() -> f64 {
    50.0
}

fn default_decimals() -> usize {
    3
}

/// A device profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Short name (`hp7475a`).
    pub name: String,
    /// One line for `penplot devices`.
    pub description: String,
    /// The language it speaks.
    pub language: Language,
    /// One plotter unit in mm.
    pub unit_mm: f64,
    /// The smallest distance the device really moves, mm (one motor step): strokes whose whole
    /// extent is below it are not plotted. Without it, one plotter unit ([`Profile::resolution`]).
    #[serde(default)]
    pub resolution_mm: Option<f64>,
    /// Number of pens.
    pub pens: u32,
    /// Where plotter (0, 0) is.
    pub origin: Origin,
    /// Whether plotter y points up (away from the user) — the page's y points down.
    pub y_up: bool,
    /// Speeds for the plot-time model.
    pub speed: Speed,
    /// Serial settings.
    pub serial: Serial,
    /// Papers, the first being the default.
    #[serde(rename = "paper")]
    pub papers: Vec<Paper>,
    /// Per-pen velocity and force.
    #[serde(default, rename = "pen")]
    pub pen_settings: Vec<PenSetting>,
    /// The G-code dialect (G-code devices only).
    #[serde(default)]
    pub gcode: Option<GcodeDialect>,
    /// The EBB settings (EBB devices only).
    #[serde(default)]
    pub ebb: Option<EbbSettings>,
    /// The Grbl settings beyond the motion limits (`[grbl]`, Grbl devices only): what the
    /// simulated Grbl reports in `$$` and runs with ([`crate::lang::grbl::Settings::of`]).
    #[serde(default)]
    pub grbl: Option<GrblSettings>,
}

impl Profile {
    /// Parses a profile from TOML text; `origin` names the file for error messages.
    pub fn parse(text: &str, origin: &str) -> Result<Profile> {
        let p: Profile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(1);
            Error::at(origin, line, e.message().trim())
        })?;
        p.validate().map_err(|m| Error::input(format!("{origin}: {m}")))?;
        Ok(p)
    }

    /// Checks every value a profile carries against the range a real plotter could have, so that
    /// nothing absurd (a NaN speed, a zero baud rate, a hard-clip range of ±9.2·10¹⁸ units) ever
    /// reaches the writers, the time model or a serial port. Returns what is wrong and the range
    /// that is accepted.
    pub fn validate(&self) -> std::result::Result<(), String> {
        fn range(key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> std::result::Result<(), String> {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(format!("`{key}` = {v} is out of range: give {lo} to {hi} {unit}"))
            }
        }
        fn positive(key: &str, v: f64, hi: f64, unit: &str) -> std::result::Result<(), String> {
            range(key, v, 0.0, hi, unit)?;
            if v > 0.0 {
                Ok(())
            } else {
                Err(format!("`{key}` must be positive (up to {hi} {unit})"))
            }
        }
        if self.name.trim().is_empty() {
            return Err("`name` is empty".into());
        }
        range("unit_mm", self.unit_mm, 1e-4, 10.0, "mm")?;
        if let Some(r) = self.resolution_mm {
            range("resolution_mm", r, 1e-4, 1.0, "mm")?;
        }
        range("pens", self.pens as f64, 1.0, MAX_PENS as f64, "pens")?;
        let s = &self.speed;
        positive("speed.pen_down_mm_s", s.pen_down_mm_s, MAX_SPEED_MM_S, "mm/s")?;
        positive("speed.pen_up_mm_s", s.pen_up_mm_s, MAX_SPEED_MM_S, "mm/s")?;
        positive("speed.accel_mm_s2", s.accel_mm_s2, 1e6, "mm/s²")?;
        range("speed.pen_lift_s", s.pen_lift_s, 0.0, 60.0, "s")?;
        range("speed.pen_change_s", s.pen_change_s, 0.0, 600.0, "s")?;
        if let Some([x, y]) = s.axis_mm_s {
            positive("speed.axis_mm_s[0]", x, MAX_SPEED_MM_S, "mm/s")?;
            positive("speed.axis_mm_s[1]", y, MAX_SPEED_MM_S, "mm/s")?;
        }
        if let Some([x, y]) = s.axis_accel_mm_s2 {
            positive("speed.axis_accel_mm_s2[0]", x, 1e6, "mm/s²")?;
            positive("speed.axis_accel_mm_s2[1]", y, 1e6, "mm/s²")?;
        }
        if let Some(j) = s.junction_deviation_mm {
            range("speed.junction_deviation_mm", j, 0.0, 10.0, "mm")?;
        }
        let ser = &self.serial;
        range("serial.baud", ser.baud as f64, 50.0, 4_000_000.0, "baud")?;
        if ser.flow.is_gcode() != (self.language == Language::Gcode) {
            return Err(format!(
                "`serial.flow` = `{}` does not fit {} device: HP-GL plotters take buffer-query, xonxoff, hardware or enq-ack; G-code controllers grbl or marlin",
                ser.flow.name(),
                if self.language == Language::Gcode { "a G-code" } else { "an HP-GL" }
            ));
        }
        range("serial.buffer", ser.buffer as f64, 16.0, 16_777_216.0, "bytes")?;
        if ser.reserve >= ser.buffer {
            return Err(format!(
                "`serial.reserve` = {} must be smaller than `serial.buffer` = {}",
                ser.reserve, ser.buffer
            ));
        }
        for ps in &self.pen_settings {
            range("pen.pen", ps.pen as f64, 1.0, self.pens as f64, "(the profile's pens)")?;
            if let Some(v) = ps.velocity_cm_s {
                positive("pen.velocity_cm_s", v, 1000.0, "cm/s")?;
            }
            if let Some(f) = ps.force {
                range("pen.force", f as f64, 1.0, 255.0, "")?;
            }
        }
        if (self.language == Language::Ebb) != (ser.flow == Flow::Ebb) {
            return Err(
                "an EBB device (`language = \"ebb\"`) takes `serial.flow = \"ebb\"`, and only it does".into(),
            );
        }
        if self.language == Language::Ebb {
            let e = self.ebb.as_ref().ok_or_else(|| {
                "an EBB profile needs an [ebb] table (steps_per_mm, servo, delays)".to_string()
            })?;
            range("ebb.microstepping", e.microstepping as f64, 1.0, 5.0, "")?;
            positive("ebb.steps_per_mm", e.steps_per_mm, 1000.0, "steps/mm")?;
            range("ebb.max_step_rate", e.max_step_rate, 1.0, 25_000.0, "steps/s")?;
            positive("ebb.pen_up_accel_mm_s2", e.pen_up_accel_mm_s2, 1e6, "mm/s²")?;
            let opt = |key: &str, v: Option<u32>, lo: f64, hi: f64, unit: &str| match v {
                Some(v) => range(key, v as f64, lo, hi, unit),
                None => Ok(()),
            };
            opt("ebb.servo_up", e.servo_up, 1.0, 65535.0, "")?;
            opt("ebb.servo_down", e.servo_down, 1.0, 65535.0, "")?;
            opt("ebb.servo_rate_up", e.servo_rate_up, 0.0, 65535.0, "")?;
            opt("ebb.servo_rate_down", e.servo_rate_down, 0.0, 65535.0, "")?;
            opt("ebb.pen_up_ms", e.pen_up_ms, 0.0, 60_000.0, "ms")?;
            opt("ebb.pen_down_ms", e.pen_down_ms, 0.0, 60_000.0, "ms")?;
            opt("ebb.servo_min", e.servo_min, 1.0, 65535.0, "(83.3 ns units)")?;
            opt("ebb.servo_max", e.servo_max, 1.0, 65535.0, "(83.3 ns units)")?;
            opt("ebb.servo_cycle_ms", e.servo_cycle_ms, 3.0, 72.0, "ms")?;
            if e.servo_cycle_ms.is_some_and(|c| c % 3 != 0) {
                return Err("`ebb.servo_cycle_ms` is a whole number of 3 ms servo channels (3 to 72)".into());
            }
            if let Some(s) = e.servo_sweep_ms {
                positive("ebb.servo_sweep_ms", s, 10_000.0, "ms")?;
            }
            let m = e.servo_model();
            if m.min >= m.max {
                return Err(format!(
                    "the servo's range `servo_min` {} .. `servo_max` {} is empty",
                    m.min, m.max
                ));
            }
            range("ebb.pen_pos_up", e.pen_pos_up, 0.0, 100.0, "%")?;
            range("ebb.pen_pos_down", e.pen_pos_down, 0.0, 100.0, "%")?;
            range("ebb.pen_rate_raise", e.pen_rate_raise, 1.0, 100.0, "%")?;
            range("ebb.pen_rate_lower", e.pen_rate_lower, 1.0, 100.0, "%")?;
            range("ebb.pen_delay_up", e.pen_delay_up as f64, -60_000.0, 60_000.0, "ms")?;
            range("ebb.pen_delay_down", e.pen_delay_down as f64, -60_000.0, 60_000.0, "ms")?;
            range("ebb.slice_ms", e.slice_ms as f64, 5.0, 1000.0, "ms")?;
            // The host plans every move: a crawl would be millions of commands.
            range("speed.pen_down_mm_s", s.pen_down_mm_s, 1.0, MAX_SPEED_MM_S, "mm/s (an EBB plan)")?;
            range("speed.pen_up_mm_s", s.pen_up_mm_s, 1.0, MAX_SPEED_MM_S, "mm/s (an EBB plan)")?;
            range("speed.accel_mm_s2", s.accel_mm_s2, 1.0, 1e6, "mm/s² (an EBB plan)")?;
            range("ebb.pen_up_accel_mm_s2", e.pen_up_accel_mm_s2, 1.0, 1e6, "mm/s² (an EBB plan)")?;
            if (e.steps_per_mm * self.unit_mm - 1.0).abs() > 1e-9 {
                return Err("an EBB profile's `unit_mm` is one step: 1 / `ebb.steps_per_mm`".into());
            }
            if s.axis_mm_s.is_none() || s.axis_accel_mm_s2.is_none() {
                return Err(
                    "an EBB profile gives its motors' limits: `speed.axis_mm_s` and `speed.axis_accel_mm_s2`"
                        .into(),
                );
            }
        }
        if self.language == Language::Gcode && self.gcode.is_none() {
            return Err(
                "a G-code profile needs a [gcode] table (pen_up, pen_down, header, footer, dwell_s)".into()
            );
        }
        if let Some(g) = &self.gcode {
            range("gcode.dwell_s", g.dwell_s, 0.0, 60.0, "s")?;
            range("gcode.decimals", g.decimals as f64, 0.0, 6.0, "decimals")?;
            for line in g.pen_up.iter().chain(&g.pen_down).chain(&g.header).chain(&g.footer) {
                if line.contains(['\n', '\r']) || line.len() > 100 {
                    return Err(format!("[gcode] line `{line}` holds a line break or is over 100 bytes"));
                }
            }
        }
        if self.papers.is_empty() {
            return Err("a profile needs at least one [[paper]]".into());
        }
        for paper in &self.papers {
            let key = |k: &str| format!("paper `{}` {k}", paper.name);
            positive(&key("size_mm[0]"), paper.size_mm[0], MAX_PAPER_MM, "mm")?;
            positive(&key("size_mm[1]"), paper.size_mm[1], MAX_PAPER_MM, "mm")?;
            for (k, r) in [("x_range", paper.x_range), ("y_range", paper.y_range)] {
                if r[1] <= r[0] {
                    return Err(format!("paper `{}` has an empty hard-clip range", paper.name));
                }
                for v in r {
                    range(
                        &key(k),
                        v as f64 * self.unit_mm,
                        -MAX_PAPER_MM,
                        MAX_PAPER_MM,
                        "mm (in plotter units)",
                    )?;
                }
            }
        }
        Ok(())
    }

    /// The device's resolution in mm: `resolution_mm`, else one plotter unit (`unit_mm`). The
    /// writers drop a stroke whose extent after rounding is below it.
    pub fn resolution(&self) -> f64 {
        self.resolution_mm.unwrap_or(self.unit_mm)
    }

    /// Finds a profile: a path (containing `/` or ending in `.toml`), else a user profile of that
    /// name, else a shipped one.
    ///
    /// ```
    /// let p = penplot::profile::Profile::find("hp7475a")?;
    /// assert_eq!(p.pens, 6);
    /// // The A4 hard-clip range of docs/devices.md, in plotter units of 0.02488 mm.
    /// assert_eq!(p.paper(Some("A4"))?.x_range, [0, 11040]);
    /// assert!(penplot::profile::Profile::find("no-such-plotter").is_err());
    /// # Ok::<(), penplot::Error>(())
    /// ```
    pub fn find(name: &str) -> Result<Profile> {
        if name.contains('/') || name.ends_with(".toml") {
            let text = crate::input::file::read_text(name.as_ref(), name, MAX_PROFILE_BYTES)?;
            return Profile::parse(&text, name);
        }
        if let Some(dir) = user_dir() {
            let path = dir.join(format!("{name}.toml"));
            if path.exists() {
                let shown = path.display().to_string();
                let text = crate::input::file::read_text(&path, &shown, MAX_PROFILE_BYTES)?;
                return Profile::parse(&text, &shown);
            }
        }
        // Shipped names are lower case; `HP7475A` as the plotter's badge spells it is the same.
        if let Some((n, text)) = SHIPPED.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)) {
            return Profile::parse(text, &format!("profiles/{n}.toml"));
        }
        let known: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
        Err(Error::input(format!(
            "unknown device `{name}`: use one of {} (see `penplot devices`) or a path to a profile .toml",
            known.join(", ")
        )))
    }

    /// Every profile: shipped ones, then the user's (a user profile of the same name replaces the
    /// shipped one). Profiles that fail to parse are returned as errors so they can be reported.
    pub fn all() -> Vec<(String, Result<Profile>)> {
        let mut out: Vec<(String, Result<Profile>)> = SHIPPED
            .iter()
            .map(|(n, t)| (format!("shipped: {n}"), Profile::parse(t, &format!("profiles/{n}.toml"))))
            .collect();
        if let Some(dir) = user_dir() {
            if let Ok(entries) = std::fs::read_dir(&dir) {
                let mut paths: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
                paths.sort();
                for path in paths.into_iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
                    let shown = path.display().to_string();
                    let r = crate::input::file::read_text(&path, &shown, MAX_PROFILE_BYTES)
                        .and_then(|t| Profile::parse(&t, &shown));
                    if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                        out.retain(|(n, _)| n != &format!("shipped: {stem}"));
                    }
                    out.push((format!("user: {shown}"), r));
                }
            }
        }
        out
    }

    /// The paper called `name`, or the first paper when `None`.
    pub fn paper(&self, name: Option<&str>) -> Result<&Paper> {
        match name {
            None => Ok(&self.papers[0]),
            Some(n) => self.papers.iter().find(|p| p.name.eq_ignore_ascii_case(n)).ok_or_else(|| {
                let names: Vec<&str> = self.papers.iter().map(|p| p.name.as_str()).collect();
                Error::usage(format!(
                    "device `{}` has no paper `{n}`: use one of {}",
                    self.name,
                    names.join(", ")
                ))
            }),
        }
    }

    /// The paper for a drawing on `page`: the one called `name` where given; else the paper whose
    /// sheet is the page's size (either way round, within a millimetre), so a scene's `size =
    /// "a3"` plots on the device's A3; else the first paper.
    ///
    /// ```
    /// use penplot::geom::PageSize;
    /// let p = penplot::profile::Profile::find("hp7475a")?;
    /// assert_eq!(p.paper_for_page(None, PageSize::new(420.0, 297.0))?.name, "a3");
    /// assert_eq!(p.paper_for_page(None, PageSize::new(297.0, 420.0))?.name, "a3");
    /// assert_eq!(p.paper_for_page(None, PageSize::new(100.0, 50.0))?.name, "a4");
    /// assert_eq!(p.paper_for_page(Some("a4"), PageSize::new(420.0, 297.0))?.name, "a4");
    /// # Ok::<(), penplot::Error>(())
    /// ```
    pub fn paper_for_page(&self, name: Option<&str>, page: crate::geom::PageSize) -> Result<&Paper> {
        if name.is_some() {
            return self.paper(name);
        }
        let same = |a: f64, b: f64| (a - b).abs() <= 1.0;
        let found = self.papers.iter().find(|p| {
            let [w, h] = p.size_mm;
            (same(w, page.width) && same(h, page.height)) || (same(w, page.height) && same(h, page.width))
        });
        Ok(found.unwrap_or(&self.papers[0]))
    }

    /// Sets the hard-clip range of paper `name` to what the plotter reported (`OH` on a drum
    /// plotter, whose limits depend on the sheet loaded). Ranges that are empty are refused.
    pub fn set_hard_clip(&mut self, name: &str, x: [i64; 2], y: [i64; 2]) -> Result<()> {
        if x[0] >= x[1] || y[0] >= y[1] {
            return Err(Error::device(format!(
                "the plotter reports empty limits {x:?} × {y:?}: is a sheet loaded?"
            )));
        }
        let profile = self.name.clone();
        let paper = self
            .papers
            .iter_mut()
            .find(|p| p.name.eq_ignore_ascii_case(name))
            .ok_or_else(|| Error::usage(format!("device `{profile}` has no paper `{name}`")))?;
        paper.x_range = x;
        paper.y_range = y;
        Ok(())
    }
}

/// The user's profile directory (`$XDG_CONFIG_HOME/penplot/profiles` or `~/.config/penplot/profiles`).
pub fn user_dir() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".config")))?;
    Some(base.join("penplot").join("profiles"))
}

/// The largest profile file read, bytes (a profile is a few kilobytes).
pub const MAX_PROFILE_BYTES: u64 = 1 << 20;

/// The 1-based line of byte offset `pos` in `text`.
pub fn line_of(text: &str, pos: usize) -> usize {
    text.as_bytes()[..pos.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_profiles_parse() {
        for (name, text) in SHIPPED {
            let p = Profile::parse(text, name).unwrap();
            assert_eq!(&p.name, name);
        }
        let p = Profile::find("hp7475a").unwrap();
        assert_eq!(p.paper(Some("A3")).unwrap().x_range, [0, 16158]);
        assert!(Profile::find("hp9999").unwrap_err().message.contains("unknown device"));
    }

    #[test]
    fn the_flow_is_typed_and_fits_the_language() {
        let text = SHIPPED.iter().find(|(n, _)| *n == "hp7475a").map(|(_, t)| *t).unwrap();
        assert_eq!(Profile::parse(text, "x").unwrap().serial.flow, Flow::BufferQuery);
        let bad = text.replace("flow = \"buffer-query\"", "flow = \"pigeon\"");
        let e = Profile::parse(&bad, "x").unwrap_err().message;
        assert!(e.contains("pigeon") && e.contains("xonxoff") && !e.contains('\n'), "{e}");
        let wrong = text.replace("flow = \"buffer-query\"", "flow = \"grbl\"");
        let e = Profile::parse(&wrong, "x").unwrap_err().message;
        assert!(e.contains("does not fit an HP-GL device"), "{e}");
    }

    #[test]
    fn resolution_defaults_to_the_unit_and_is_validated() {
        let hp = Profile::find("hp7475a").unwrap();
        assert_eq!(hp.resolution(), hp.unit_mm);
        // Grbl's $100/$101 = 250 steps/mm.
        assert_eq!(Profile::find("grbl-servo").unwrap().resolution(), 0.004);
        assert_eq!(Profile::find("grbl-z").unwrap().resolution(), 0.004);
        let text = SHIPPED.iter().find(|(n, _)| *n == "hp7475a").map(|(_, t)| *t).unwrap();
        for bad in ["0", "-0.01", "nan", "2.0"] {
            let t = text.replacen("pens = 6", &format!("resolution_mm = {bad}\npens = 6"), 1);
            let e = Profile::parse(&t, "p.toml").unwrap_err();
            assert!(e.message.contains("resolution_mm"), "{bad}: {}", e.message);
        }
        let t = text.replacen("pens = 6", "resolution_mm = 0.05\npens = 6", 1);
        assert_eq!(Profile::parse(&t, "p.toml").unwrap().resolution(), 0.05);
    }

    #[test]
    fn bad_profiles_name_the_line() {
        let e = Profile::parse("name = \"x\"\nbogus = 1\n", "p.toml").unwrap_err();
        assert!(e.message.starts_with("p.toml:"), "{}", e.message);
    }
}
