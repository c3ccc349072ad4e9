//! The errors of reading a ROS map: what is wrong, in which file, and under which YAML key.
//! Their messages start with the file they are about (the map's YAML, and the image it names
//! where the image is at fault), so a user can go straight to it.

use std::path::PathBuf;

/// What is wrong with an occupancy image's bytes, without the file name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ImageError(pub String);

impl From<&str> for ImageError {
    fn from(message: &str) -> Self {
        Self(message.to_string())
    }
}

/// What is wrong with a map's YAML text, without the file name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MetaError {
    /// The text is not YAML of a map file (a syntax error, a missing or mistyped key).
    #[error("bad map YAML: {0}")]
    Yaml(String),
    /// A key holds a value map_server would refuse or shopfloor does not support.
    #[error("key `{key}`: {message}")]
    Key {
        /// The YAML key at fault.
        key: &'static str,
        /// What is wrong with its value, and what is allowed.
        message: String,
    },
}

/// Why a ROS map could not be loaded ([`super::load_map`]).
#[derive(Debug, thiserror::Error)]
pub enum RosMapError {
    /// The YAML file cannot be read.
    #[error("{}: cannot read the map file: {source}", path.display())]
    Read {
        /// The map's YAML file.
        path: PathBuf,
        /// The reading's error.
        source: std::io::Error,
    },
    /// The YAML file is not UTF-8 text.
    #[error("{}: the map file is not UTF-8: {source}", path.display())]
    NotUtf8 {
        /// The map's YAML file.
        path: PathBuf,
        /// Where the text stops being UTF-8.
        source: std::str::Utf8Error,
    },
    /// The YAML text is wrong.
    #[error("{}: {error}", path.display())]
    Meta {
        /// The map's YAML file.
        path: PathBuf,
        /// What is wrong, and under which key.
        #[source]
        error: MetaError,
    },
    /// The image the YAML names cannot be read.
    #[error("{}: key `image`: cannot read {}: {source}", yaml.display(), image.display())]
    ReadImage {
        /// The map's YAML file.
        yaml: PathBuf,
        /// The image it names.
        image: PathBuf,
        /// The reading's error.
        source: std::io::Error,
    },
    /// The image the YAML names is not an occupancy image shopfloor can decode.
    #[error("{}: key `image`: {}: {error}", yaml.display(), image.display())]
    Image {
        /// The map's YAML file.
        yaml: PathBuf,
        /// The image it names.
        image: PathBuf,
        /// What is wrong with its bytes.
        #[source]
        error: ImageError,
    },
}
