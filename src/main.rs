//! The `penplot` command line: parses arguments, calls the library, prints results and one-line
//! errors. Exit codes (docs/commands.md): 1 bad input, 2 usage, 3 device or link failure.
//!
//! The binary is thin: [`cli`] holds the flags (one place, as ripgrep's `flags/`), `cli::commands`
//! one short function per command over the library, `cli::terminal` what goes to the terminal
//! (progress, messages, the browser).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
