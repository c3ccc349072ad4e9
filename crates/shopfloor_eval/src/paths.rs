//! Location-independent file names: the normalised display path that plans, manifests and
//! summaries show for a checkpoint, detector, map or scenario file (relative to the experiment's
//! folder, `.` and `..` collapsed, `/` separators), so an experiment gives the same bytes from any
//! working directory and however its paths are spelled (relative, absolute, `./x`, `../d/../x`),
//! and the lookup of such a recorded path when a results folder is replayed.

use std::path::{Component, Path, PathBuf};

/// `path` with `.` components dropped and each `..` cancelling the component before it
/// (a leading `..` of a relative path is kept; one above the root is dropped). No file system
/// access.
pub fn normalize(path: &Path) -> PathBuf {
    let mut out: Vec<Component<'_>> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            other => out.push(other),
        }
    }
    if out.is_empty() {
        return PathBuf::from(".");
    }
    out.iter().collect()
}

/// The absolute form of `path`: symbolic links resolved when it exists, else the current
/// directory joined and the result [`normalize`]d.
pub fn absolute(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let joined = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    normalize(&joined)
}

/// Forward-slash text of a path (the same on every platform).
fn slashes(path: &Path) -> String {
    let parts: Vec<String> = path
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let text = parts.join("/");
    // A root component already is "/": joining it with "/" doubles it.
    text.replacen("//", "/", 1)
}

/// How the plan shows `file`: relative to the folder `base` (both made [`absolute`]), with `..`
/// where it lies outside, `/` separators; absolute when the two share no root.
pub fn display_path(file: &Path, base: &Path) -> String {
    let (file, base) = (absolute(file), absolute(base));
    let f: Vec<Component<'_>> = file.components().collect();
    let b: Vec<Component<'_>> = base.components().collect();
    if f.first() != b.first() {
        return slashes(&file);
    }
    let common = f.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut rel = PathBuf::new();
    for _ in common..b.len() {
        rel.push("..");
    }
    for c in &f[common..] {
        rel.push(c.as_os_str());
    }
    if rel.as_os_str().is_empty() {
        return ".".into();
    }
    slashes(&rel)
}

/// A recorded path that [`locate`] could not find again.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NotFound {
    /// An absolute path that no longer exists.
    #[error("{0} does not exist")]
    Absolute(String),
    /// A relative path in none of the folders it was looked up in.
    #[error(
        "{recorded} is in none of the folders it is looked up in ({})",
        list(looked)
    )]
    Nowhere {
        /// The path as recorded.
        recorded: String,
        /// The folders it was looked up in, in order.
        looked: Vec<PathBuf>,
    },
}

fn list(dirs: &[PathBuf]) -> String {
    let shown: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
    shown.join(", ")
}

/// A recorded path found again: absolute as recorded, else the first of `dirs` holding it.
/// The error lists where it looked.
pub fn locate(recorded: &str, dirs: &[PathBuf]) -> Result<PathBuf, NotFound> {
    let p = Path::new(recorded);
    if p.is_absolute() {
        return if p.exists() {
            Ok(p.to_path_buf())
        } else {
            Err(NotFound::Absolute(recorded.to_string()))
        };
    }
    for d in dirs {
        let candidate = d.join(p);
        if candidate.exists() {
            return Ok(absolute(&candidate));
        }
    }
    Err(NotFound::Nowhere {
        recorded: recorded.to_string(),
        looked: dirs.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_collapses_dots() {
        for (given, want) in [
            ("a/./b", "a/b"),
            ("./a", "a"),
            ("a/../b", "b"),
            ("x/../../assets/d", "../assets/d"),
            ("../x/../assets", "../assets"),
            ("a/b/..", "a"),
            (".", "."),
            ("a/..", "."),
            ("/../a", "/a"),
            ("/a/./b/../c", "/a/c"),
        ] {
            assert_eq!(slashes(&normalize(Path::new(given))), want, "{given}");
        }
    }

    #[test]
    fn display_paths_do_not_depend_on_the_spelling() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        std::fs::create_dir_all(root.join("experiments")).unwrap();
        std::fs::create_dir_all(root.join("assets")).unwrap();
        std::fs::write(root.join("assets/d.bin"), b"d").unwrap();
        let exp = root.join("experiments");
        let want = "../assets/d.bin";
        for file in [
            root.join("assets/d.bin"),
            exp.join("../assets/d.bin"),
            root.join("./assets/../assets/./d.bin"),
        ] {
            for base in [
                exp.clone(),
                root.join("experiments/."),
                root.join("x/../experiments"),
            ] {
                assert_eq!(display_path(&file, &base), want, "{file:?} from {base:?}");
            }
        }
        assert_eq!(
            display_path(&root.join("assets/d.bin"), root),
            "assets/d.bin"
        );
        assert_eq!(display_path(&exp, &exp), ".");
        // A file that does not exist is placed lexically.
        assert_eq!(
            display_path(&exp.join("../runs/./late/../x.safetensors"), &exp),
            "../runs/x.safetensors"
        );
    }

    #[test]
    fn locate_tries_the_folders_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        std::fs::create_dir_all(&a).unwrap();
        std::fs::create_dir_all(&b).unwrap();
        std::fs::write(b.join("f"), b"f").unwrap();
        assert_eq!(
            locate("f", &[a.clone(), b.clone()]).unwrap(),
            absolute(&b.join("f"))
        );
        let e = locate("g", &[a.clone(), b.clone()]).unwrap_err();
        assert_eq!(
            e,
            NotFound::Nowhere {
                recorded: "g".into(),
                looked: vec![a, b]
            }
        );
        assert!(e.to_string().contains("g is in none"), "{e}");
        let abs = absolute(&dir.path().join("b/f"));
        assert_eq!(locate(abs.to_str().unwrap(), &[]).unwrap(), abs);
    }
}
