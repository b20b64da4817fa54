//! Typed errors of the library. The binary prints each once, on one line with its causes
//! ([`report`]: `met: <file>: <problem>`), so every variant that concerns a file names it.

use std::path::PathBuf;

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file the user gave us is unreadable or malformed (mesh, labels, bundle, model, config).
    #[error("{}: {msg}", path.display())]
    Input { path: PathBuf, msg: String },

    /// A request that cannot be satisfied, independent of any one file (bad flag combination,
    /// a config that does not fit the data, a model's refusal of its input, ...).
    #[error("{0}")]
    Invalid(String),

    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// Writing a command's report to standard output failed (a closed pipe is not a failure:
    /// see [`Error::is_closed_stdout`]).
    #[error("standard output: {0}")]
    Stdout(#[source] std::io::Error),

    /// A tensor operation failed where no input could be at fault (a bug, or out of memory).
    #[error("tensor error: {0}")]
    Candle(candle_core::Error),
}

impl From<candle_core::Error> for Error {
    /// The model's own refusals (`candle_core::Error::Msg`, e.g. a bundle whose width does not
    /// fit the model) are messages for the user, not tensor failures.
    fn from(e: candle_core::Error) -> Self {
        match e {
            candle_core::Error::Msg(m) => Error::Invalid(m),
            candle_core::Error::WithBacktrace { inner, .. } => Error::from(*inner),
            e => Error::Candle(e),
        }
    }
}

impl Error {
    /// Error about a named file.
    pub fn input(path: impl Into<PathBuf>, msg: impl std::fmt::Display) -> Self {
        Error::Input {
            path: path.into(),
            msg: msg.to_string(),
        }
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    pub fn invalid(msg: impl std::fmt::Display) -> Self {
        Error::Invalid(msg.to_string())
    }

    /// Standard output was closed by its reader (`met eval ... | head`): the reader has what
    /// it wanted, so the command counts as a success.
    pub fn is_closed_stdout(&self) -> bool {
        matches!(self, Error::Stdout(e) if e.kind() == std::io::ErrorKind::BrokenPipe)
    }
}

/// Write a command's report to standard output.
pub fn print(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(Error::Stdout)
}

/// Write one line of a command's report to standard output.
pub fn print_line(text: &str) -> Result<()> {
    print(&format!("{text}\n"))
}

/// An error and its causes on one line, each cause once: a cause whose text the message
/// already holds (as `Io` does) is not repeated.
pub fn report(e: &(dyn std::error::Error + 'static)) -> String {
    let mut line = one_line(e);
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = one_line(c);
        if !line.contains(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
        cause = c.source();
    }
    line
}

/// A message on one line (some parsers put the offending input on lines of its own).
pub fn one_line(msg: impl std::fmt::Display) -> String {
    msg.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_refusals_are_messages_and_causes_print_once() {
        let e = Error::from(candle_core::Error::Msg("features have 5 columns".into()).bt());
        assert_eq!(e.to_string(), "features have 5 columns");
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let e = Error::io("x.obj", io);
        assert_eq!(report(&e), "x.obj: gone");
        let e = Error::Stdout(std::io::Error::from(std::io::ErrorKind::BrokenPipe));
        assert!(e.is_closed_stdout());
    }
}
