//! The part of a clearance grid that stays put from one drawn world to the next: the floor's
//! edges and every solid but the gates' posts. The worlds a scenario draws for its episodes
//! (gates and start jittered on a fixed map) share it, so it is measured once per thread and
//! reused; only the posts are measured anew for each world. On a 30 x 50 m ROS map that is most
//! of a reset's cost grid.
//!
//! Reuse is exact: a cell's clearance is the minimum of its distances to the edges and to each
//! solid, and a minimum does not depend on the order its terms are taken in.

use std::cell::RefCell;
use std::rc::Rc;

use crate::floor_map::{FloorMap, SolidKind};
use crate::geometry::{Footprint, Vec2};

/// How many fixed layers a thread keeps (the route cost grid and the people's planning grid
/// of a world or two at a time), the least recently used dropped first.
const KEPT: usize = 4;
/// The most cells a thread's layers hold together (32 MB): a layer larger than that (a floor
/// of several square kilometres) is measured for every world rather than kept.
const KEPT_CELLS: usize = 8_000_000;

/// What a fixed layer is measured from: the grid and every solid that is not a post.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LayerKey {
    pub origin: Vec2,
    pub size: Vec2,
    pub resolution: f64,
    pub width: usize,
    pub height: usize,
    pub band: f64,
    pub solids: Vec<Footprint>,
}

impl LayerKey {
    /// The key of `map`'s fixed layer on a grid of this size, measured up to `band`.
    pub fn of(map: &FloorMap, resolution: f64, width: usize, height: usize, band: f64) -> Self {
        Self {
            origin: map.origin,
            size: map.size,
            resolution,
            width,
            height,
            band,
            solids: map
                .solids
                .iter()
                .filter(|s| !is_moved(s.kind))
                .map(|s| s.footprint)
                .collect(),
        }
    }
}

/// Whether a solid of this kind moves between the worlds one scenario draws (the posts,
/// with the gates they belong to).
pub(super) fn is_moved(kind: SolidKind) -> bool {
    matches!(kind, SolidKind::Post { .. })
}

thread_local! {
    static LAYERS: RefCell<Vec<(LayerKey, Rc<Vec<f32>>)>> = const { RefCell::new(Vec::new()) };
}

/// The fixed layer for `key`: this thread's copy when it has one, else `measure`'s (kept).
pub(super) fn layer(key: LayerKey, measure: impl FnOnce(&LayerKey) -> Vec<f32>) -> Rc<Vec<f32>> {
    LAYERS.with(|layers| {
        let mut layers = layers.borrow_mut();
        if let Some(at) = layers.iter().position(|(k, _)| *k == key) {
            let hit = layers.remove(at);
            let values = Rc::clone(&hit.1);
            layers.push(hit);
            return values;
        }
        let values = Rc::new(measure(&key));
        if values.len() > KEPT_CELLS {
            return values;
        }
        let cells = |layers: &[(LayerKey, Rc<Vec<f32>>)]| {
            layers.iter().map(|(_, v)| v.len()).sum::<usize>()
        };
        while !layers.is_empty()
            && (layers.len() >= KEPT || cells(&layers) + values.len() > KEPT_CELLS)
        {
            layers.remove(0);
        }
        layers.push((key, Rc::clone(&values)));
        values
    })
}

/// Drops this thread's fixed layers, so the next grid is measured from scratch (for benches
/// of a first build, and tests that compare the two ways).
pub fn forget_fixed_layers() {
    LAYERS.with(|layers| layers.borrow_mut().clear());
}
