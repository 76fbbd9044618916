//! What a dataset refuses: a manifest that breaks its rules, annotations made for another cloud,
//! a batch that cannot read or write. Each variant names the file, object or view concerned.

use std::path::PathBuf;

use crate::error::{Error, ParamError};

/// A dataset's manifest, annotations or batch run failed.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The manifest breaks a rule.
    #[error("{}: {problem}", path.display())]
    Manifest {
        /// The manifest file (or the folder being scanned).
        path: PathBuf,
        /// The rule broken.
        problem: ManifestProblem,
    },
    /// A view's annotations do not fit its cloud.
    #[error("{}: {}{problem}", path.display(), view_prefix(.view.as_deref()))]
    Annotations {
        /// The annotations file.
        path: PathBuf,
        /// The view concerned, when the problem is one view's.
        view: Option<String>,
        /// What does not fit.
        problem: AnnotationProblem,
    },
    /// An object lists no cloud.
    #[error("object '{object}' has no cloud")]
    NoCloud {
        /// The object's id.
        object: String,
    },
    /// A cloud file holds no point.
    #[error("{}: the cloud has no points", path.display())]
    EmptyCloud {
        /// The cloud file.
        path: PathBuf,
    },
    /// A file of the dataset or of its output could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A result could not be serialised.
    #[error("{}: cannot encode: {message}", path.display())]
    Encode {
        /// The file it was meant for.
        path: PathBuf,
        /// The serialiser's message.
        message: String,
    },
    /// Reading or processing a cloud failed (the error names the file).
    #[error(transparent)]
    Cloud(Box<Error>),
    /// The batch's worker threads could not be started.
    #[error("cannot start the batch's threads: {0}")]
    Threads(String),
}

impl From<Error> for DatasetError {
    fn from(e: Error) -> Self {
        DatasetError::Cloud(Box::new(e))
    }
}

/// A rule of the manifest that an object or view breaks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ManifestProblem {
    /// The TOML does not describe a manifest.
    #[error("{0}")]
    Invalid(String),
    /// The manifest has no `schema_version`.
    #[error("schema_version is missing")]
    SchemaMissing,
    /// The manifest was written by a newer workbench.
    #[error(
        "schema_version {version} is newer than this workbench reads ({supported}); update the workbench"
    )]
    SchemaTooNew {
        /// The version found.
        version: i64,
        /// The newest version this workbench reads.
        supported: u32,
    },
    /// A `schema_version` that is not a positive integer.
    #[error("schema_version must be a positive integer, found {found}")]
    SchemaInvalid {
        /// What was found instead.
        found: String,
    },
    /// A folder with no cloud file to make a manifest of.
    #[error("no .pcd or .ply file found")]
    NoClouds,
    /// A manifest already exists where a new one would be written.
    #[error("a manifest already exists; edit it instead")]
    AlreadyExists,
    /// An object id with characters a folder name cannot safely hold.
    #[error("object id '{id}' must be letters, digits, '-', '_' or '.', not starting with '.'")]
    BadObjectId {
        /// The id.
        id: String,
    },
    /// Two objects share an id.
    #[error("object id '{id}' appears twice")]
    DuplicateObjectId {
        /// The id.
        id: String,
    },
    /// An object's or a view's parameters are out of range.
    #[error("object '{object}': {}preset: {problem}", view_prefix(.view.as_deref()))]
    Preset {
        /// The object's id.
        object: String,
        /// The view, when the preset is the view's own.
        view: Option<String>,
        /// The parameter out of range.
        problem: ParamError,
    },
    /// A finger count other than 1 to 5.
    #[error("object '{object}': finger_count {count} is outside 1..5")]
    FingerCount {
        /// The object's id.
        object: String,
        /// The count given.
        count: u8,
    },
    /// A cloud path that leaves the dataset folder.
    #[error(
        "object '{object}': cloud {number} path '{}' must be relative and inside the dataset folder",
        .path.display()
    )]
    CloudOutside {
        /// The object's id.
        object: String,
        /// The cloud's 1-based position in the object.
        number: usize,
        /// The path given.
        path: PathBuf,
    },
    /// Two clouds of one object share a view name.
    #[error("object '{object}': two clouds share the view name '{view}'")]
    DuplicateView {
        /// The object's id.
        object: String,
        /// The view name.
        view: String,
    },
}

fn view_prefix(view: Option<&str>) -> String {
    view.map(|v| format!("view '{v}': ")).unwrap_or_default()
}

/// Why a view's annotations do not fit its cloud.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnnotationProblem {
    /// The annotations were made on a cloud with another point count.
    #[error("made on a cloud of {made_on} points, this one has {points}")]
    PointCount {
        /// The point count the annotations were made on.
        made_on: usize,
        /// This cloud's point count.
        points: usize,
    },
    /// An annotated point index beyond the cloud.
    #[error("point {point} does not exist ({points} points)")]
    NoSuchPoint {
        /// The index.
        point: u32,
        /// This cloud's point count.
        points: usize,
    },
    /// The annotations file is not valid JSON of annotations.
    #[error("not valid annotations: {0}")]
    Invalid(String),
    /// The file was written by a newer workbench.
    #[error("schema_version {version} is newer than this workbench reads ({supported})")]
    TooNew {
        /// The version found.
        version: u32,
        /// The newest version this workbench reads.
        supported: u32,
    },
    /// The file belongs to another object.
    #[error("the file is for object '{found}', not '{expected}'")]
    WrongObject {
        /// The object the file names.
        found: String,
        /// The object it was read for.
        expected: String,
    },
}
