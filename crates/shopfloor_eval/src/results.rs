//! Episode rows and `episodes.csv`: one row per episode with its replay key, outcome, reward,
//! steps, gates passed, path length, collisions by kind and side, the experiment's metric
//! columns and an `extra` column with every other metric (`name=value;...`).
//!
//! Numbers are written in Rust's shortest round-trip form, so parsing a row and writing it
//! again gives the same bytes, which keeps merged and resumed files identical to one run's.
//! Rows are appended and flushed one by one; [`open_append`] resumes a file left by a killed run
//! (a partial last line is cut off).

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

use shopfloor_core::components::{CollisionKind, ContactSide};
use shopfloor_core::episode::EpisodeResult;

use crate::error::EvalError;
use crate::key::ReplayKey;

/// The columns every `episodes.csv` starts with.
pub const FIXED_COLUMNS: &[&str] = &[
    "key",
    "arm",
    "seed",
    "episode",
    "outcome",
    "success",
    "reward",
    "steps",
    "gates_passed",
    "path_length",
    "collision_wall",
    "collision_obstacle",
    "collision_post",
    "collision_person",
    "collision_side",
];

/// Metric columns written when an experiment names none: the people and safety metrics
/// (absent metrics leave the cell empty).
pub const DEFAULT_METRICS: &[&str] = &[
    "people.min_distance",
    "people.min_ttc_s",
    "people.intimate_intrusions",
    "people.intimate_time_s",
    "people.personal_intrusions",
    "people.personal_time_s",
    "collision.person.robot_at_fault",
    "collision.person.person_at_fault",
    "safety.interventions",
    "safety.false_brakes",
    "safety.braking_time_s",
    "localization.rmse",
];

/// The header of `episodes.csv` for a list of metric columns.
pub fn columns(metrics: &[String]) -> Vec<String> {
    FIXED_COLUMNS
        .iter()
        .map(|s| s.to_string())
        .chain(metrics.iter().cloned())
        .chain(std::iter::once("extra".to_string()))
        .collect()
}

/// One episode's results.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The replay key (arm, seed and episode are in it).
    pub key: ReplayKey,
    /// `Outcome::label()`: `success`, `collision_wall`, `miss_outside`, `timeout`, ...
    pub outcome: String,
    /// Whether every gate was passed in order.
    pub success: bool,
    /// Sum of rewards.
    pub reward: f64,
    /// Control steps.
    pub steps: u32,
    /// Gates passed in order.
    pub gates_passed: usize,
    /// Path length, metres.
    pub path_length: f64,
    /// What the robot hit, if it did.
    pub collision: Option<CollisionKind>,
    /// Which side of the robot the contact was on.
    pub collision_side: Option<ContactSide>,
    /// Every plugin metric, by name.
    pub metrics: BTreeMap<String, f64>,
}

fn side_name(s: ContactSide) -> &'static str {
    match s {
        ContactSide::Front => "front",
        ContactSide::Side => "side",
        ContactSide::Rear => "rear",
    }
}

fn num(x: f64) -> String {
    format!("{x}")
}

impl Row {
    /// The row of a finished episode.
    pub fn from_result(key: ReplayKey, r: &EpisodeResult) -> Self {
        Row {
            key,
            outcome: r.outcome.label(),
            success: r.success(),
            reward: r.reward,
            steps: r.steps,
            gates_passed: r.gates_passed,
            path_length: r.path_length,
            collision: r.collision.map(|c| c.kind),
            collision_side: r.collision.map(|c| c.side),
            metrics: r.metrics.clone(),
        }
    }

    /// Whether the episode failed (collision, missed gate or timeout).
    pub fn failed(&self) -> bool {
        !self.success
    }

