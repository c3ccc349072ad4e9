//! Plugin sections of a scenario file: `plugins: {"proximity": (noise_std: 0.05)}` configures
//! the plugin that reads the section `proximity`, so two scenario files can set up the same
//! plugin differently.
//!
//! The scenario is pure data and knows no plugin, so a section is kept as its RON text
//! ([`PluginSection`]) and typed by the plugin that reads it, when the environment is built
//! (`SimBuilder::section`, in [`crate::sections`]): there its schema errors point at the file,
//! line and column inside the section, its semantic errors name the field
//! (`plugins.proximity.noise_std`), and a section no loaded plugin reads is an error.
//!
//! A section's text is written back by `Scenario::to_ron` as it was read, comments included, and
//! hashed by its tokens ([`PluginSection::canonical`]): layout, comments and trailing commas do
//! not change a scenario's content hash, values do.

use std::fmt;

use ron::value::RawValue;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::ron_file::{RonParseError, parse_ron};

/// Where a section's text starts in the scenario file it was read from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SectionAt {
    /// The file path or name.
    pub origin: String,
    /// 1-based line of the section's first character.
    pub line: usize,
    /// 1-based column of the section's first character.
    pub col: usize,
}

/// One plugin's section: its RON text, and where it was read from when it came from a file.
#[derive(Clone)]
pub struct PluginSection {
    ron: Box<RawValue>,
    at: Option<SectionAt>,
}

impl PluginSection {
    /// A section from RON text; an error when the text is not one RON value.
    pub fn from_ron(text: &str) -> Result<Self, RonParseError> {
        RawValue::from_boxed_ron(text.into())
            .map(|ron| Self { ron, at: None })
            .map_err(|e| RonParseError::new("plugin section", &e))
    }

    /// A section holding `value` (what a plugin's settings type serialises to).
    pub fn from_value<T: Serialize>(value: &T) -> Result<Self, ron::Error> {
        RawValue::from_rust(value).map(|ron| Self { ron, at: None })
    }

    /// The section's RON text, as written.
    pub fn text(&self) -> &str {
        self.ron.get_ron()
    }

    /// Where the section starts in its file, when it was read from one.
    pub fn at(&self) -> Option<&SectionAt> {
        self.at.as_ref()
    }

    /// The section read as `T`. A schema error (a typo, a wrong type) is located in the
    /// scenario file when the section came from one (`factory.ron:31:22: plugins.proximity:
    /// unknown field ...`), else in the section's own text.
    pub fn parse<T: DeserializeOwned>(&self, name: &str) -> Result<T, RonParseError> {
        let origin = format!("plugins.{name}");
        parse_ron(&ron::Options::default(), self.text(), &origin).map_err(|mut e| {
            e.message = format!("plugins.{name}: {}", e.message);
            match &self.at {
                Some(at) => {
                    e.col = if e.line == 1 {
                        at.col + e.col - 1
                    } else {
                        e.col
                    };
                    e.line += at.line - 1;
                    e.origin = at.origin.clone();
                }
                None => e.origin = "plugin section".into(),
            }
            e
        })
    }

    /// The section's tokens without layout: whitespace and comments dropped (one space kept
    /// where two words would otherwise join), trailing commas dropped. What the content hash
    /// reads.
    pub fn canonical(&self) -> String {
        canonical_tokens(self.text())
    }
}

impl fmt::Debug for PluginSection {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.debug_tuple("PluginSection").field(&self.text()).finish()
    }
}

/// Two sections are equal when their text is (where they were read from does not matter).
impl PartialEq for PluginSection {
    fn eq(&self, other: &Self) -> bool {
        self.text() == other.text()
    }
}

impl Serialize for PluginSection {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.ron.serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for PluginSection {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        Box::<RawValue>::deserialize(deserializer).map(|ron| Self {
            ron: ron.trim_boxed(),
            at: None,
        })
    }
}

/// Notes where each of `sections` starts in `text`, the scenario file `origin` they were read
/// from: the first occurrence of the section's text after its quoted name, after `plugins`.
pub(crate) fn locate<'a>(
    sections: impl Iterator<Item = (&'a String, &'a mut PluginSection)>,
    text: &str,
    origin: &str,
) {
    let Some(block) = text.find("plugins") else {
        return;
    };
    for (name, section) in sections {
        let key = format!("\"{name}\"");
        let Some(k) = text[block..].find(&key).map(|k| block + k + key.len()) else {
            continue;
        };
        let Some(start) = text[k..].find(section.text()).map(|s| k + s) else {
            continue;
        };
        let before = &text[..start];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        section.at = Some(SectionAt {
            origin: origin.to_string(),
            line,
            col: before[line_start..].chars().count() + 1,
        });
    }
}

