//! Hostile input, thrown at the real binary under a memory cap (`RLIMIT_AS` 3 GB, through the
//! shell's `ulimit -v`) and a time limit: every case must end by itself with exit code 0, 1 or 2, a
//! one-line message on standard error where it fails, and no output holding a non-finite number.
//! The inputs are generated here, one class of the hardening issue each (budgets before the work,
//! readers that cannot block, nothing absurd reaching a writer, options and profiles validated).

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// The most one case may take; a hang is killed here and fails the test.
const LIMIT: Duration = Duration::from_secs(60);

struct Outcome {
    code: Option<i32>,
    stderr: String,
}

/// Runs penplot with `args` in `dir` under a 3 GB address-space cap, killing it at [`LIMIT`].
fn run_capped(args: &[&str], dir: &Path) -> Outcome {
    let child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 3000000 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_penplot"))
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
        if waited.recv_timeout(LIMIT).is_err() {
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
        }
    });
    let out = child.wait_with_output().expect("wait for penplot");
    let _ = done.send(());
    let _ = dog.join();
    Outcome { code: out.status.code(), stderr: String::from_utf8_lossy(&out.stderr).into_owned() }
}

fn write(dir: &Path, name: &str, data: &[u8]) {
    std::fs::write(dir.join(name), data).expect("write input");
}

/// Every file the runs left in `dir` whose name ends in one of the output extensions: none may
/// hold a non-finite number (as SVG, HP-GL or G-code would print it).
fn assert_outputs_finite(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if name.ends_with(".tmp") || name.starts_with(".tmp") {
            panic!("a temporary file was left behind: {name}");
        }
        if !name.starts_with("out") {
            continue;
        }
        let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).to_ascii_lowercase();
        for bad in ["nan", "inf"] {
            assert!(!text.contains(bad), "{name} holds `{bad}`");
        }
    }
}

/// One case: the arguments, and the exit codes it may end with.
struct Case {
    what: &'static str,
    args: Vec<String>,
    codes: &'static [i32],
}

fn case(what: &'static str, args: &[&str], codes: &'static [i32]) -> Case {
    Case { what, args: args.iter().map(|s| s.to_string()).collect(), codes }
}

fn scene(body: &str) -> Vec<u8> {
    format!("[page]\nsize = \"a4\"\n\n{body}").into_bytes()
}

