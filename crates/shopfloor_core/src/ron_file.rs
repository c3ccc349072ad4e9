//! RON files read with errors that point at the place: the one parse-error type of every RON
//! file shopfloor reads (scenarios, training configs, learning and evaluation experiments).

use serde::de::DeserializeOwned;

/// A RON syntax or schema error (typo, wrong type, missing field), located in its file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{origin}:{line}:{col}: {message}")]
pub struct RonParseError {
    /// File path or name.
    pub origin: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub col: usize,
    /// The parser's message, naming the field where it can.
    pub message: String,
}

impl RonParseError {
    /// The error of `ron` located in `origin`.
    pub fn new(origin: &str, e: &ron::error::SpannedError) -> Self {
        Self {
            origin: origin.to_string(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        }
    }
}

/// `bytes` read from a file as text; bytes that are not UTF-8 are an error at the line and column
/// of the first of them (rather than an I/O error that names no place).
pub fn utf8_text(bytes: Vec<u8>, origin: &str) -> Result<String, RonParseError> {
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let line_text = std::str::from_utf8(&good[start..]).unwrap_or("");
        RonParseError {
            origin: origin.to_string(),
            line: good.iter().filter(|&&b| b == b'\n').count() + 1,
            col: line_text.chars().count() + 1,
            message: "not UTF-8 text: the file is corrupt or in another encoding".into(),
        }
    })
}

/// Parses RON `text` with `options`; `origin` names it in errors.
pub fn parse_ron<T: DeserializeOwned>(
    options: &ron::Options,
    text: &str,
    origin: &str,
) -> Result<T, RonParseError> {
    options
        .from_str(text)
        .map_err(|e| RonParseError::new(origin, &e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_that_are_not_utf8_are_located() {
        let e = utf8_text(b"(a: 1,\n  b: \"\xff\")".to_vec(), "f.ron").unwrap_err();
        assert_eq!((e.line, e.col), (2, 7), "{e}");
        assert_eq!(utf8_text(b"(\n)".to_vec(), "f.ron").unwrap(), "(\n)");
    }

    #[test]
    fn errors_point_at_line_and_column() {
        let e =
            parse_ron::<(u32, u32)>(&ron::Options::default(), "(1,\n  x)", "f.ron").unwrap_err();
        assert_eq!((e.line, e.col), (2, 3), "{e}");
        assert!(e.to_string().starts_with("f.ron:2:3: "), "{e}");
    }
}
