//! Files that must never be half-written: atomic writes (temp file in the same folder, fsync,
//! rename) used for checkpoints, summaries and manifests, and the clean-up of the temp files a
//! killed process leaves behind.
//!
//! A temp file is named `.NAME.tmp-PID` (or `.STEM.tmp-PID.EXT` where the writer needs the
//! extension, see [`temp_path_keeping_extension`]). A failed write removes its own temp file, so
//! a full disk leaves the old file and nothing else; only a kill leaves one, and
//! [`remove_stale_temps`] (called when a run is resumed) removes those.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: readers see the old file or the new one, never a part.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> std::io::Result<()> {
    let path = path.as_ref();
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "file".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let written = fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written.and_then(|()| fs::rename(&tmp, path)) {
        // A full disk or a failed rename: the old file stays, the partial copy goes.
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    if let Ok(d) = fs::File::open(dir) {
        // Persist the rename itself; not every filesystem supports syncing a directory.
        let _ = d.sync_all();
    }
    Ok(())
}

/// A temp path beside `path` that keeps its extension (`dir/a.png` → `dir/.a.tmp-PID.png`), for
/// writers that pick the format from the extension; commit it with [`commit_temp`].
pub fn temp_path_keeping_extension(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "file".into());
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!(".{stem}.tmp-{}{ext}", std::process::id()))
}

/// Renames a finished temp file onto `path`; removes the temp file when `written` (the
/// writer's result) or the rename failed.
pub fn commit_temp<E: From<std::io::Error>>(
    tmp: &Path,
    path: &Path,
    written: Result<(), E>,
) -> Result<(), E> {
    let result = written.and_then(|()| fs::rename(tmp, path).map_err(E::from));
    if result.is_err() {
        let _ = fs::remove_file(tmp);
    }
    result
}

/// Whether `name` is a temp file of [`write_atomic`] or [`temp_path_keeping_extension`] that
/// another process (`pid` differs from this one's) left behind.
fn is_stale_temp(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('.') else {
        return false;
    };
    let Some((_, tail)) = rest.rsplit_once(".tmp-") else {
        return false;
    };
    let pid = tail.split('.').next().unwrap_or("");
    !pid.is_empty()
        && pid.bytes().all(|b| b.is_ascii_digit())
        && pid != std::process::id().to_string()
}

/// Removes the temp files that killed writers left in `dir` (not its subfolders); returns how
/// many. A missing folder has none.
pub fn remove_stale_temps(dir: &Path) -> std::io::Result<usize> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e),
    };
    let mut removed = 0;
    for e in entries {
        let e = e?;
        if e.file_type()?.is_file() && is_stale_temp(&e.file_name().to_string_lossy()) {
            fs::remove_file(e.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    #[test]
    fn replaces_whole_file() {
        let dir = std::env::temp_dir().join(format!("shopfloor-io-{}", std::process::id()));
        let p = dir.join("a.txt");
        super::write_atomic(&p, b"one").unwrap();
        super::write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn stale_temps_are_recognised_and_removed() {
        use super::is_stale_temp;
        assert!(is_stale_temp(".episodes.csv.tmp-123"));
        assert!(is_stale_temp(".accuracy.tmp-9.png"));
        assert!(!is_stale_temp("episodes.csv"));
        assert!(!is_stale_temp(".hidden"));
        assert!(!is_stale_temp(".a.tmp-x1"));
        let own = format!(".a.tmp-{}", std::process::id());
        assert!(!is_stale_temp(&own));
        let dir = std::env::temp_dir().join(format!("shopfloor-io-stale-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(".summary.json.tmp-1"), b"part").unwrap();
        std::fs::write(dir.join("summary.json"), b"whole").unwrap();
        std::fs::write(dir.join(&own), b"mine").unwrap();
        assert_eq!(super::remove_stale_temps(&dir).unwrap(), 1);
        assert!(dir.join("summary.json").exists() && dir.join(&own).exists());
        let png = super::temp_path_keeping_extension(&dir.join("a.png"));
        assert_eq!(
            png.file_name().unwrap().to_string_lossy(),
            format!(".a.tmp-{}.png", std::process::id())
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
}
