//! Typed errors for everything a user hands us: files, parameters, clouds.
//!
//! Every file error carries the path and a [`FormatProblem`] that says what was wrong and where,
//! so the CLI and the app can show one clear line without further context.

use std::fmt;
use std::path::{Path, PathBuf};

/// Any error the core reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused to read or write a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// A file was read but its content is not valid.
    #[error("{}: {problem}", path.display())]
    Format {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong with it.
        problem: FormatProblem,
    },
    /// A parameter is out of its allowed range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The cloud cannot be processed as asked.
    #[error("{cloud}: {message}")]
    Cloud {
        /// Name of the cloud (its file, or "demo scene").
        cloud: String,
        /// Why processing is impossible.
        message: String,
    },
    /// A robot model (URDF) or a grasp recording is malformed or inconsistent.
    #[error("{source_name}: {message}")]
    Model {
        /// The file concerned (or a description of where the text came from).
        source_name: String,
        /// What is wrong, with the element, row or column where it applies.
        message: String,
    },
    /// A robot description, joint value or actuator value the hand model cannot take.
    #[error("{source_name}: {problem}")]
    Hand {
        /// The file concerned (or the model's name).
        source_name: String,
        /// What is wrong, naming the joint, link or actuator.
        problem: crate::hand::HandError,
    },
    /// A dataset's manifest, annotations or batch output is wrong or cannot be written.
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    /// The operation was cancelled by its caller.
    #[error("cancelled")]
    Cancelled,
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// A format error on `path`.
    pub fn format(path: &Path, problem: FormatProblem) -> Self {
        Error::Format {
            path: path.to_path_buf(),
            problem,
        }
    }
}

/// What is wrong with a file's content.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormatProblem {
    /// Neither the extension nor the first bytes identify a supported format.
    #[error("unrecognised file type (expected .pcd or .ply)")]
    UnknownFormat,
    /// The file is empty.
    #[error("empty file")]
    Empty,
    /// A header line is malformed or inconsistent.
    #[error("header line {line}: {message}")]
    Header {
        /// 1-based line number in the file.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The header is incomplete or its fields disagree with each other.
    #[error("header: {0}")]
    HeaderInconsistent(String),
    /// The data section holds fewer items than the header declares.
    #[error("truncated: header says {declared} {unit}, data holds {found}")]
    Truncated {
        /// What the header declares.
        declared: u64,
        /// What the data actually holds.
        found: u64,
        /// What is counted ("points", "bytes", "vertices").
        unit: &'static str,
    },
    /// A data value could not be parsed.
    #[error("{}{message}", location_prefix(*line))]
    Data {
        /// 1-based line number for text formats.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// Compressed data is corrupt.
    #[error("compressed data: {0}")]
    Compression(String),
    /// A feature of the format that we do not support.
    #[error("unsupported: {0}")]
    Unsupported(String),
}

fn location_prefix(line: Option<usize>) -> String {
    match line {
        Some(l) => format!("line {l}: "),
        None => String::new(),
    }
}

/// A parameter outside its allowed range. Values are reported, never clamped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// The KD-tree leaf size is not one of the compiled-in bucket sizes.
    #[error("leaf size {value} is not supported; allowed: {}", fmt_list(allowed))]
    LeafSize {
        /// The value given.
        value: usize,
        /// The allowed values.
        allowed: &'static [usize],
    },
    /// A value that must be a finite number in a range is not.
    #[error("{name} must be {range}, got {value}")]
    OutOfRange {
        /// Parameter name with unit, e.g. `radius_m`.
        name: &'static str,
        /// The allowed range in words.
        range: &'static str,
        /// The value given.
        value: f64,
    },
    /// A radius far larger than the cloud it is for (see
    /// [`crate::texture::FeatureParams::validate_for`]).
    #[error(
        "radius_m {radius_m} is more than {} times the whole cloud (its bounding box's diagonal is {diagonal_m:.4}): are the units right?",
        crate::texture::MAX_RADIUS_OVER_CLOUD
    )]
    RadiusBeyondCloud {
        /// The radius given.
        radius_m: f64,
        /// The cloud's bounding-box diagonal.
        diagonal_m: f64,
    },
    /// Anything else about parameters.
    #[error("{0}")]
    Invalid(String),
}

fn fmt_list(values: &[usize]) -> String {
    let parts: Vec<String> = values.iter().map(ToString::to_string).collect();
    parts.join(", ")
}

/// Display helper: `path` or "demo scene" for in-memory clouds.
pub(crate) struct DisplayName<'a>(pub Option<&'a Path>);

impl fmt::Display for DisplayName<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(p) => write!(f, "{}", p.display()),
            None => f.write_str("in-memory cloud"),
        }
    }
}
