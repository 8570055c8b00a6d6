//! The one error type of the library. Each error is one line for the user: what went wrong, where
//! (file:line when there is one) and what to do; its [`ErrorKind`] picks the exit code (docs/commands.md).

use std::fmt;

/// Which side is at fault; decides the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: a file, a scene, a profile, a value (exit code 1).
    Input,
    /// Bad use of the command line (exit code 2).
    Usage,
    /// A device or link failure (exit code 3).
    Device,
    /// The user stopped the work (Ctrl-C; exit code 130, as for SIGINT).
    Interrupted,
}

/// A one-line error for the user.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    /// Which side is at fault.
    pub kind: ErrorKind,
    /// The message, already naming the place.
    pub message: String,
}

/// Result with the library's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Bad input.
    pub fn input(message: impl Into<String>) -> Error {
        Error { kind: ErrorKind::Input, message: message.into() }
    }

    /// Bad input at a file and line.
    pub fn at(file: &str, line: usize, message: impl fmt::Display) -> Error {
        Error::input(format!("{file}:{line}: {message}"))
    }

    /// Bad use of the command line.
    pub fn usage(message: impl Into<String>) -> Error {
        Error { kind: ErrorKind::Usage, message: message.into() }
    }

    /// A device or link failure.
    pub fn device(message: impl Into<String>) -> Error {
        Error { kind: ErrorKind::Device, message: message.into() }
    }

    /// The user stopped the work.
    pub fn interrupted(message: impl Into<String>) -> Error {
        Error { kind: ErrorKind::Interrupted, message: message.into() }
    }

    /// An I/O failure on `path`, as bad input (a missing or unreadable file).
    pub fn io(path: &str, e: &std::io::Error) -> Error {
        let hint = match e.kind() {
            std::io::ErrorKind::NotFound => " (check the path)",
            std::io::ErrorKind::PermissionDenied => " (check the file's permissions)",
            _ => "",
        };
        Error::input(format!("{path}: {e}{hint}"))
    }

    /// Prefixes the message with a context such as a file name.
    pub fn context(mut self, prefix: &str) -> Error {
        self.message = format!("{prefix}: {}", self.message);
        self
    }

    /// The process exit code for this error (docs/commands.md).
    pub fn exit_code(&self) -> i32 {
        match self.kind {
            ErrorKind::Input => 1,
            ErrorKind::Usage => 2,
            ErrorKind::Device => 3,
            ErrorKind::Interrupted => 130,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}
