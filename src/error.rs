//! One error type for the library and the command line, with the exit code it maps to.
//!
//! Exit codes (documented in the README and in `meshsal --help`):
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | other failure (e.g. an output file cannot be written) |
//! | 2 | usage error (bad flags or arguments) |
//! | 3 | unreadable or invalid input |
//! | 4 | numerical failure (e.g. a spectrum that fails its check) |
//! | 5 | resource limit (e.g. `--max-vertices`) |

use std::fmt;
use std::path::Path;

/// What went wrong, at the granularity of the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Anything else: output not writable, interrupted, internal error.
    Other,
    /// Bad command-line usage.
    Usage,
    /// Input that cannot be read or is not a valid mesh / scalar file.
    Input,
    /// A numerical stage failed its own check.
    Numerical,
    /// A resource guard refused the work.
    Resource,
}

impl ErrorKind {
    /// The process exit code for this kind.
    pub fn exit_code(self) -> i32 {
        match self {
            ErrorKind::Other => 1,
            ErrorKind::Usage => 2,
            ErrorKind::Input => 3,
            ErrorKind::Numerical => 4,
            ErrorKind::Resource => 5,
        }
    }
}

/// A one-line, user-facing error.
#[derive(Clone, Debug)]
pub struct Error {
    pub kind: ErrorKind,
    pub message: String,
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Error {
            kind,
            message: message.into(),
        }
    }
    /// Invalid input, naming the file: `"<path>: <problem>"`.
    pub fn input(path: &Path, problem: impl fmt::Display) -> Self {
        Error::new(ErrorKind::Input, format!("{}: {}", path.display(), problem))
    }
    /// Invalid input without a file (e.g. an in-memory mesh).
    pub fn invalid(problem: impl Into<String>) -> Self {
        Error::new(ErrorKind::Input, problem)
    }
    pub fn usage(problem: impl Into<String>) -> Self {
        Error::new(ErrorKind::Usage, problem)
    }
    pub fn numerical(problem: impl Into<String>) -> Self {
        Error::new(ErrorKind::Numerical, problem)
    }
    pub fn resource(problem: impl Into<String>) -> Self {
        Error::new(ErrorKind::Resource, problem)
    }
    pub fn other(problem: impl Into<String>) -> Self {
        Error::new(ErrorKind::Other, problem)
    }
    /// An I/O failure on `path` while writing or creating output.
    pub fn output(path: &Path, err: impl fmt::Display) -> Self {
        Error::new(
            ErrorKind::Other,
            format!("{}: cannot write: {}", path.display(), err),
        )
    }
    pub fn exit_code(&self) -> i32 {
        self.kind.exit_code()
    }
    /// The same error with `name` (the input file) first, `"<name>: <problem>"`, for a library
    /// error about the data read from that file (kinds Input, Numerical, Resource); other kinds
    /// and messages that already start with `name` are returned unchanged.
    pub fn naming(self, name: &str) -> Self {
        let about_data = matches!(
            self.kind,
            ErrorKind::Input | ErrorKind::Numerical | ErrorKind::Resource
        );
        if !about_data || self.message.starts_with(name) {
            return self;
        }
        Error::new(self.kind, format!("{name}: {}", self.message))
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Always one line.
        f.write_str(&self.message.replace('\n', " "))
    }
}

impl std::error::Error for Error {}
