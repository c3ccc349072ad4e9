//! What identifies the files an arm reads. Checkpoints, detectors and maps are identified by the
//! SHA-256 of their bytes (the detector's and the map's digests are in the scenario, so in its
//! content hash and every replay key; the checkpoint's is in the plan's `files`), and shown by
//! their display path relative to the experiment's folder ([`crate::paths::display_path`]).
//! The plan (what `manifest.json` stores) therefore holds no path that depends on the working
//! directory or on how a path was typed; a replay looks the recorded paths up again and checks
//! their digests.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use shopfloor_core::scenario::{PinError, SafetyMode, Scenario, sha256_file};

use crate::paths::{NotFound, absolute, display_path, locate};
use crate::policies::resolve_path;
use crate::spec::PolicySpec;

/// Why the files an arm reads could not be identified, or are not the files a run read.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The scenario's detector file is not there.
    #[error("detector file {0} does not exist")]
    NoDetector(String),
    /// A file could not be read or pinned to its digest.
    #[error(transparent)]
    Pin(#[from] PinError),
    /// A file the run read has other bytes now.
    #[error("{path} changed since the run: its SHA-256 is now {now}, the run read {recorded}")]
    Changed {
        /// Its display path.
        path: String,
        /// Its digest now.
        now: String,
        /// The digest the run recorded.
        recorded: String,
    },
    /// A file the run read is not among the files the arm reads now.
    #[error(
        "the run read {path} (SHA-256 {digest}), which this arm no longer reads (now: {now:?})"
    )]
    NoLongerRead {
        /// Its display path.
        path: String,
        /// The digest the run recorded.
        digest: String,
        /// The files the arm reads now, by display path.
        now: BTreeMap<String, String>,
    },
    /// The arm reads more files than the run did.
    #[error(
        "the files this arm reads differ from the recorded ones (recorded {recorded:?}, now {now:?})"
    )]
    Differ {
        /// The files the run read.
        recorded: BTreeMap<String, String>,
        /// The files the arm reads now.
        now: BTreeMap<String, String>,
    },
}

/// Resolves the scenario's detector path (relative to `base_dir` first, then as given) to the
/// absolute file and pins it to its digest; nothing for other safety modes.
pub(crate) fn pin_detector(scenario: &mut Scenario, base_dir: &Path) -> Result<(), FileError> {
    let SafetyMode::Detector(p) = &scenario.safety.mode else {
        return Ok(());
    };
    let resolved = resolve_path(base_dir, p);
    if !resolved.is_file() {
        return Err(FileError::NoDetector(p.clone()));
    }
    Ok(scenario.safety.pin_detector(&absolute(&resolved))?)
}

/// The scenario as the plan stores it: a pinned detector's and a loaded map's paths written
/// relative to `base_dir` (their digests identify them).
pub(crate) fn portable_ron(scenario: &Scenario, base_dir: &Path) -> String {
    let mut s = scenario.clone();
    if let Some(m) = s.map.as_mut()
        && m.digest.is_some()
    {
        m.yaml = display_path(Path::new(&m.yaml), base_dir);
    }
    if s.safety.detector_digest.is_some()
        && let SafetyMode::Detector(p) = &s.safety.mode
    {
        s.safety.mode = SafetyMode::Detector(display_path(Path::new(p), base_dir));
    }
    s.to_ron()
}

/// Turns the plan's relative map and detector paths back into the files they name, looked up
/// in `dirs` (absolute paths as recorded), and checks the detector's digest. The error is
/// `(field, message)`.
pub(crate) fn restore_paths(
    scenario: &mut Scenario,
    dirs: &[PathBuf],
) -> Result<(), (String, String)> {
    if let Some(m) = scenario.map.as_mut()
        && m.grid().is_none()
    {
        m.yaml = locate(&m.yaml, dirs)
            .map_err(|e| ("map.yaml".to_string(), e.to_string()))?
            .display()
            .to_string();
    }
    if scenario.safety.detector_digest.is_some()
        && let SafetyMode::Detector(p) = &scenario.safety.mode
    {
        let file = locate(p, dirs).map_err(|e| ("safety.mode".to_string(), e.to_string()))?;
        scenario
            .safety
            .pin_detector(&file)
            .map_err(|e| ("safety.detector_digest".to_string(), e.to_string()))?;
    }
    Ok(())
}

/// How the plan shows a policy spec: a `checkpoint:` path as its display path.
pub(crate) fn policy_display(spec: &str, base_dir: &Path) -> String {
    match spec.parse::<PolicySpec>() {
        Ok(PolicySpec::Checkpoint(p)) => format!(
            "checkpoint:{}",
            display_path(&resolve_path(base_dir, &p), base_dir)
        ),
        _ => spec.to_string(),
    }
}

/// A `checkpoint:` spec of the plan with its path looked up in `dirs` (absolute); other
/// specs unchanged.
pub(crate) fn policy_restore(spec: &str, dirs: &[PathBuf]) -> Result<String, NotFound> {
    match spec.parse::<PolicySpec>() {
        Ok(PolicySpec::Checkpoint(p)) => Ok(format!("checkpoint:{}", locate(&p, dirs)?.display())),
        _ => Ok(spec.to_string()),
    }
}

/// How the plan shows an arm's scenario: a file as its display path, a bundled name as is.
pub(crate) fn scenario_display(scenario: &str, base_dir: &Path) -> String {
    let given = Path::new(scenario);
    let candidate = base_dir.join(given);
    if given.is_relative() && candidate.is_file() {
        display_path(&candidate, base_dir)
    } else if given.is_file() {
        display_path(given, base_dir)
    } else {
        scenario.to_string()
    }
}

