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
    options.from_str(text).map_err(|e| {
        let mut err = RonParseError::new(origin, &e);
        err.message = with_field(text, err.line, err.col, &err.message);
        err
    })
}

/// A type error (`Expected option`, `Expected float`, ...) names no field: add the field whose
/// value it is (the last `name:` before the place), and for an option how to write one.
fn with_field(text: &str, line: usize, col: usize, message: &str) -> String {
    if !message.starts_with("Expected ") {
        return message.to_string();
    }
    let offset: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum::<usize>()
        + text.lines().nth(line.saturating_sub(1)).map_or(0, |l| {
            l.chars()
                .take(col.saturating_sub(1))
                .map(char::len_utf8)
                .sum()
        });
    let before = &text[..offset.min(text.len())];
    let field = before.rfind(':').and_then(|colon| {
        let name: String = before[..colon]
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        (!name.is_empty() && !name.starts_with(|c: char| c.is_ascii_digit())).then_some(name)
    });
    let hint = if message == "Expected option" {
        " (an optional field is written `Some(...)`, or left out)"
    } else {
        ""
    };
    match field {
        Some(f) => format!("{message} for field `{f}`{hint}"),
        None => format!("{message}{hint}"),
    }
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
    fn a_type_error_names_its_field_and_an_option_says_how_to_write_one() {
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct S {
            a: u32,
            speed: Option<(f64, f64)>,
        }
        let e = parse_ron::<S>(
            &ron::Options::default(),
            "(a: 1,\n speed: (0.3, 0.4))",
            "f.ron",
        )
        .unwrap_err();
        assert_eq!(
            e.message,
            "Expected option for field `speed` (an optional field is written `Some(...)`, or left out)",
            "{e}"
        );
        let e = parse_ron::<S>(&ron::Options::default(), "(a: \"x\", speed: None)", "f.ron")
            .unwrap_err();
        assert!(e.message.contains("for field `a`"), "{e}");
    }

    #[test]
    fn errors_point_at_line_and_column() {
        let e =
            parse_ron::<(u32, u32)>(&ron::Options::default(), "(1,\n  x)", "f.ron").unwrap_err();
        assert_eq!((e.line, e.col), (2, 3), "{e}");
        assert!(e.to_string().starts_with("f.ron:2:3: "), "{e}");
    }
}