/// `text` without layout (see [`PluginSection::canonical`]). Strings and characters are kept
/// as written, escapes included.
fn canonical_tokens(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let word = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
    let mut out = String::with_capacity(text.len());
    let mut gap = false;
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c.is_whitespace() {
            gap = true;
            i += 1;
        } else if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
            gap = true;
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < chars.len() {
                if chars[i] == '/' && chars.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            gap = true;
        } else if let Some(hashes) = raw_string_start(&chars[i..]) {
            // r#"..."#: kept as written up to its closing quote and hashes.
            if gap && out.ends_with(word) {
                out.push(' ');
            }
            let open = hashes + 2;
            out.extend(&chars[i..i + open]);
            i += open;
            while i < chars.len() {
                let closes = chars[i] == '"'
                    && chars[i + 1..]
                        .iter()
                        .take(hashes)
                        .filter(|&&h| h == '#')
                        .count()
                        == hashes;
                if closes {
                    out.extend(&chars[i..i + 1 + hashes]);
                    i += 1 + hashes;
                    break;
                }
                out.push(chars[i]);
                i += 1;
            }
            gap = false;
        } else if c == '"' || c == '\'' {
            if gap && out.ends_with(word) {
                out.push(' ');
            }
            out.push(c);
            i += 1;
            while i < chars.len() {
                let d = chars[i];
                out.push(d);
                i += 1;
                if d == '\\' {
                    if let Some(&e) = chars.get(i) {
                        out.push(e);
                        i += 1;
                    }
                } else if d == c {
                    break;
                }
            }
            gap = false;
        } else {
            if matches!(c, ')' | ']' | '}') && out.ends_with(',') {
                out.pop();
            }
            if gap && word(c) && out.ends_with(word) {
                out.push(' ');
            }
            out.push(c);
            gap = false;
            i += 1;
        }
    }
    out
}

/// The number of `#` of a raw string (`r"`, `r#"`, ...) starting at `chars[0]`, if one does
/// (a raw identifier, `r#type`, is not one).
fn raw_string_start(chars: &[char]) -> Option<usize> {
    if chars.first() != Some(&'r') {
        return None;
    }
    let hashes = chars[1..].iter().take_while(|&&c| c == '#').count();
    (chars.get(1 + hashes) == Some(&'"')).then_some(hashes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn canon(text: &str) -> String {
        PluginSection::from_ron(text).unwrap().canonical()
    }

    #[test]
    fn layout_comments_and_trailing_commas_do_not_count_values_do() {
        let a = canon("(noise_std: 0.05, names: [\"a b\", \"c\"])");
        let b = canon(
            "(\n    // how noisy\n    noise_std: 0.05, /* metres */\n    names: [\"a b\", \"c\",],\n)",
        );
        assert_eq!(a, b);
        assert_eq!(a, "(noise_std:0.05,names:[\"a b\",\"c\"])");
        assert_ne!(a, canon("(noise_std: 0.5, names: [\"a b\", \"c\"])"));
        // Strings keep their spaces, comment markers and escapes.
        assert_eq!(canon("\"a // b \\\" c\""), "\"a // b \\\" c\"");
        assert_eq!(canon("Some( Mode )"), "Some(Mode)");
        // Raw strings too, whatever quotes and comment markers they hold.
        let raw = "r#\"say \"hi // there\" \"#";
        assert_eq!(canon(&format!("[ {raw} , 1 ]")), format!("[{raw},1]"));
        assert_eq!(canon("(r#type: 1)"), "(r#type:1)");
    }

    #[test]
    fn a_section_is_located_in_its_file_and_errors_point_inside_it() {
        let text =
            "(\n  name: \"x\",\n  plugins: {\n    \"p\": (a: 1,\n           bb: 2),\n  },\n)";
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct P {
            a: u32,
            b: u32,
        }
        let mut map = std::collections::BTreeMap::from([(
            "p".to_string(),
            PluginSection::from_ron("(a: 1,\n           bb: 2)").unwrap(),
        )]);
        locate(map.iter_mut(), text, "f.ron");
        let at = map["p"].at().unwrap();
        assert_eq!((at.line, at.col), (4, 10));
        let e = map["p"].parse::<P>("p").unwrap_err();
        assert_eq!((e.origin.as_str(), e.line, e.col), ("f.ron", 5, 12), "{e}");
        assert!(e.message.starts_with("plugins.p: "), "{e}");
        assert!(e.message.contains("bb"), "{e}");
        // A section written by code has no file: errors name the section's own text.
        let e = PluginSection::from_ron("(a: 1, bb: 2)")
            .unwrap()
            .parse::<P>("p")
            .unwrap_err();
        assert_eq!((e.origin.as_str(), e.line), ("plugin section", 1), "{e}");
    }
}
