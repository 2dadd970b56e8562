//! Errors raised while reading or preparing human motion.

use std::path::PathBuf;

/// What went wrong with a motion file, a data folder or a protocol request.
///
/// Every variant names the file and, where there is one, the line and column.
#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The gzip stream is empty, truncated or corrupt.
    #[error("{}: broken gzip stream ({detail}); the file may be truncated, re-copy it", path.display())]
    Gzip {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        detail: String,
    },
    /// The text is not UTF-8.
    #[error("{}:{line}: not UTF-8 text", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
    },
    /// A line has the wrong number of values.
    #[error("{}:{line}: expected {expected} comma-separated values, found {found}", path.display())]
    ColumnCount {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Values expected per line.
        expected: usize,
        /// Values found.
        found: usize,
    },
    /// A value is not a number, or not finite.
    #[error("{}:{line}: column {column}: {problem} '{text}'", path.display())]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (value index in the line).
        column: usize,
        /// The offending text.
        text: String,
        /// "not a number" or "not finite".
        problem: &'static str,
    },
    /// The file has no frames.
    #[error("{}: no frames (empty file)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The data folder does not exist or is not a folder.
    #[error("{}: data folder not found (the data folder, or SAFEHRI_DATA, must hold S1, S5, ... S11)", path.display())]
    MissingFolder {
        /// The folder.
        path: PathBuf,
    },
    /// A sequence file is absent.
    #[error("{}: sequence file not found (looked for .txt.gz and .txt)", path.display())]
    MissingSequence {
        /// The path looked for, without extension.
        path: PathBuf,
    },
    /// A request that the data cannot satisfy (unknown action, windows that do not fit).
    #[error("{0}")]
    Request(String),
}