/// The safety setting in effect, as plans and summaries show it: `off`, `oracle` or
/// `detector:PATH` with the display path.
pub(crate) fn safety_label(mode: &SafetyMode, base_dir: &Path) -> String {
    match mode {
        SafetyMode::Off => "off".into(),
        SafetyMode::Oracle => "oracle".into(),
        SafetyMode::Detector(p) => format!("detector:{}", display_path(Path::new(p), base_dir)),
    }
}

/// The digests of the files an arm reads (`policy_files` and the detector), by display path.
pub(crate) fn file_digests(
    scenario: &Scenario,
    policy_files: &[PathBuf],
    base_dir: &Path,
) -> Result<BTreeMap<String, String>, (&'static str, String)> {
    let mut files = BTreeMap::new();
    for f in policy_files {
        let digest = sha256_file(f).map_err(|e| (".policy", e.to_string()))?;
        files.insert(display_path(f, base_dir), digest);
    }
    if let SafetyMode::Detector(p) = &scenario.safety.mode {
        let digest = match &scenario.safety.detector_digest {
            Some(d) => d.clone(),
            // Unpinned: a scenario of a manifest written before detectors were pinned.
            None => sha256_file(Path::new(p)).map_err(|e| (".safety", e.to_string()))?,
        };
        files.insert(display_path(Path::new(p), base_dir), digest);
    }
    Ok(files)
}

/// Checks that the files a replay reads are the recorded ones: each recorded digest must be
/// among the current files' (found by path, or by content when only the spelling of the path
/// differs, as in manifests written before display paths).
pub(crate) fn check_files(
    recorded: &BTreeMap<String, String>,
    now: &BTreeMap<String, String>,
) -> Result<(), FileError> {
    for (path, digest) in recorded {
        match now.get(path) {
            Some(d) if d == digest => {}
            Some(d) => {
                return Err(FileError::Changed {
                    path: path.clone(),
                    now: d.clone(),
                    recorded: digest.clone(),
                });
            }
            None if now.values().any(|d| d == digest) => {}
            None => {
                return Err(FileError::NoLongerRead {
                    path: path.clone(),
                    digest: digest.clone(),
                    now: now.clone(),
                });
            }
        }
    }
    if recorded.len() != now.len() {
        return Err(FileError::Differ {
            recorded: recorded.clone(),
            now: now.clone(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn changed_files_are_named() {
        let rec: BTreeMap<String, String> = [("../a.st".to_string(), "11".to_string())].into();
        assert!(check_files(&rec, &rec).is_ok());
        let moved: BTreeMap<String, String> = [("a.st".to_string(), "11".to_string())].into();
        assert!(
            check_files(&rec, &moved).is_ok(),
            "same content, other spelling"
        );
        let changed: BTreeMap<String, String> = [("../a.st".to_string(), "22".to_string())].into();
        let e = check_files(&rec, &changed).unwrap_err().to_string();
        assert!(e.contains("../a.st changed") && e.contains("22"), "{e}");
        let e = check_files(&rec, &BTreeMap::new()).unwrap_err().to_string();
        assert!(e.contains("no longer reads"), "{e}");
    }

    #[test]
    fn a_pinned_detector_hashes_by_content_not_by_path() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir_all(d.join("exp")).unwrap();
        std::fs::create_dir_all(d.join("x")).unwrap();
        std::fs::write(d.join("det.safetensors"), b"weights").unwrap();
        let plain = Scenario::bundled("factory_people").unwrap();
        let hash_of = |p: &str| {
            let mut s = plain.clone();
            s.safety.mode = SafetyMode::Detector(p.into());
            pin_detector(&mut s, &d.join("exp")).unwrap();
            (
                s.content_hash(),
                safety_label(&s.safety.mode, &d.join("exp")),
            )
        };
        let abs = d.join("det.safetensors").display().to_string();
        let a = hash_of("../det.safetensors");
        assert_eq!(a, hash_of("./../x/../det.safetensors"));
        assert_eq!(a, hash_of(&abs));
        assert_eq!(a.1, "detector:../det.safetensors");
        // Other bytes, another identity.
        std::fs::write(d.join("det.safetensors"), b"other weights").unwrap();
        assert_ne!(a.0, hash_of("../det.safetensors").0);
        // Without a detector the hash is the one it always was.
        assert_eq!(plain.content_hash(), {
            let mut s = plain.clone();
            pin_detector(&mut s, d).unwrap();
            s.content_hash()
        });
    }

    #[test]
    fn a_stored_detector_is_found_again_and_checked() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("det.safetensors"), b"weights").unwrap();
        let mut s = Scenario::bundled("factory_people").unwrap();
        s.safety.mode = SafetyMode::Detector("det.safetensors".into());
        pin_detector(&mut s, d).unwrap();
        let hash = s.content_hash();
        let ron = portable_ron(&s, d);
        let mut back: Scenario =
            shopfloor_core::ron_file::parse_ron(&Default::default(), &ron, "t").unwrap();
        assert_eq!(
            back.safety.mode,
            SafetyMode::Detector("det.safetensors".into())
        );
        restore_paths(&mut back, &[d.to_path_buf()]).unwrap();
        assert_eq!(back.content_hash(), hash);
        std::fs::write(d.join("det.safetensors"), b"changed").unwrap();
        let mut again: Scenario =
            shopfloor_core::ron_file::parse_ron(&Default::default(), &ron, "t").unwrap();
        let (field, e) = restore_paths(&mut again, &[d.to_path_buf()]).unwrap_err();
        assert_eq!(field, "safety.detector_digest");
        assert!(e.contains("changed since"), "{e}");
    }
}
