//! Grbl's own streaming scripts drive `penplot simulate --device grbl-servo`: `stream.py` by
//! character counting (its default) and by send-response (`-s`, its settings mode), and
//! `simple_stream.py`, from the Grbl 1.1h sources in `../shared/firmware/grbl/doc/script` (MIT
//! licensed, Sungeun K. Jeon). They are Python 2 programs: each runs under Python 3 with pyserial
//! after the few edits Python 3 needs ([`python3`]: `print` statements, bytes on the port, its
//! `raw_input`), made to a copy, its protocol untouched. Every stroke of the demo's G-code must be
//! on the simulator's sheet, as the G-code draws it.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

mod common;

use common::{demo_gcode, expected_sheet, polylines, root};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Grbl's scripts folder (`$PENPLOT_GRBL_FIRMWARE/doc/script`, as tests/firmware.rs finds the
/// firmware).
fn scripts() -> PathBuf {
    std::env::var_os("PENPLOT_GRBL_FIRMWARE")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("../shared/firmware/grbl"))
        .join("doc/script")
}

/// The Python with pyserial: `$GRBL_PYTHON`, else the venv `.ci/run` makes in `target/grbl-venv`.
fn python() -> String {
    if let Ok(p) = std::env::var("GRBL_PYTHON") {
        return p;
    }
    let venv = root().join("target/grbl-venv/bin/python");
    assert!(
        venv.exists(),
        "no Python with pyserial: make one (python3 -m venv target/grbl-venv && target/grbl-venv/bin/pip install pyserial) or set GRBL_PYTHON"
    );
    venv.to_string_lossy().into_owned()
}

/// A Python 2 script made runnable by Python 3 and pyserial 3, as little changed as can be:
/// `print x, y` statements become calls, what is written to the port is encoded and what is read
/// decoded, `raw_input` is `input`. `replace` are further exact edits (each must be found).
fn python3(text: &str, replace: &[(&str, &str)]) -> String {
    let mut out = String::new();
    let (mut prints, mut writes, mut reads) = (0, 0, 0);
    for line in text.lines() {
        // A trailing comment stays out of the edits.
        let (code, comment) = split_comment(line);
        let mut l = code.to_string();
        // `print a, b` and `if x: print a,` (a trailing comma: no newline).
        if let Some(at) = l.find("print ").filter(|&at| {
            let before = l[..at].trim();
            before.is_empty() || before.ends_with(':')
        }) {
            let args = l[at + 6..].trim_end().to_string();
            let (args, end) = match args.strip_suffix(',') {
                Some(a) => (a.to_string(), ", end=' '"),
                None => (args, ""),
            };
            l = format!("{}print({args}{end})", &l[..at]);
            prints += 1;
        }
        if let Some(at) = l.find("s.write(") {
            let inner_end = l.rfind(')').unwrap_or(l.len());
            let inner = l[at + 8..inner_end].to_string();
            l = format!("{}s.write(({inner}).encode()){}", &l[..at], &l[inner_end + 1..]);
            writes += 1;
        }
        if l.contains("s.readline()") {
            l = l.replace("s.readline()", "s.readline().decode()");
            reads += 1;
        }
        l = l.replace("raw_input(", "input(");
        out.push_str(&l);
        out.push_str(comment);
        out.push('\n');
    }
    assert!(
        prints > 0 && writes > 0 && reads > 0,
        "not the script expected: {prints} prints, {writes} writes, {reads} reads"
    );
    for (find, with) in replace {
        assert!(out.contains(find), "not the script expected: no {find:?}");
        out = out.replace(find, with);
    }
    out
}

/// A Python line and its trailing `#` comment (a `#` outside quotes), if any.
fn split_comment(line: &str) -> (&str, &str) {
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) => {
                if escaped {
                    escaped = false;
                } else if c == '\\' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
            }
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' => return (&line[..i], &line[i..]),
            None => {}
        }
    }
    (line, "")
}

