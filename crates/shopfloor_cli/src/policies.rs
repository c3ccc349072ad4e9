//! `--policy` specs: `scripted`, `orca`, `orca:perceived`, `dwa`, `dwa:perceived`, `random`, `checkpoint:PATH` (a checkpoint file or a run
//! folder, which means its kept parameters), parsed, printed and loaded by
//! [`shopfloor_eval::PolicySpec`], the same spec experiment arms use.

pub use shopfloor_eval::spec::PolicySpec;