    /// The CSV cells for the given metric columns (see [`columns`]).
    pub fn to_record(&self, metrics: &[String]) -> Vec<String> {
        let mut out = vec![
            self.key.to_string(),
            self.key.arm.clone(),
            self.key.seed.to_string(),
            self.key.episode.to_string(),
            self.outcome.clone(),
            u8::from(self.success).to_string(),
            num(self.reward),
            self.steps.to_string(),
            self.gates_passed.to_string(),
            num(self.path_length),
        ];
        for kind in CollisionKind::ALL {
            out.push(u8::from(self.collision == Some(kind)).to_string());
        }
        out.push(self.collision_side.map(side_name).unwrap_or("").to_string());
        for m in metrics {
            out.push(self.metrics.get(m).map(|v| num(*v)).unwrap_or_default());
        }
        let extra: Vec<String> = self
            .metrics
            .iter()
            .filter(|(k, _)| !metrics.contains(k))
            .map(|(k, v)| format!("{k}={}", num(*v)))
            .collect();
        out.push(extra.join(";"));
        out
    }

    /// Parses CSV cells written by [`to_record`](Self::to_record) with the same metric columns.
    pub fn from_record(cells: &csv::StringRecord, metrics: &[String]) -> Result<Self, RowError> {
        let expected = FIXED_COLUMNS.len() + metrics.len() + 1;
        if cells.len() != expected {
            return Err(RowError::Cells {
                found: cells.len(),
                expected,
            });
        }
        let cell = |i: usize| cells.get(i).unwrap_or("");
        fn parse<T: std::str::FromStr>(s: &str, what: &str) -> Result<T, RowError> {
            s.parse().map_err(|_| RowError::Value {
                column: what.to_string(),
                value: s.to_string(),
            })
        }
        let key: ReplayKey = cell(0)
            .parse()
            .map_err(|e: EvalError| RowError::Key(e.to_string()))?;
        if cell(1) != key.arm
            || cell(2) != key.seed.to_string()
            || cell(3) != key.episode.to_string()
        {
            return Err(RowError::KeyMismatch(key.to_string()));
        }
        let flag = |i: usize, what: &str| match cell(i) {
            "0" => Ok(false),
            "1" => Ok(true),
            s => Err(RowError::NotFlag {
                column: what.to_string(),
                value: s.to_string(),
            }),
        };
        let mut collision = None;
        for (j, kind) in CollisionKind::ALL.into_iter().enumerate() {
            if flag(10 + j, FIXED_COLUMNS[10 + j])? {
                collision = Some(kind);
            }
        }
        let collision_side = match cell(14) {
            "" => None,
            "front" => Some(ContactSide::Front),
            "side" => Some(ContactSide::Side),
            "rear" => Some(ContactSide::Rear),
            s => return Err(RowError::Side(s.to_string())),
        };
        let mut values = BTreeMap::new();
        for (j, m) in metrics.iter().enumerate() {
            let c = cell(FIXED_COLUMNS.len() + j);
            if !c.is_empty() {
                values.insert(m.clone(), parse::<f64>(c, m)?);
            }
        }
        let extra = cell(expected - 1);
        if !extra.is_empty() {
            for item in extra.split(';') {
                let (k, v) = item
                    .split_once('=')
                    .ok_or_else(|| RowError::Extra(item.to_string()))?;
                values.insert(k.to_string(), parse::<f64>(v, k)?);
            }
        }
        Ok(Row {
            key,
            outcome: cell(4).to_string(),
            success: flag(5, "success")?,
            reward: parse(cell(6), "reward")?,
            steps: parse(cell(7), "steps")?,
            gates_passed: parse(cell(8), "gates_passed")?,
            path_length: parse(cell(9), "path_length")?,
            collision,
            collision_side,
            metrics: values,
        })
    }
}

/// Reads every row of an `episodes.csv` written with these metric columns.
pub fn read_rows(path: &Path, metrics: &[String]) -> Result<Vec<Row>, EvalError> {
    let file = File::open(path).map_err(|e| EvalError::io(path, "cannot read results", e))?;
    parse_rows(file, path, metrics)
}

fn parse_rows(reader: impl Read, path: &Path, metrics: &[String]) -> Result<Vec<Row>, EvalError> {
    let header = columns(metrics);
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(reader);
    let got: Vec<String> = r
        .headers()
        .map_err(|e| EvalError::results(path, format!("cannot read the header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    if got != header {
        return Err(EvalError::results(
            path,
            format!(
                "the header does not match this experiment's columns\n  found:    {}\n  expected: {}",
                got.join(","),
                header.join(",")
            ),
        ));
    }
    let mut rows = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| EvalError::results(path, format!("line {}: {e}", i + 2)))?;
        rows.push(
            Row::from_record(&rec, metrics)
                .map_err(|m| EvalError::results(path, format!("line {}: {m}", i + 2)))?,
        );
    }
    Ok(rows)
}

