//! Optimal Reciprocal Collision Avoidance (ORCA; van den Berg, Guy, Lin & Manocha,
//! "Reciprocal n-Body Collision Avoidance", ISRR 2011), following the algorithm of their RVO2
//! library: each agent turns every neighbour and every nearby static obstacle into a
//! half-plane of velocities that keeps it collision-free for a time horizon, and takes the
//! permitted velocity closest to its preferred one (a 2-D linear program, falling back to a
//! 3-D one that violates the agent half-planes least when the crowd is too dense).
//!
//! A pure API: [`Agent`]s and [`Obstacles`] in, new velocities out ([`OrcaSolver::step`]).
//! The `orca` pedestrian model (plugin `shopfloor_orca`) and the `orca` robot policy
//! ([`OrcaPolicy`]) are both built on it.
//!
//! ```
//! use shopfloor_core::geometry::Vec2;
//! use shopfloor_crowd::orca::{Agent, Obstacles, OrcaParams, OrcaSolver};
//!
//! let walker = |x: f64, y: f64, dir: f64| Agent {
//!     position: Vec2::new(x, y),
//!     velocity: Vec2::zeros(),
//!     preferred: Vec2::new(dir, 0.0),
//!     radius: 0.25,
//!     max_speed: 1.0,
//!     responsive: true,
//! };
//! let agents = [walker(-2.0, 0.0, 1.0), walker(2.0, 0.05, -1.0)];
//! let mut solver = OrcaSolver::new(OrcaParams::default());
//! let mut v = Vec::new();
//! solver.step(&agents, &Obstacles::new(), 0.1, &mut v);
//! // Walking at each other, both turn aside, to opposite sides, sharing the effort.
//! assert!(v[0].y < 0.0 && v[1].y > 0.0);
//! assert!((v[0].y + v[1].y).abs() < 1e-9);
//! ```

pub mod lines;
pub mod lp;
pub mod obstacles;
pub mod policy;
pub mod solver;

pub use lp::Line;
pub use obstacles::{Disc, Near, Obstacles, Vertex};
pub use policy::{OrcaPolicy, PeopleSource};
pub use solver::{Agent, OrcaParams, OrcaSolver};
