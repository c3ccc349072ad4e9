//! # shopfloor_report
//!
//! Results people read: aligned Markdown tables ([`table`]), progress bars ([`progress`]),
//! PNG plots with an embedded font ([`plot`]), and summary statistics with confidence intervals
//! ([`stats`]).

pub mod plot;
pub mod progress;
pub mod stats;
pub mod table;

pub use table::Table;
