//! Text mutations of RON files: bit flips, deletions, insertions of tokens the files use and of
//! hostile ones (deep nesting, raw strings, NUL), token swaps and duplications, and number
//! replacements by edge values (NaN, inf, huge, negative, out of the integer ranges).

use proptest::prelude::*;
use proptest::sample::Index;

/// Numbers that break assumptions: NaN, infinities, values beyond f32/u32/u64, negative and
/// zero sizes, malformed literals.
pub const EDGE_NUMBERS: &[&str] = &[
    "NaN",
    "inf",
    "-inf",
    "+inf",
    "-NaN",
    "1e308",
    "1e309",
    "-1e308",
    "3.5e38",
    "1e-320",
    "5e-324",
    "-1",
    "-1.0",
    "0",
    "0.0",
    "-0.0",
    "1",
    "2",
    "7",
    "0.5",
    "1000",
    "65536",
    "1000000",
    "10000000",
    "1e9",
    "1e12",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999999999",
    "0x10",
    "0b101",
    "1_000",
    "2.",
    ".5",
    "1e",
    "--1",
    "1.0.0",
    "1e+",
];

/// Tokens inserted or swapped in: RON syntax, option and enum forms, and hostile text.
pub const HOSTILE_TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"",
    "'",
    "//",
    "/*",
    "*/",
    "#",
    "r#\"",
    "\"#",
    "Some(",
    "None",
    "Some(())",
    "true",
    "false",
    "()",
    "\\",
    "\\u{ffff}",
    "\u{0}",
    "\n",
    "\u{feff}",
    "é",
    "#![enable(implicit_some)]",
    "#![enable(unwrap_newtypes)]",
    "b\"\\xff\"",
    "Box",
    "Cylinder",
    "Pose",
    "Oracle",
    "Detector(\"/dev/null\")",
    "\"\"",
    "\"/\"",
];

/// One edit of a file's bytes.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Flip one bit of one byte.
    FlipBit(Index, u8),
    /// Delete up to `len` bytes.
    Delete(Index, usize),
    /// Insert text.
    Insert(Index, String),
    /// Swap two tokens.
    SwapTokens(Index, Index),
    /// Copy a token of the file to another place.
    DuplicateToken(Index, Index),
    /// Replace one number of the file.
    ReplaceNumber(Index, String),
    /// Replace one token by text.
    ReplaceToken(Index, String),
}

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(EDGE_NUMBERS).prop_map(str::to_string),
        1 => any::<f64>().prop_map(|x| format!("{x:?}")),
        1 => any::<i64>().prop_map(|x| x.to_string()),
        1 => (-100.0..100.0f64).prop_map(|x| format!("{x:.3}")),
    ]
}

fn insertion() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => prop::sample::select(HOSTILE_TOKENS).prop_map(str::to_string),
        2 => number(),
        1 => (1usize..3000).prop_map(|n| "(".repeat(n)),
        1 => (1usize..3000).prop_map(|n| "[".repeat(n)),
        1 => (1usize..500).prop_map(|n| "Some(".repeat(n)),
        1 => "[ -~]{1,12}",
        1 => any::<char>().prop_map(|c| c.to_string()),
    ]
}

/// One mutation.
pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        2 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Mutation::FlipBit(i, b)),
        2 => (any::<Index>(), 1usize..64).prop_map(|(i, n)| Mutation::Delete(i, n)),
        3 => (any::<Index>(), insertion()).prop_map(|(i, t)| Mutation::Insert(i, t)),
        2 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::SwapTokens(a, b)),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::DuplicateToken(a, b)),
        5 => (any::<Index>(), number()).prop_map(|(i, n)| Mutation::ReplaceNumber(i, n)),
        2 => (any::<Index>(), insertion()).prop_map(|(i, t)| Mutation::ReplaceToken(i, t)),
    ]
}

/// One to four mutations.
pub fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    prop::collection::vec(mutation(), 1..=4)
}

/// Byte ranges of the tokens of RON-like text: identifiers, numbers, strings, single
/// punctuation characters (whitespace and comments are skipped).
pub fn tokens(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let start = i;
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        if c.is_ascii_alphabetic() || c == b'_' {
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
        } else if c.is_ascii_digit() || (c == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b"._+-".contains(&b[i])) {
                if (b[i] == b'-' || b[i] == b'+') && !matches!(b[i - 1], b'e' | b'E') {
                    break;
                }
                i += 1;
            }
        } else if c == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i = (i + 1).min(b.len());
        } else {
            i += 1;
        }
        out.push((start, i));
    }
    out
}

fn is_number(b: &[u8], (s, _): (usize, usize)) -> bool {
    b[s].is_ascii_digit() || b[s] == b'-'
}

/// Applies one mutation to `b`.
pub fn apply_one(b: &mut Vec<u8>, m: &Mutation) {
    let at = |i: &Index, len: usize| i.index(len + 1);
    match m {
        Mutation::FlipBit(i, bit) if !b.is_empty() => {
            let k = i.index(b.len());
            b[k] ^= 1 << bit;
        }
        Mutation::Delete(i, n) if !b.is_empty() => {
            let k = i.index(b.len());
            let end = (k + n).min(b.len());
            b.drain(k..end);
        }
        Mutation::Insert(i, t) => {
            let k = at(i, b.len());
            b.splice(k..k, t.bytes());
        }
        Mutation::SwapTokens(x, y) => {
            let toks = tokens(b);
            if toks.len() < 2 {
                return;
            }
            let (p, q) = (toks[x.index(toks.len())], toks[y.index(toks.len())]);
            let (first, second) = if p.0 <= q.0 { (p, q) } else { (q, p) };
            if first.1 > second.0 {
                return;
            }
            let a = b[first.0..first.1].to_vec();
            let c = b[second.0..second.1].to_vec();
            b.splice(second.0..second.1, a);
            b.splice(first.0..first.1, c);
        }
        Mutation::DuplicateToken(x, y) => {
            let toks = tokens(b);
            if toks.is_empty() {
                return;
            }
            let (s, e) = toks[x.index(toks.len())];
            let copy = b[s..e].to_vec();
            let k = at(y, b.len());
            b.splice(k..k, copy);
        }
        Mutation::ReplaceNumber(i, n) => {
            let nums: Vec<_> = tokens(b).into_iter().filter(|t| is_number(b, *t)).collect();
            if nums.is_empty() {
                return;
            }
            let (s, e) = nums[i.index(nums.len())];
            b.splice(s..e, n.bytes());
        }
        Mutation::ReplaceToken(i, t) => {
            let toks = tokens(b);
            if toks.is_empty() {
                return;
            }
            let (s, e) = toks[i.index(toks.len())];
            b.splice(s..e, t.bytes());
        }
        _ => {}
    }
}

/// `text` with `muts` applied in order, as bytes.
pub fn apply_bytes(text: &str, muts: &[Mutation]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for m in muts {
        apply_one(&mut b, m);
    }
    b
}

/// `text` with `muts` applied, read as UTF-8 with invalid bytes replaced.
pub fn apply(text: &str, muts: &[Mutation]) -> String {
    String::from_utf8_lossy(&apply_bytes(text, muts)).into_owned()
}
