//! Every broken scenario under tests/scenarios/broken gives exit code 2 and a message naming the
//! location or field (each file's first line says what the message must contain); none panics.

use std::path::PathBuf;
use std::process::Command;

fn broken_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/scenarios/broken");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
}

#[test]
fn at_least_twelve_broken_scenarios() {
    assert!(broken_files().len() >= 12);
}

#[test]
fn broken_scenarios_exit_2_with_location() {
    for path in broken_files() {
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("// expect: "))
            .unwrap_or_else(|| panic!("{} lacks an `// expect:` line", path.display()))
            .trim()
            .to_string();
        let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
            .args(["run", path.to_str().unwrap(), "--episodes", "1"])
            .env("SHOPFLOOR_NO_PROGRESS", "1")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{}: expected exit code 2, got {:?}; stderr:\n{stderr}",
            path.display(),
            out.status.code()
        );
        assert!(
            stderr.contains(&expect),
            "{}: message does not contain `{expect}`:\n{stderr}",
            path.display()
        );
        assert!(
            !stderr.contains("panicked"),
            "{}: panicked:\n{stderr}",
            path.display()
        );
    }
}

#[test]
fn missing_file_and_unknown_name_exit_2() {
    for arg in ["no/such/file.ron", "no_such_bundled_scenario"] {
        let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
            .args(["run", arg, "--episodes", "1"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{arg}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(arg.trim_end_matches(".ron")), "{stderr}");
    }
}

#[test]
fn bad_flag_exits_2() {
    let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args(["run", "--policy", "teleport"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown policy `teleport`"));
}
