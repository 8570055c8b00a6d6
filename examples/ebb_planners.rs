//! Plot time of the same drawings on an AxiDraw under three plans (BENCHMARKS.md, "AxiDraw
//! planner"):
//!
//! - penplot's planner ([`penplot::motion::ebb`]): per-motor limits, junction deviation,
//!   look-ahead over each polyline, whole-step/whole-millisecond `SM` slices — the time is the sum
//!   of the emitted durations and pen delays;
//! - a constant-speed plan: every segment at the pen state's speed, no acceleration (what a
//!   host without planning would ask, and cannot get);
//! - saxi's planning rule (github.com/nornagon/saxi, `src/planning.ts`, `constantAccelerationPlan`
//!   and `plan`), **re-implemented here from reading it**: one acceleration and top speed per pen
//!   state along the path (no per-motor limits), its junction speed rule, its single forward pass
//!   with backtracking (including its branch that accelerates without a top-speed check), pen
//!   drop and lift durations, a travel home at the end. Run with the profile's limits (same
//!   numbers as penplot's planner) and with saxi's own AxiDraw defaults.
//!
//! `cargo run --release --example ebb_planners [FILE --device D]...` (default: the demo on
//! axidraw-v3 and multi_skull.svg on axidraw-se-a3).

use penplot::geom::Point;
use penplot::job::{self, Options};
use penplot::motion::ebb::{EbbLimits, EbbPlan};
use penplot::profile::{PlotterMap, Profile};

/// saxi's `AccelerationProfile`.
#[derive(Clone, Copy)]
struct Saxi {
    accel: f64,
    vmax: f64,
    corner: f64,
}

/// saxi's `cornerVelocity`.
fn corner_velocity(d1: Point, d2: Point, vmax: f64, accel: f64, corner: f64) -> f64 {
    let cosine = -d1.dot(d2);
    if (cosine - 1.0).abs() < 1e-9 {
        return 0.0;
    }
    let sine = ((1.0 - cosine) / 2.0).sqrt();
    if (sine - 1.0).abs() < 1e-9 {
        return vmax;
    }
    ((accel * corner * sine) / (1.0 - sine)).sqrt().min(vmax)
}

/// saxi's `constantAccelerationPlan`: the seconds of one path.
fn saxi_path(points: &[Point], p: Saxi) -> f64 {
    let mut pts: Vec<Point> = Vec::new();
    for q in points {
        if pts.last().is_none_or(|l: &Point| (*l - *q).length() > 1e-9) {
            pts.push(*q);
        }
    }
    if pts.len() < 2 {
        return 0.0;
    }
    let n = pts.len() - 1;
    let len: Vec<f64> = (0..n).map(|i| (pts[i + 1] - pts[i]).length()).collect();
    let dir: Vec<Point> = (0..n).map(|i| (pts[i + 1] - pts[i]) / len[i]).collect();
    // max entry velocity of each segment, plus a zero-length one at the end.
    let mut max_entry = vec![0.0; n + 1];
    for i in 1..n {
        max_entry[i] = corner_velocity(dir[i - 1], dir[i], p.vmax, p.accel, p.corner);
    }
    let mut entry = vec![0.0; n + 1];
    let mut time = vec![0.0; n];
    let a = p.accel;
    let mut i: isize = 0;
    while (i as usize) < n {
        let k = i as usize;
        let (d, vi, vexit) = (len[k], entry[k], max_entry[k + 1]);
        let s1 = (2.0 * a * d + vexit * vexit - vi * vi) / (4.0 * a);
        let s2 = d - s1;
        let vpeak = (vi * vi + 2.0 * a * s1).max(0.0).sqrt();
        if s1 < -1e-9 {
            max_entry[k] = (vexit * vexit + 2.0 * a * d).sqrt();
            i -= 1;
            continue;
        } else if s2 <= 0.0 {
            let vf = (vi * vi + 2.0 * a * d).sqrt();
            time[k] = (vf - vi) / a;
            entry[k + 1] = vf;
        } else if vpeak > p.vmax {
            let t1 = (p.vmax - vi) / a;
            let s1 = (p.vmax + vi) / 2.0 * t1;
            let t3 = (p.vmax - vexit) / a;
            let s3 = (vexit + p.vmax) / 2.0 * t3;
            time[k] = t1 + (d - s1 - s3) / p.vmax + t3;
            entry[k + 1] = vexit;
        } else {
            time[k] = (vpeak - vi) / a + (vpeak - vexit) / a;
            entry[k + 1] = vexit;
        }
        i += 1;
    }
    time.iter().sum()
}

