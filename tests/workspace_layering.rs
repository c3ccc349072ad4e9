//! The crate graph keeps the README's layering ("plugins depend on crates, never the
//! reverse") and every declared dependency is used, read from `cargo metadata`:
//!
//! - the crates under `crates/` form a strict order ([`LAYERS`]): a crate depends only on
//!   crates before it;
//! - a plugin under `plugins/` depends only on crates under `crates/`, and no crate depends on a
//!   plugin; only the root package `shopfloor` (which assembles `standard_plugins()`) does;
//! - every normal dependency a member declares is referenced (as `name::`, `use name` or
//!   `name!`, with `-` read as `_`) somewhere in its `src/`, `tests/`, `benches/`, `examples/`
//!   or `build.rs`, unless it is one of the [`UNUSED_ON_PURPOSE`] exceptions.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// The workspace's crates and the root package, lowest first: each may depend only on those
/// before it. `shopfloor_py` comes after the root package because it takes the standard plugins
/// from there.
const LAYERS: &[&str] = &[
    "shopfloor_core",
    "shopfloor_crowd",
    "shopfloor_report",
    "shopfloor_sensors",
    "shopfloor_nn",
    "shopfloor_learn",
    "shopfloor_safety",
    "shopfloor_eval",
    "shopfloor_cli",
    "shopfloor",
    "shopfloor_py",
];

/// `(member, dependency, why)`: declared normal dependencies that no source names.
const UNUSED_ON_PURPOSE: &[(&str, &str, &str)] = &[];

/// Where a member lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Place {
    /// Under `crates/`.
    Crate,
    /// Under `plugins/`.
    Plugin,
    /// The workspace root (the `shopfloor` package).
    Root,
    /// Under `examples/`: a crate as a user writes one, outside shopfloor's crates.
    User,
}

#[derive(Debug)]
struct Dependency {
    name: String,
    /// The name the code uses (`rename`, else `name` with `-` as `_`).
    ident: String,
    /// `None` for a normal dependency, else `dev` or `build`.
    kind: Option<String>,
}

#[derive(Debug)]
struct Member {
    dir: PathBuf,
    place: Place,
    dependencies: Vec<Dependency>,
}

fn workspace_members() -> BTreeMap<String, Member> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let output = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(root)
        .output()
        .expect("running `cargo metadata`");
    assert!(
        output.status.success(),
        "`cargo metadata` failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let meta: Value = serde_json::from_slice(&output.stdout).expect("cargo metadata JSON");
    let mut members = BTreeMap::new();
    for package in meta["packages"].as_array().expect("packages") {
        let name = package["name"].as_str().expect("package name").to_string();
        let manifest = PathBuf::from(package["manifest_path"].as_str().expect("manifest path"));
        let dir = manifest.parent().expect("manifest folder").to_path_buf();
        let relative = dir.strip_prefix(root).unwrap_or(&dir);
        let place = match relative.components().next() {
            None => Place::Root,
            Some(c) if c.as_os_str() == "crates" => Place::Crate,
            Some(c) if c.as_os_str() == "plugins" => Place::Plugin,
            Some(c) if c.as_os_str() == "examples" => Place::User,
            Some(_) => panic!(
                "workspace member `{name}` lives in {}: put crates under crates/, plugins \
                 under plugins/ and user crates under examples/ (this test and the README's \
                 layering assume so)",
                relative.display()
            ),
        };
        let dependencies = package["dependencies"]
            .as_array()
            .expect("dependencies")
            .iter()
            .map(|d| {
                let name = d["name"].as_str().expect("dependency name").to_string();
                let ident = d["rename"].as_str().unwrap_or(&name).replace('-', "_");
                Dependency {
                    name,
                    ident,
                    kind: d["kind"].as_str().map(str::to_string),
                }
            })
            .collect();
        members.insert(
            name,
            Member {
                dir,
                place,
                dependencies,
            },
        );
    }
    members
}

