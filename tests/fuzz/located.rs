//! What "a located message" means, checked on errors: a parse error carries a line and column
//! inside the text it was read from and names the origin; a semantic error names a field path;
//! a CLI message names the file and then a `line:column` or a field.

use shopfloor_core::ron_file::RonParseError;
use shopfloor_core::scenario::{Issue, ScenarioError};

/// A RON error whose line and column lie inside `text` and whose display starts with `origin`.
pub fn ron(e: &RonParseError, text: &str, origin: &str) -> Result<(), String> {
    let lines = text.split('\n').count();
    if e.line < 1 || e.line > lines || e.col < 1 {
        return Err(format!(
            "parse error at {}:{} outside the text ({lines} lines): {e}",
            e.line, e.col
        ));
    }
    if e.message.trim().is_empty() {
        return Err(format!("parse error without a message: {e:?}"));
    }
    if !e
        .to_string()
        .starts_with(&format!("{origin}:{}:{}: ", e.line, e.col))
    {
        return Err(format!("parse error does not start with its location: {e}"));
    }
    Ok(())
}

/// Every issue names a field and says what is wrong.
pub fn issues(list: &[Issue]) -> Result<(), String> {
    if list.is_empty() {
        return Err("invalid, but no issue listed".into());
    }
    for i in list {
        field_path(&i.field).map_err(|m| format!("{m}: {i}"))?;
        if i.message.trim().is_empty() {
            return Err(format!("issue without a message: {i:?}"));
        }
    }
    Ok(())
}

/// A field path as validators write them: `people.count`, `gates[1].posts.0`, `map.yaml`,
/// `arms[0].overrides."people.count"`.
pub fn field_path(field: &str) -> Result<(), String> {
    let ok = !field.is_empty()
        && field
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic())
        && field
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_.[]\"-".contains(c));
    if ok {
        Ok(())
    } else {
        Err(format!("`{field}` is not a field path"))
    }
}

/// A field path that may name a list item by its name too and quote a map key, as
/// experiment errors do: `arms[0] (`plain`).overrides."people.count"` (the key is the user's
/// text, whatever it holds).
pub fn named_field_path(field: &str) -> Result<(), String> {
    let mut plain = field.to_string();
    while let Some(start) = plain.find(" (`") {
        let Some(len) = plain[start..].find("`)") else {
            break;
        };
        plain.replace_range(start..start + len + 2, "");
    }
    if let Some(open) = plain.find(".\"")
        && plain.ends_with('"')
        && plain.len() > open + 2
    {
        plain.replace_range(open.., ".key");
    }
    field_path(&plain).map_err(|_| format!("`{field}` is not a field path"))
}

/// An environment that cannot be built from a validated scenario (a field only a plugin can
/// check, such as an observation field no plugin provides) says which field.
pub fn build_error(message: &str) -> Result<(), String> {
    let rest = message
        .strip_prefix("cannot build the environment: ")
        .unwrap_or(message);
    match rest.split_once(": ") {
        Some((field, _)) if field_path(field).is_ok() => Ok(()),
        _ => Err(format!(
            "a validated scenario does not build, and the error names no field: {message}"
        )),
    }
}

/// A scenario error from text (no file system involved): located parse error or issues.
pub fn scenario(e: &ScenarioError, text: &str, origin: &str) -> Result<(), String> {
    match e {
        ScenarioError::Parse(p) => ron(p, text, origin),
        ScenarioError::Invalid {
            origin: o,
            issues: list,
        } if o == origin => issues(list),
        other => Err(format!("unexpected error kind for scenario text: {other}")),
    }
}

/// A CLI error message about `file`: it names the file, followed by `:line:col:` or by a list
/// of `- field: message` issues or by `: field: message` (experiment files).
pub fn cli_message(stderr: &str, file: &str) -> Result<(), String> {
    let Some(pos) = stderr.find(file) else {
        return Err(format!("the message does not name {file}:\n{stderr}"));
    };
    let rest = &stderr[pos + file.len()..];
    fn digits(s: &str) -> Option<&str> {
        let n = s.chars().take_while(char::is_ascii_digit).count();
        (n > 0).then(|| &s[n..])
    }
    let line_col = rest
        .strip_prefix(':')
        .and_then(digits)
        .and_then(|r| r.strip_prefix(':'))
        .and_then(digits)
        .is_some_and(|r| r.starts_with(':'));
    let issue_list = stderr.lines().any(|l| {
        l.trim_start()
            .strip_prefix("- ")
            .and_then(|r| r.split_once(": "))
            .is_some_and(|(f, _)| field_path(f).is_ok())
    });
    let field = rest
        .strip_prefix(": ")
        .and_then(|r| r.split_once(": "))
        .is_some_and(|(f, _)| named_field_path(f).is_ok());
    if line_col || issue_list || field {
        Ok(())
    } else {
        Err(format!(
            "no line:column or field path after {file}:\n{stderr}"
        ))
    }
}