/// saxi's `plan`: travel, drop, path, lift per path; then home. (Between layers, as penplot
/// parks for a pen change, the travel goes by home.)
fn saxi_plan(strokes: &[(u32, Vec<Point>)], down: Saxi, up: Saxi, drop_s: f64, lift_s: f64) -> f64 {
    let mut at = Point::ZERO;
    let mut t = 0.0;
    let mut pen = strokes.first().map(|s| s.0);
    for (p, s) in strokes {
        if Some(*p) != pen {
            t += saxi_path(&[at, Point::ZERO], up);
            at = Point::ZERO;
            pen = Some(*p);
        }
        t += saxi_path(&[at, s[0]], up) + drop_s + saxi_path(s, down) + lift_s;
        at = s[s.len() - 1];
    }
    t + saxi_path(&[at, Point::ZERO], up) + drop_s
}

fn main() -> Result<(), penplot::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let jobs: Vec<(String, String)> = if args.is_empty() {
        vec![
            ("examples/demo.toml".into(), "axidraw-v3".into()),
            ("../shared/corpus/svg/vpype/benchmark/multi_skull.svg".into(), "axidraw-se-a3".into()),
        ]
    } else {
        args.chunks(3).map(|c| (c[0].clone(), c.get(2).cloned().unwrap_or("axidraw-v3".into()))).collect()
    };
    println!("| drawing | device | strokes | penplot planner | constant speed | saxi's rule, same limits | saxi's rule, saxi's defaults |");
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: |");
    for (path, device) in jobs {
        if !std::path::Path::new(&path).exists() {
            eprintln!("skipped {path}: not found");
            continue;
        }
        let opts = Options { device: Some(device.clone()), optimize: true, ..Options::default() };
        let (drawing, _) = job::load(&path, &opts)?;
        let profile = Profile::find(&device)?;
        let ours = job::to_ebb_for(&drawing, &profile, &opts)?;
        let l = EbbLimits::of(&profile).expect("an EBB profile");
        let paper = profile.paper(None)?;
        let map = PlotterMap::new(&profile, paper, drawing.page);
        // The same whole-step points the EBB writer plans, in mm.
        let mut strokes: Vec<(u32, Vec<Point>)> = Vec::new();
        for (pen, s) in drawing.layers.iter().flat_map(|l| l.paths.iter().map(move |s| (l.pen, s))) {
            let mut pts: Vec<Point> = Vec::new();
            for q in &s.points {
                let d = map.to_device(*q);
                let r = Point::new(d.x.round(), d.y.round()) / l.steps_per_mm;
                if pts.last() != Some(&r) {
                    pts.push(r);
                }
            }
            if pts.len() > 1 {
                strokes.push((pen, pts));
            }
        }
        // Constant speed: length over speed, the same pen delays.
        let (up_s, down_s) = (l.pen_up_ms as f64 / 1000.0, l.pen_down_ms as f64 / 1000.0);
        let mut at = Point::ZERO;
        let mut constant = up_s;
        let mut pen = strokes.first().map(|s| s.0);
        for (p, s) in &strokes {
            if Some(*p) != pen {
                constant += at.length() / l.up.speed_mm_s;
                at = Point::ZERO;
                pen = Some(*p);
            }
            constant += (s[0] - at).length() / l.up.speed_mm_s + down_s + up_s;
            constant += s.windows(2).map(|w| (w[1] - w[0]).length()).sum::<f64>() / l.down.speed_mm_s;
            at = s[s.len() - 1];
        }
        constant += at.length() / l.up.speed_mm_s;
        let same = saxi_plan(
            &strokes,
            Saxi { accel: l.down.accel_mm_s2, vmax: l.down.speed_mm_s, corner: l.junction_deviation_mm },
            Saxi { accel: l.up.accel_mm_s2, vmax: l.up.speed_mm_s, corner: 0.0 },
            down_s,
            up_s,
        ) + up_s;
        // saxi's AxiDraw defaults (planning.ts): pen down 200 mm/s², 50 mm/s, cornering 0.127 mm;
        // pen up 400 mm/s², 200 mm/s; pen drop and lift 0.12 s.
        let defaults = saxi_plan(
            &strokes,
            Saxi { accel: 200.0, vmax: 50.0, corner: 0.127 },
            Saxi { accel: 400.0, vmax: 200.0, corner: 0.0 },
            0.12,
            0.12,
        );
        // A check that the plan is what penplot's planner gives directly.
        let mut p = EbbPlan::new(l);
        let mut pen = strokes.first().map(|s| s.0);
        for (q, s) in &strokes {
            if Some(*q) != pen {
                p.travel_to([0, 0]);
                pen = Some(*q);
            }
            let steps: Vec<[i64; 2]> = s
                .iter()
                .map(|q| [(q.x * l.steps_per_mm).round() as i64, (q.y * l.steps_per_mm).round() as i64])
                .collect();
            p.stroke(&steps);
        }
        p.travel_to([0, 0]);
        assert_eq!(p.seconds(), ours.seconds);
        let name =
            std::path::Path::new(&path).file_name().and_then(|n| n.to_str()).unwrap_or("?").to_string();
        println!(
            "| {name} | {device} | {} | {:.1} s | {:.1} s | {:.1} s | {:.1} s |",
            strokes.len(),
            ours.seconds,
            constant,
            same,
            defaults
        );
    }
    Ok(())
}