#[test]
fn hostile_inputs_end_cleanly_within_limits() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();

    // Generators whose parameters set the work: each refused before the work.
    write(
        d,
        "arc_huge.toml",
        &scene("[[curve]]\ntype = \"arc\"\ncenter = [100, 100]\nradius = 50\nstart = 0\nend = 1e20\n"),
    );
    write(
        d,
        "arc_big.toml",
        &scene("[[curve]]\ntype = \"arc\"\ncenter = [100, 100]\nradius = 50\nstart = 0\nend = 1e9\n"),
    );
    write(d, "lsys_silent.toml", &scene("[[fractal]]\ntype = \"lsystem\"\naxiom = \"X\"\nrules = { X = \"XX+\" }\nangle = 90\ndepth = 64\n"));
    write(d, "mandel_inside.toml", &scene("[[fractal]]\ntype = \"mandelbrot\"\ncenter = [0, 0]\nextent = 0.01\nresolution = 4000\niterations = 100000\nlevels = []\n"));
    write(
        d,
        "bezier_huge_degree.toml",
        &scene(&format!(
            "[[curve]]\ntype = \"bezier\"\npoints = [{}]\n",
            (0..3000).map(|i| format!("[{}, {}]", i % 200, (i * 7) % 150)).collect::<Vec<_>>().join(", ")
        )),
    );
    write(d, "deep.toml", format!("a = {}{}\n", "[".repeat(50_000), "]".repeat(50_000)).as_bytes());
    write(d, "nan.toml", &scene("[[curve]]\ntype = \"circle\"\ncenter = [nan, inf]\nradius = 5\n"));
    write(d, "huge_size.toml", &scene("[[fractal]]\ntype = \"koch\"\ndepth = 3\nsize = 1e300\n"));
    write(d, "pen999.toml", &scene("[[curve]]\ntype = \"circle\"\ncenter = [50, 50]\nradius = 5\npen = 7\n"));
    write(d, "garbage.toml", &[0xff, 0xfe, 0x00, 0x12, 0x80]);

    // SVG: nesting that would exhaust a recursive converter, a decompression bomb, images naming
    // files (a FIFO and a private file), absurd numbers.
    let nested = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100\" height=\"100\">{}<path d=\"M0 0L10 10\" stroke=\"black\"/>{}</svg>",
        "<g>".repeat(15_000),
        "</g>".repeat(15_000)
    );
    write(d, "nested.svg", nested.as_bytes());
    {
        // 400 gzip members of 1 MiB of spaces each: 400 MiB inflated from a few hundred kB.
        let mut member = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        member.write_all(b"<svg xmlns=\"http://www.w3.org/2000/svg\">").unwrap();
        member.write_all(&vec![b' '; 1 << 20]).unwrap();
        let member = member.finish().unwrap();
        let mut bomb = Vec::new();
        for _ in 0..400 {
            bomb.extend_from_slice(&member);
        }
        write(d, "bomb.svgz", &bomb);
    }
    let fifo = d.join("fifo.png");
    let made_fifo = Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    write(d, "image.svg", b"<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" width=\"100\" height=\"100\"><image href=\"fifo.png\" width=\"10\" height=\"10\"/><image xlink:href=\"/etc/shadow\" width=\"10\" height=\"10\"/><path d=\"M0 0L10 10\" stroke=\"black\"/></svg>");
    write(d, "huge.svg", b"<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100\" height=\"100\"><path d=\"M0 0L1e38 1e38C-1e38 0 1e38 5 3 3\" stroke=\"black\"/><circle r=\"1e30\" cx=\"5\" cy=\"5\" stroke=\"black\"/></svg>");
    write(d, "hugepage.svg", b"<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1e30\" height=\"1e30\"><path d=\"M0 0L10 10\" stroke=\"black\"/></svg>");
    write(d, "plain.svg", b"<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100\" height=\"100\"><path d=\"M0 0C10 90 90 10 100 100\" stroke=\"black\"/></svg>");
    write(d, "model_fifo.toml", &scene("[[wireframe]]\nmodel = \"fifo.stl\"\n"));
    if made_fifo {
        let _ = std::fs::rename(&fifo, d.join("fifo.stl"));
        let _ = Command::new("mkfifo").arg(&fifo).status();
    }
    write(d, "model_outside.toml", &scene("[[wireframe]]\nmodel = \"/etc/passwd.obj\"\n"));
    write(d, "svg_outside.toml", &scene("[[svg]]\nfile = \"../outside.svg\"\n"));

    // HP-GL and G-code: arcs that multiply bytes into points, numbers that overflow.
    {
        let mut arcs = b"IN;SP1;PA1000,1000;PD;".to_vec();
        while arcs.len() < 170_000 {
            arcs.extend_from_slice(b"AA0,0,3600000,0.5;");
        }
        write(d, "arcs.hpgl", &arcs);
        let mut ci = b"IN;SP1;PA1000,1000;".to_vec();
        while ci.len() < 1_600_000 {
            ci.extend_from_slice(b"CI500,0.5;");
        }
        write(d, "circles.hpgl", &ci);
    }
    write(d, "big.hpgl", b"IN;SP1;PA0,0;PD1e308,1e308,-1e308,5;PU;PR1e300,1e300;PD1e300,0;");
    write(d, "g20.gcode", b"G20\nG1 X1e307 Y1e307\nG1 X1 Y1\nG1 X2 Y1\nG91\nG1 X1e308\nG1 X1e308\n");
    {
        let mut g = b"G21\nG90\nG0 X0 Y0\nM3\n".to_vec();
        while g.len() < 1_000_000 {
            g.extend_from_slice(b"G2 X0 Y0 I50 J0\n");
        }
        write(d, "garcs.gcode", &g);
    }

    // Profiles with absurd values.
    let profile = String::from_utf8(
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/profiles/hp7475a.toml")).unwrap(),
    )
    .unwrap();
    write(d, "baud0.toml", profile.replace("baud = 9600", "baud = 0").as_bytes());
    write(
        d,
        "i64range.toml",
        profile
            .replacen("x_range = [0, 11040]", "x_range = [-9223372036854775807, 9223372036854775807]", 1)
            .as_bytes(),
    );
    write(d, "nanspeed.toml", profile.replacen("pen_down_mm_s = ", "pen_down_mm_s = nan # ", 1).as_bytes());

    let cases = vec![
        case("arc end 1e20", &["render", "arc_huge.toml", "-o", "out1.svg"], &[1]),
        case("arc end 1e9", &["render", "arc_big.toml", "-o", "out2.svg"], &[1]),
        case("L-system that never draws", &["render", "lsys_silent.toml", "-o", "out3.svg"], &[1]),
        case(
            "Mandelbrot inside the set, no levels",
            &["render", "mandel_inside.toml", "-o", "out4.svg"],
            &[1],
        ),
        case("Bézier of degree 2999", &["render", "bezier_huge_degree.toml", "-o", "out5.svg"], &[0, 1]),
        case("TOML nested 50,000 deep", &["render", "deep.toml", "-o", "out6.svg"], &[1]),
        case("NaN in a scene", &["render", "nan.toml", "-o", "out7.hpgl"], &[1]),
        case("size 1e300", &["render", "huge_size.toml", "-o", "out8.hpgl"], &[1]),
        case("pen the device lacks", &["render", "pen999.toml", "-o", "out9.hpgl"], &[1]),
        case("binary scene", &["render", "garbage.toml", "-o", "out10.svg"], &[1]),
        case("15,000 nested groups", &["convert", "nested.svg", "-o", "out11.hpgl"], &[1]),
        case("svgz bomb", &["convert", "bomb.svgz", "-o", "out12.hpgl"], &[1]),
        case("images naming a FIFO and /etc/shadow", &["convert", "image.svg", "-o", "out13.hpgl"], &[0]),
        case("coordinates of 1e38", &["convert", "huge.svg", "-o", "out14.hpgl"], &[0, 1]),
        case("a page of 1e30 px", &["convert", "hugepage.svg", "-o", "out15.gcode"], &[1]),
        case(
            "SVG tolerance 1e-300",
            &["convert", "plain.svg", "--tolerance", "1e-300", "-o", "out16.hpgl"],
            &[2],
        ),
        case("model that is a FIFO", &["render", "model_fifo.toml", "-o", "out17.svg"], &[1]),
        case("model outside the scene's folder", &["render", "model_outside.toml", "-o", "out18.svg"], &[1]),
        case("svg item outside the scene's folder", &["render", "svg_outside.toml", "-o", "out19.svg"], &[1]),
        case("170 kB of HP-GL arcs", &["preview", "arcs.hpgl", "-o", "out20.svg"], &[1]),
        case("1.6 MB of CI", &["preview", "circles.hpgl", "-o", "out21.png"], &[1]),
        case("HP-GL numbers of 1e308", &["convert", "big.hpgl", "-o", "out22.svg"], &[0, 1]),
        case(
            "HP-GL numbers of 1e308 to a plotter file",
            &["convert", "big.hpgl", "--device", "hp7475a", "-o", "out23.hpgl"],
            &[0, 1],
        ),
        case("G20 overflow", &["convert", "g20.gcode", "-o", "out24.gcode"], &[0, 1]),
        case("G20 overflow, stats", &["stats", "g20.gcode", "--json"], &[0, 1]),
        case("1 MB of G-code arcs", &["stats", "garcs.gcode"], &[0, 1]),
        case("profile with baud 0", &["stats", "plain.svg", "--device", "./baud0.toml"], &[1]),
        case(
            "profile with an i64 range",
            &["convert", "plain.svg", "--device", "./i64range.toml", "-o", "out25.hpgl"],
            &[1],
        ),
        case("profile with a NaN speed", &["stats", "plain.svg", "--device", "./nanspeed.toml"], &[1]),
        case("--margin NaN", &["convert", "plain.svg", "--fit", "--margin", "NaN", "-o", "out26.hpgl"], &[2]),
        case(
            "--hatch-angle NaN",
            &["convert", "plain.svg", "--fill", "hatch", "--hatch-angle", "NaN", "-o", "out27.hpgl"],
            &[2],
        ),
        case(
            "--speed NaN",
            &["plot", "plain.svg", "--device", "hp7475a", "--simulate", "out28.svg", "--speed", "NaN"],
            &[2],
        ),
        case(
            "--baud 0",
            &["plot", "plain.svg", "--device", "hp7475a", "--simulate", "out29.svg", "--baud", "0"],
            &[2],
        ),
        case(
            "--dpi 2400 on a huge page",
            &["preview", "plain.svg", "--dpi", "2400", "-o", "out30.png"],
            &[0],
        ),
        case("--tolerance inf", &["stats", "plain.svg", "--tolerance", "inf"], &[2]),
        case("a directory as input", &["stats", "."], &[1, 2]),
        case("a FIFO as input", &["stats", "fifo.png"], &[1, 2]),
        case(
            "simulate --pty over a file",
            &["simulate", "--device", "hp7475a", "--pty", "plain.svg", "--render", "out31.svg"],
            &[2],
        ),
        case(
            "checkpoint in a missing folder",
            &[
                "plot",
                "plain.svg",
                "--device",
                "hp7475a",
                "--simulate",
                "out32.svg",
                "--checkpoint",
                "no/such/dir/c",
            ],
            &[2],
        ),
    ];
    let mut failures = Vec::new();
    for c in &cases {
        let args: Vec<&str> = c.args.iter().map(String::as_str).collect();
        let o = run_capped(&args, d);
        let lines: Vec<&str> = o.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        let errors = lines.iter().filter(|l| l.starts_with("penplot: error:")).count();
        let ok_code = o.code.is_some_and(|k| c.codes.contains(&k));
        let ok_lines = lines.iter().all(|l| l.starts_with("penplot: ")) && errors <= 1;
        if !ok_code || !ok_lines {
            failures.push(format!(
                "{}: exit {:?} (expected {:?}): {}",
                c.what,
                o.code,
                c.codes,
                o.stderr.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    // The file the simulator was pointed at is still there, whole.
    assert!(std::fs::read(d.join("plain.svg")).unwrap().starts_with(b"<svg"));
    assert_outputs_finite(d);
}

/// An output in a folder that does not exist: one line naming the folder (not a temporary file's
/// name), exit 1, nothing written.
#[test]
fn an_output_in_a_missing_folder_names_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("missing/x.svg");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["text", "x", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(e.contains("missing does not exist") && !e.contains("missing/.tmp"), "{e}");
    assert!(!dir.path().join("missing").exists());
}

/// A negative number given to a numeric flag (`--size -5`, not only `--size=-5`) reaches the
/// flag's own check: one line that names the flag and its range, exit 2 — never "unexpected
/// argument". And where negatives are meaningful (line spacing, angles) they are taken.
#[test]
fn negative_numbers_reach_each_flags_own_check() {
    let dir = tempfile::tempdir().unwrap();
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/demo.toml");
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_penplot"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    for args in [
        &["text", "x", "-o", "a.svg", "--size", "-5"][..],
        &["render", demo, "-o", "a.svg", "--tolerance", "-1"],
        &["render", demo, "-o", "a.png", "--dpi", "-150"],
        &["convert", demo, "-o", "a.svg", "--margin", "-3", "--fit"],
        &["convert", demo, "-o", "a.svg", "--simplify", "-0.1"],
        &["convert", demo, "-o", "a.svg", "--hatch-spacing", "-1"],
    ] {
        let o = run(args);
        let e = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{args:?}: {e}");
        assert!(e.contains("invalid value '-") && !e.contains("unexpected argument"), "{args:?}: {e}");
    }
    let o =
        run(&["text", "a\nb", "-o", "b.svg", "--line-spacing", "-2", "--rotate", "-30", "--slant", "-10"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
