//! # shopfloor_report
//!
//! Results people read: aligned Markdown tables ([`table`]), progress bars ([`progress`]),
//! PNG plots with an embedded font ([`plot`]), and summary statistics with confidence intervals
//! ([`stats`]), paired tests for arms that share seeds ([`paired`]), and top-down pictures of a world ([`topdown`], what Python's
//! `render_mode="rgb_array"` returns).

pub mod paired;
pub mod plot;
pub mod progress;
pub mod stats;
pub mod table;
pub mod topdown;

pub use table::Table;