/// Why a line of `episodes.csv` is not a row of this experiment.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RowError {
    /// The line has another number of cells than the header.
    #[error("{found} cells, expected {expected}")]
    Cells {
        /// Cells on the line.
        found: usize,
        /// Cells the header has.
        expected: usize,
    },
    /// The replay key does not parse.
    #[error("{0}")]
    Key(String),
    /// The arm, seed or episode cells disagree with the key.
    #[error("arm, seed and episode do not match the key {0}")]
    KeyMismatch(String),
    /// A yes/no column holds something else.
    #[error("{column}: `{value}` is not 0 or 1")]
    NotFlag {
        /// The column.
        column: String,
        /// What it holds.
        value: String,
    },
    /// `collision_side` holds something else.
    #[error("collision_side: `{0}` is not front, side or rear")]
    Side(String),
    /// A numeric column holds something else.
    #[error("{column}: `{value}` is not a valid value")]
    Value {
        /// The column.
        column: String,
        /// What it holds.
        value: String,
    },
    /// An item of the `extra` column is not `name=value`.
    #[error("extra: `{0}` is not name=value")]
    Extra(String),
}

/// Appends rows to `episodes.csv`, each with one write to the operating system.
pub struct CsvAppender {
    file: File,
    /// The file's length after the last complete row.
    len: u64,
    metrics: Vec<String>,
}

impl CsvAppender {
    /// Writes one row. When the write fails (a full disk, a file-size limit) the file is cut
    /// back to its complete rows, so it never ends in a torn one.
    pub fn append(&mut self, row: &Row) -> std::io::Result<()> {
        let bytes = record_bytes(&row.to_record(&self.metrics))?;
        if let Err(e) = self.file.write_all(&bytes) {
            let _ = self.file.set_len(self.len);
            return Err(e);
        }
        self.len += bytes.len() as u64;
        Ok(())
    }
}

/// One CSV line.
fn record_bytes(cells: &[String]) -> std::io::Result<Vec<u8>> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(cells)?;
    w.into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))
}

/// Writes a whole `episodes.csv` (atomically) from rows.
pub fn write_rows(path: &Path, metrics: &[String], rows: &[Row]) -> Result<(), EvalError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| EvalError::results(path, e.to_string());
    w.write_record(columns(metrics)).map_err(io)?;
    for row in rows {
        w.write_record(row.to_record(metrics)).map_err(io)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| EvalError::results(path, e.to_string()))?;
    shopfloor_core::io::write_atomic(path, &bytes).map_err(|e| EvalError::io(path, "writing", e))
}

