//! Printrun's `printcore` (printrun 2.2.0 from PyPI, the host library behind Pronterface and
//! pronsole, which nobody here wrote) drives `penplot simulate --device marlin`: it comes online
//! as it does with a printer (`M105` until an `ok`), asks the reports a host asks (`M115`,
//! `M105`, `M119`, `M114`, `M503`, `M31`, `M280`), sends an unknown command, then prints the
//! demo's G-code with its own line numbers and checksums (`M110 N-1` first). Every stroke must
//! be on the simulator's sheet, as the G-code draws it.

// Pseudo-terminals stand for the serial link: Unix only.
#![cfg(unix)]

mod common;

use common::{demo_gcode, expected_sheet, polylines, root};
use std::process::{Command, Stdio};

/// The Python with printrun: `$MARLIN_PYTHON`, else the venv `.ci/run` makes in
/// `target/marlin-venv`.
fn python() -> String {
    if let Ok(p) = std::env::var("MARLIN_PYTHON") {
        return p;
    }
    let venv = root().join("target/marlin-venv/bin/python");
    assert!(
        venv.exists(),
        "no Python with printrun: make one (python3 -m venv target/marlin-venv && target/marlin-venv/bin/pip install --no-deps printrun==2.2.0 pyserial) or set MARLIN_PYTHON"
    );
    venv.to_string_lossy().into_owned()
}

/// The host program: printcore's own calls, as Pronterface makes them. It prints each command
/// it asked and the lines that came back up to the `ok`, then `== printed` once the job is
/// done.
const HOST: &str = r#"
import sys, time
from printrun.printcore import printcore
from printrun import gcoder
port, path = sys.argv[1], sys.argv[2]
got = []
p = printcore()
p.recvcb = lambda line: got.append(line.rstrip())
p.connect(port, 250000)
t0 = time.time()
while not p.online:
    if time.time() - t0 > 30: sys.exit("never online")
    time.sleep(0.02)
def ask(cmd):
    n = len(got)
    p.send_now(cmd)
    t = time.time()
    while not any(l.startswith("ok") for l in got[n:]):
        if time.time() - t > 30: sys.exit("no answer to %s: %r" % (cmd, got[n:]))
        time.sleep(0.01)
    print("== " + cmd)
    print("\n".join(got[n:]))
for c in ["M115", "M105", "M119", "M114", "M503", "M31", "M280 P0", "M9999"]:
    ask(c)
p.startprint(gcoder.LightGCode([l.rstrip("\n") for l in open(path)]))
t = time.time()
while p.printing:
    if time.time() - t > 300: sys.exit("the print did not end")
    time.sleep(0.02)
ask("M400")
print("== printed")
print("== errors: %r" % [l for l in got if l.startswith("Error")])
p.disconnect()
"#;

/// The lines printed after `== cmd` up to the next `==`.
fn answer<'a>(printed: &'a str, cmd: &str) -> Vec<&'a str> {
    let head = format!("== {cmd}\n");
    let Some(at) = printed.find(&head) else { panic!("no answer to {cmd} in:\n{printed}") };
    printed[at + head.len()..].lines().take_while(|l| !l.starts_with("== ")).collect()
}

#[test]
#[ignore = "needs python3 with printrun 2.2.0 and pyserial from PyPI; .ci/run runs it"]
fn printcore_queries_and_prints_the_demo_on_the_simulated_marlin() {
    let dir = tempfile::tempdir().unwrap();
    let (gcode, text) = demo_gcode(dir.path(), "marlin");
    let host = dir.path().join("host.py");
    std::fs::write(&host, HOST).unwrap();
    let link = dir.path().join("marlin.tty");
    let sheet = dir.path().join("sheet.svg");
    let mut sim = Command::new(env!("CARGO_BIN_EXE_penplot"))
        .args(["simulate", "--device", "marlin", "--pty"])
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
    let o = Command::new(python()).arg(&host).arg(&link).arg(&gcode).output().unwrap();
    let printed = String::from_utf8_lossy(&o.stdout).into_owned();
    if !o.status.success() {
        let _ = sim.kill();
        let _ = sim.wait();
        panic!("printcore: {printed}\n{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    assert!(sim.wait().unwrap().success(), "{rest}");

    // The reports, in Marlin 2's formats.
    let m115 = answer(&printed, "M115");
    assert!(
        m115[0].starts_with("FIRMWARE_NAME:Marlin 2.") && m115[0].contains("EXTRUDER_COUNT:0"),
        "{m115:?}"
    );
    assert!(m115.contains(&"Cap:EMERGENCY_PARSER:1") && m115.contains(&"Cap:ARCS:1"), "{m115:?}");
    assert_eq!(m115.last(), Some(&"ok"));
    assert_eq!(answer(&printed, "M105"), ["ok T:0"]);
    assert_eq!(
        answer(&printed, "M119"),
        ["Reporting endstop status", "x_min: open", "y_min: open", "z_min: open", "ok"]
    );
    assert_eq!(answer(&printed, "M114"), ["X:0.00 Y:0.00 Z:0.00 E:0.00 Count X:0 Y:0 Z:0", "ok"]);
    let m503 = answer(&printed, "M503");
    // The marlin profile's 0.0125 mm step, 120 mm/s and 1500 mm/s².
    for want in [
        "echo:  M92 X80.00 Y80.00 Z400.00",
        "echo:  M203 X120.00 Y120.00 Z5.00",
        "echo:  M201 X1500.00 Y1500.00 Z100.00",
    ] {
        assert!(m503.contains(&want), "{want} not in {m503:?}");
    }
    assert_eq!(answer(&printed, "M31"), ["echo:Print time: 0s", "ok"]);
    assert_eq!(answer(&printed, "M280 P0"), ["echo: Servo 0: 90", "ok"]);
    assert_eq!(answer(&printed, "M9999"), ["echo:Unknown command: \"M9999\"", "ok"]);
    assert!(printed.contains("== printed\n") && printed.contains("== errors: []"), "{printed}");

    // Every stroke drawn where the G-code puts it.
    let want = polylines(&expected_sheet(&text, "marlin"));
    assert_eq!(want.len(), 15, "the demo's strokes");
    assert_eq!(polylines(&std::fs::read_to_string(&sheet).unwrap()), want, "{rest}");
}
