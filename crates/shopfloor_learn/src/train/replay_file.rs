//! The replay buffer's file beside a checkpoint (`replay-STEPS.bin`): written atomically with
//! its SHA-256, which the checkpoint records and resume checks.

use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use sha2::{Digest, Sha256};

use super::error::TrainError;
use crate::checkpoint::ReplayFile;
use crate::config::TrainConfig;
use crate::replay::{ReplayBuffer, ReplayError};

/// A writer or reader that hashes what passes through.
struct Hashing<T> {
    inner: T,
    hasher: Sha256,
    bytes: u64,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<R: Read> Read for Hashing<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
}

/// Writes `replay` to `dir/name` (through a temporary file) and returns its record.
pub(super) fn write_replay(
    dir: &Path,
    name: &str,
    replay: &ReplayBuffer,
) -> Result<ReplayFile, TrainError> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let io = |source| TrainError::Io {
        path: path.clone(),
        source,
    };
    let written = write_hashed(&tmp, replay);
    let (sha256, bytes) = match written.and_then(|h| std::fs::rename(&tmp, &path).map(|()| h)) {
        Ok(h) => h,
        Err(e) => {
            // A full disk: the partial copy goes, the checkpoint's replay file stays.
            let _ = std::fs::remove_file(&tmp);
            return Err(io(e));
        }
    };
    Ok(ReplayFile {
        file: name.to_string(),
        sha256,
        bytes,
    })
}

/// Writes `replay` to `tmp` and syncs it; returns its SHA-256 (hex) and size.
fn write_hashed(tmp: &Path, replay: &ReplayBuffer) -> std::io::Result<(String, u64)> {
    let file = std::fs::File::create(tmp)?;
    let mut w = Hashing {
        inner: BufWriter::with_capacity(1 << 20, file),
        hasher: Sha256::new(),
        bytes: 0,
    };
    replay.write_to(&mut w)?;
    w.flush()?;
    let Hashing {
        inner,
        hasher,
        bytes,
    } = w;
    let file = inner.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()?;
    Ok((hex::encode(hasher.finalize()), bytes))
}

/// Reads the replay file `r` of a checkpoint in `dir`, checking its hash and size.
pub(super) fn read_replay(
    dir: &Path,
    r: &ReplayFile,
    cfg: &TrainConfig,
    image_bytes: usize,
    vector_len: usize,
) -> Result<ReplayBuffer, TrainError> {
    let path = dir.join(&r.file);
    let file = std::fs::File::open(&path).map_err(|source| TrainError::Io {
        path: path.clone(),
        source,
    })?;
    let mut rd = Hashing {
        inner: BufReader::with_capacity(1 << 20, file),
        hasher: Sha256::new(),
        bytes: 0,
    };
    let buf = ReplayBuffer::read_from(&mut rd, cfg.replay_capacity, image_bytes, vector_len)?;
    if hex::encode(rd.hasher.finalize()) != r.sha256 || rd.bytes != r.bytes {
        return Err(ReplayError::Format(format!(
            "{} does not match the checkpoint's hash (corrupt or from another checkpoint)",
            path.display()
        ))
        .into());
    }
    Ok(buf.with_returns(cfg.n_step, cfg.gamma as f32))
}