/// Opens `episodes.csv` for appending: a new file gets the header; an existing one (from a run
/// that was interrupted) loses a partial last line and its complete rows are returned.
pub fn open_append(path: &Path, metrics: &[String]) -> Result<(Vec<Row>, CsvAppender), EvalError> {
    let mut file = OpenOptions::new()
        .read(true)
        .append(true)
        .create(true)
        .open(path)
        .map_err(|e| EvalError::io(path, "cannot read results", e))?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes)
        .map_err(|e| EvalError::io(path, "cannot read results", e))?;
    let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    if complete < bytes.len() {
        tracing::info!(
            "{}: dropping a partial last line of {} bytes",
            path.display(),
            bytes.len() - complete
        );
        file.set_len(complete as u64)
            .map_err(|e| EvalError::io(path, "truncating", e))?;
        bytes.truncate(complete);
    }
    file.seek(SeekFrom::End(0))
        .map_err(|e| EvalError::io(path, "seeking", e))?;
    let rows = if bytes.is_empty() {
        let header =
            record_bytes(&columns(metrics)).map_err(|e| EvalError::results(path, e.to_string()))?;
        if let Err(e) = file.write_all(&header) {
            let _ = file.set_len(0);
            return Err(EvalError::io(path, "writing", e));
        }
        bytes = header;
        Vec::new()
    } else {
        parse_rows(bytes.as_slice(), path, metrics)?
    };
    Ok((
        rows,
        CsvAppender {
            file,
            len: bytes.len() as u64,
            metrics: metrics.to_vec(),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(seed: u64) -> Row {
        let mut metrics = BTreeMap::new();
        metrics.insert("people.min_distance".to_string(), 0.1 + 0.2);
        metrics.insert("custom.thing".to_string(), -1.5e-9);
        metrics.insert("people.min_ttc_s".to_string(), f64::INFINITY);
        Row {
            key: ReplayKey {
                scenario_hash: "0123456789abcdef".into(),
                arm: "a".into(),
                seed,
                episode: 2,
                version: "0.1.0".into(),
            },
            outcome: "collision_person".into(),
            success: false,
            reward: 24.750000000000004,
            steps: 120,
            gates_passed: 2,
            path_length: 1.0 / 3.0,
            collision: Some(CollisionKind::Person),
            collision_side: Some(ContactSide::Rear),
            metrics,
        }
    }

    fn metric_cols() -> Vec<String> {
        vec![
            "people.min_distance".into(),
            "people.min_ttc_s".into(),
            "safety.interventions".into(),
        ]
    }

    #[test]
    fn record_round_trip_is_exact() {
        let r = row(3);
        let cells = csv::StringRecord::from(r.to_record(&metric_cols()));
        let back = Row::from_record(&cells, &metric_cols()).unwrap();
        assert_eq!(back, r);
        assert_eq!(back.to_record(&metric_cols()), r.to_record(&metric_cols()));
        assert_eq!(
            cells.get(cells.len() - 1),
            Some("custom.thing=-0.0000000015")
        );
    }

    /// A damaged line names the column and what it holds.
    #[test]
    fn damaged_cells_name_their_column() {
        let m = metric_cols();
        let good = row(3).to_record(&m);
        let with = |i: usize, v: &str| {
            let mut cells = good.clone();
            cells[i] = v.to_string();
            Row::from_record(&csv::StringRecord::from(cells), &m).unwrap_err()
        };
        assert_eq!(
            with(5, "yes"),
            RowError::NotFlag {
                column: "success".into(),
                value: "yes".into()
            }
        );
        assert_eq!(with(14, "top"), RowError::Side("top".into()));
        assert_eq!(
            with(7, "many"),
            RowError::Value {
                column: "steps".into(),
                value: "many".into()
            }
        );
        assert!(matches!(with(2, "99"), RowError::KeyMismatch(_)));
        let last = good.len() - 1;
        assert_eq!(with(last, "oops"), RowError::Extra("oops".into()));
        let short = csv::StringRecord::from(good[..3].to_vec());
        assert!(matches!(
            Row::from_record(&short, &m),
            Err(RowError::Cells { found: 3, .. })
        ));
    }

    #[test]
    fn append_resumes_after_a_partial_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.csv");
        let m = metric_cols();
        {
            let (rows, mut w) = open_append(&path, &m).unwrap();
            assert!(rows.is_empty());
            w.append(&row(0)).unwrap();
            w.append(&row(1)).unwrap();
        }
        // A kill in the middle of a row leaves a partial line.
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("sf1:0123456789abcdef:a:2:2:0.1.0,a,2,2,collis");
        std::fs::write(&path, &text).unwrap();
        let (rows, mut w) = open_append(&path, &m).unwrap();
        assert_eq!(rows, vec![row(0), row(1)]);
        w.append(&row(2)).unwrap();
        drop(w);
        assert_eq!(read_rows(&path, &m).unwrap(), vec![row(0), row(1), row(2)]);
        // The same rows written in one go give the same bytes.
        let whole = dir.path().join("whole.csv");
        write_rows(&whole, &m, &[row(0), row(1), row(2)]).unwrap();
        assert_eq!(
            std::fs::read(&whole).unwrap(),
            std::fs::read(&path).unwrap()
        );
    }

    #[test]
    fn a_foreign_header_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.csv");
        std::fs::write(&path, "a,b\n1,2\n").unwrap();
        let e = open_append(&path, &metric_cols())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("header does not match"), "{e}");
        std::fs::write(
            &path,
            format!("{}\nnot,a,row\n", columns(&metric_cols()).join(",")),
        )
        .unwrap();
        let e = read_rows(&path, &metric_cols()).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
    }
}