#[test]
fn crates_and_plugins_keep_their_layers() {
    let members = workspace_members();
    let rank = |name: &str| LAYERS.iter().position(|l| *l == name);
    let mut problems = Vec::new();
    for (name, member) in &members {
        if matches!(member.place, Place::Crate | Place::Root) && rank(name).is_none() {
            problems.push(format!(
                "`{name}` is not in LAYERS of tests/workspace_layering.rs: add it where it \
                 belongs (after every crate it depends on, before every crate that uses it)"
            ));
        }
        for dep in &member.dependencies {
            let Some(target) = members.get(&dep.name) else {
                continue;
            };
            let edge = format!("`{name}` depends on `{}`", dep.name);
            match (member.place, target.place) {
                (_, Place::User) => problems.push(format!(
                    "{edge}: nothing depends on a user crate under examples/ (it stands for a \
                     crate outside shopfloor)"
                )),
                (Place::Plugin, Place::Crate) | (Place::Root | Place::User, _) => {}
                (Place::Plugin, _) => problems.push(format!(
                    "{edge}: a plugin depends only on crates under crates/ (move the shared \
                     code into a crate)"
                )),
                (Place::Crate, Place::Plugin) => problems.push(format!(
                    "{edge}: crates never depend on plugins; take the plugin from the root \
                     package (`shopfloor::standard_plugins`) or pass it in as a parameter"
                )),
                (Place::Crate, _) => {
                    if let (Some(a), Some(b)) = (rank(name), rank(&dep.name))
                        && b >= a
                    {
                        problems.push(format!(
                            "{edge}, which comes at or after it in LAYERS ({}): move the code \
                             `{name}` needs into a lower crate, or change LAYERS if the order \
                             itself should change (and the README's crate list with it)",
                            LAYERS.join(" < ")
                        ));
                    }
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "layering:\n  {}",
        problems.join("\n  ")
    );
}

/// Whether `text` names the crate `ident` as Rust code does: `ident::`, `ident!`, `use ident`
/// or `extern crate ident`.
fn names_crate(text: &str, ident: &str) -> bool {
    let is_ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    text.match_indices(ident).any(|(at, _)| {
        let before = &text[..at];
        let after = &text[at + ident.len()..];
        if before.chars().next_back().is_some_and(is_ident)
            || after.chars().next().is_some_and(is_ident)
        {
            return false;
        }
        after.starts_with("::")
            || after.starts_with('!')
            || before.ends_with("use ")
            || before.ends_with("extern crate ")
    })
}

fn rust_files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_file() {
        if path.extension().is_some_and(|e| e == "rs") {
            out.push(path.to_path_buf());
        }
        return;
    }
    let Ok(entries) = std::fs::read_dir(path) else {
        return;
    };
    for entry in entries.flatten() {
        rust_files(&entry.path(), out);
    }
}

/// The files `#[path = "..."]` attributes in `text` (the source of `file`) name, resolved
/// against `file`'s folder.
fn path_modules(file: &Path, text: &str) -> Vec<PathBuf> {
    let dir = file.parent().unwrap_or(Path::new("."));
    text.lines()
        .filter_map(|l| l.trim().strip_prefix("#[path = \""))
        .filter_map(|rest| rest.split('"').next())
        .map(|p| dir.join(p))
        .collect()
}

#[test]
fn every_declared_dependency_is_used() {
    let members = workspace_members();
    let mut problems = Vec::new();
    for (name, member) in &members {
        let mut files = Vec::new();
        for part in ["src", "tests", "benches", "examples", "build.rs"] {
            rust_files(&member.dir.join(part), &mut files);
        }
        let mut sources: Vec<String> = files
            .iter()
            .map(|f| std::fs::read_to_string(f).unwrap_or_default())
            .collect();
        // Modules compiled in from elsewhere (`#[path = "../../support/x.rs"] mod x;`).
        let borrowed: Vec<PathBuf> = files
            .iter()
            .zip(&sources)
            .flat_map(|(f, text)| path_modules(f, text))
            .filter(|p| !files.contains(p))
            .collect();
        sources.extend(
            borrowed
                .iter()
                .map(|f| std::fs::read_to_string(f).unwrap_or_default()),
        );
        for dep in member.dependencies.iter().filter(|d| d.kind.is_none()) {
            let excepted = UNUSED_ON_PURPOSE
                .iter()
                .any(|(m, d, _)| m == name && *d == dep.name);
            let used = sources.iter().any(|s| names_crate(s, &dep.ident));
            if !used && !excepted {
                problems.push(format!(
                    "`{name}` declares `{}` but none of its src/, tests/, benches/, examples/ \
                     or build.rs names `{}`: remove it from {}/Cargo.toml (or, if it is there \
                     only to enable a feature, add it to UNUSED_ON_PURPOSE with the reason)",
                    dep.name,
                    dep.ident,
                    member.dir.display()
                ));
            }
            if used && excepted {
                problems.push(format!(
                    "`{name}` uses `{}` now: drop it from UNUSED_ON_PURPOSE",
                    dep.name
                ));
            }
        }
    }
    assert!(
        problems.is_empty(),
        "unused dependencies:\n  {}",
        problems.join("\n  ")
    );
}

#[test]
fn names_crate_reads_rust_paths_only() {
    assert!(names_crate("use serde::Deserialize;", "serde"));
    assert!(names_crate("#[derive(thiserror::Error)]", "thiserror"));
    assert!(names_crate("let v = serde_json::json!({});", "serde_json"));
    assert!(names_crate("use rand as r;", "rand"));
    assert!(!names_crate("use serde_json::Value;", "serde"));
    assert!(!names_crate(
        "//! written as checkpoint.safetensors",
        "safetensors"
    ));
    assert!(!names_crate("use rand_chacha::ChaCha8Rng;", "rand"));
}

#[test]
fn path_modules_are_read_relative_to_their_file() {
    let found = path_modules(
        Path::new("examples/my_floor/src/lib.rs"),
        "#[path = \"../../support/mlp.rs\"]\npub mod mlp;\n// #[path = \"not.rs\"]",
    );
    assert_eq!(
        found,
        vec![PathBuf::from("examples/my_floor/src/../../support/mlp.rs")]
    );
}
