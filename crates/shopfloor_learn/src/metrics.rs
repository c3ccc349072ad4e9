//! Per-episode and per-evaluation metrics streamed to CSV, one flushed row at a time, and
//! reopened on resume with the rows after the checkpoint cut off, so a resumed run's files
//! have neither duplicate nor missing rows.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// A row type with its CSV header.
pub trait CsvRow: Serialize + DeserializeOwned {
    /// Column names, in field order.
    const HEADER: &'static [&'static str];
}

/// One finished training episode (`episodes.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// Finished-episode counter, from 0, in order of completion.
    pub episode: u64,
    /// Environment steps (all environments) when it finished.
    pub env_steps: u64,
    /// Its episode index within the training seed (what `reset_episode` was given).
    pub seed_episode: u64,
    /// Sum of rewards.
    pub reward: f64,
    /// Control steps.
    pub steps: u32,
    /// All gates passed in order.
    pub success: bool,
    /// Gates passed.
    pub gates_passed: usize,
    /// Outcome label (`success`, `collision_wall`, `miss_outside`, `timeout`, ...).
    pub outcome: String,
    /// Exploration epsilon when it finished.
    pub epsilon: f64,
    /// Mean loss of the updates made during the episode (empty before learning starts).
    pub mean_loss: Option<f64>,
}

impl CsvRow for EpisodeRow {
    const HEADER: &'static [&'static str] = &[
        "episode",
        "env_steps",
        "seed_episode",
        "reward",
        "steps",
        "success",
        "gates_passed",
        "outcome",
        "epsilon",
        "mean_loss",
    ];
}

/// One periodic greedy evaluation (`eval.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// Environment steps of training when it ran.
    pub env_steps: u64,
    /// Gradient updates of training when it ran.
    pub updates: u64,
    /// Episodes evaluated.
    pub episodes: u64,
    /// Greedy success rate.
    pub success_rate: f64,
    /// Mean episode reward.
    pub mean_reward: f64,
    /// Mean gates passed.
    pub mean_gates: f64,
}

impl CsvRow for EvalRow {
    const HEADER: &'static [&'static str] = &[
        "env_steps",
        "updates",
        "episodes",
        "success_rate",
        "mean_reward",
        "mean_gates",
    ];
}

/// An append-only CSV file of rows of one type.
#[derive(Debug)]
pub struct CsvLog<R: CsvRow> {
    path: PathBuf,
    file: File,
    /// The file's length after the last complete row.
    len: u64,
    rows: u64,
    _row: std::marker::PhantomData<R>,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(format!("{}: {e}", path.display()))
}

impl<R: CsvRow> CsvLog<R> {
    /// Creates (or replaces) the file with just the header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut header = R::HEADER.join(",");
        header.push('\n');
        shopfloor_core::io::write_atomic(path, header.as_bytes())?;
        Self::open_append(path, 0)
    }

    /// Reopens an existing file keeping its header and first `keep` rows (dropping any written
    /// after the checkpoint), and returns those rows. An error if it has fewer than `keep`.
    pub fn resume(path: &Path, keep: u64) -> std::io::Result<(Self, Vec<R>)> {
        let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
        let mut lines = text.lines();
        let header = lines.next().unwrap_or_default();
        if header != R::HEADER.join(",") {
            return Err(io_err(
                path,
                "unexpected header (not written by this trainer?)",
            ));
        }
        let kept: Vec<&str> = lines.take(keep as usize).collect();
        if (kept.len() as u64) < keep {
            return Err(io_err(
                path,
                format!(
                    "has {} rows but the checkpoint expects at least {keep}",
                    kept.len()
                ),
            ));
        }
        let mut body = String::with_capacity(text.len());
        body.push_str(header);
        body.push('\n');
        for l in &kept {
            body.push_str(l);
            body.push('\n');
        }
        let mut rows = Vec::with_capacity(kept.len());
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(body.as_bytes());
        for r in rdr.deserialize() {
            rows.push(r.map_err(|e| io_err(path, e))?);
        }
        shopfloor_core::io::write_atomic(path, body.as_bytes())?;
        Ok((Self::open_append(path, keep)?, rows))
    }

    fn open_append(path: &Path, rows: u64) -> std::io::Result<Self> {
        let file = OpenOptions::new().append(true).open(path)?;
        let len = file.metadata()?.len();
        Ok(Self {
            path: path.to_path_buf(),
            file,
            len,
            rows,
            _row: std::marker::PhantomData,
        })
    }

    /// Appends a row with one write. When the write fails (a full disk, a file-size limit) the
    /// file is cut back to its complete rows and the error names the file.
    pub fn append(&mut self, row: &R) -> std::io::Result<()> {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        w.serialize(row).map_err(|e| io_err(&self.path, e))?;
        let bytes = w.into_inner().map_err(|e| io_err(&self.path, e))?;
        if let Err(e) = self.file.write_all(&bytes) {
            let _ = self.file.set_len(self.len);
            return Err(io_err(&self.path, e));
        }
        self.len += bytes.len() as u64;
        self.rows += 1;
        Ok(())
    }

    /// Rows written (including those kept on resume).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(i: u64) -> EvalRow {
        EvalRow {
            env_steps: i * 10,
            updates: i,
            episodes: 5,
            success_rate: 0.2 * i as f64,
            mean_reward: -1.5,
            mean_gates: 0.0,
        }
    }

    #[test]
    fn resume_cuts_rows_after_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("eval.csv");
        let mut log = CsvLog::<EvalRow>::create(&p).unwrap();
        for i in 0..4 {
            log.append(&row(i)).unwrap();
        }
        drop(log);
        let (mut log, rows) = CsvLog::<EvalRow>::resume(&p, 2).unwrap();
        assert_eq!(rows, vec![row(0), row(1)]);
        log.append(&row(9)).unwrap();
        drop(log);
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().count(), 4);
        assert!(text.lines().nth(3).unwrap().starts_with("90,9,"));
        assert!(CsvLog::<EvalRow>::resume(&p, 5).is_err());
    }
}