/// Runs `script` (already made Python 3) with `args` against `penplot simulate --device
/// grbl-servo`; returns what the script printed and the simulator's sheet. `{port}` and
/// `{gcode}` in `args` are the simulator's port and the G-code file.
fn drive(dir: &Path, name: &str, script: &str, args: &[&str], gcode: &Path) -> (String, String, String) {
    let path = dir.join(name);
    std::fs::write(&path, script).unwrap();
    let link = dir.join(format!("{name}.tty"));
    let sheet = dir.join(format!("{name}.svg"));
    let mut sim = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["simulate", "--device", "grbl-servo", "--pty"])
        .arg(&link)
        .arg("--render")
        .arg(&sheet)
        .args(["--idle", "0.3", "--speed", "20"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(sim.stderr.take().unwrap());
    let mut said = String::new();
    std::io::BufRead::read_line(&mut err, &mut said).unwrap();
    assert!(said.contains("listening") && link.exists(), "{said}");
    let args: Vec<String> = args
        .iter()
        .map(|a| a.replace("{port}", link.to_str().unwrap()).replace("{gcode}", gcode.to_str().unwrap()))
        .collect();
    let mut py = Command::new(python())
        .arg(&path)
        .args(&args)
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The scripts end with "Press <Enter> to exit".
    std::io::Write::write_all(&mut py.stdin.take().unwrap(), b"\n").unwrap();
    let o = py.wait_with_output().unwrap();
    let printed = String::from_utf8_lossy(&o.stdout).into_owned();
    if !o.status.success() {
        // The simulator waits for a host that spoke: a script that failed first never did.
        let _ = sim.kill();
        let _ = sim.wait();
        panic!("{name}: {printed}\n{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    assert!(sim.wait().unwrap().success(), "{rest}");
    (printed, std::fs::read_to_string(&sheet).unwrap(), rest)
}

/// Checks a sheet against the G-code's own strokes: all 15 of the demo, each where the G-code
/// puts it.
fn same_strokes(name: &str, sheet: &str, gcode: &str) {
    let want = polylines(&expected_sheet(gcode, "grbl-servo"));
    let got = polylines(sheet);
    assert_eq!(want.len(), 15, "the demo's strokes");
    assert_eq!(got, want, "{name}: the sheet's strokes are not the G-code's");
}

#[test]
#[ignore = "needs python3 with pyserial from PyPI; .ci/run runs them"]
fn grbls_stream_py_streams_the_demo_by_character_counting() {
    let dir = tempfile::tempdir().unwrap();
    let (gcode, text) = demo_gcode(dir.path(), "grbl-servo");
    let script = python3(&std::fs::read_to_string(scripts().join("stream.py")).unwrap(), &[]);
    let (printed, sheet, said) = drive(dir.path(), "stream.py", &script, &["{gcode}", "{port}"], &gcode);
    assert!(printed.contains("G-code streaming finished!"), "{printed}");
    assert!(!printed.contains("error"), "no line refused: {printed}");
    same_strokes("stream.py", &sheet, &text);
    println!("stream.py (character counting): every stroke drawn; {}", said.trim());
}

#[test]
#[ignore = "needs python3 with pyserial from PyPI; .ci/run runs them"]
fn grbls_stream_py_streams_the_demo_by_send_and_response() {
    let dir = tempfile::tempdir().unwrap();
    let (gcode, text) = demo_gcode(dir.path(), "grbl-servo");
    let script = python3(&std::fs::read_to_string(scripts().join("stream.py")).unwrap(), &[]);
    let (printed, sheet, said) =
        drive(dir.path(), "stream.py", &script, &["-s", "{gcode}", "{port}"], &gcode);
    assert!(printed.contains("SETTINGS MODE") && printed.contains("G-code streaming finished!"), "{printed}");
    assert!(!printed.contains("error"), "no line refused: {printed}");
    same_strokes("stream.py -s", &sheet, &text);
    println!("stream.py -s (send-response): every stroke drawn; {}", said.trim());
}

#[test]
#[ignore = "needs python3 with pyserial from PyPI; .ci/run runs them"]
fn grbls_simple_stream_py_streams_the_demo() {
    let dir = tempfile::tempdir().unwrap();
    let (gcode, text) = demo_gcode(dir.path(), "grbl-servo");
    // It names its port and file in its text: take them from the command line instead.
    let script = python3(
        &std::fs::read_to_string(scripts().join("simple_stream.py")).unwrap(),
        &[
            ("import serial\n", "import serial\nimport sys\n"),
            ("'/dev/tty.usbmodem1811'", "sys.argv[2]"),
            ("open('grbl.gcode','r')", "open(sys.argv[1],'r')"),
        ],
    );
    let (printed, sheet, said) =
        drive(dir.path(), "simple_stream.py", &script, &["{gcode}", "{port}"], &gcode);
    assert!(!printed.contains("error"), "no line refused: {printed}");
    assert_eq!(printed.matches(" : ok").count(), text.lines().count(), "every line answered ok: {printed}");
    same_strokes("simple_stream.py", &sheet, &text);
    println!("simple_stream.py: every stroke drawn; {}", said.trim());
}
