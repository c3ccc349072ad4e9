//! Typed, seedable spaces in the spirit of Gymnasium's: `Discrete`, `Box` and `Dict`, which can
//! sample from a seeded stream and test membership.

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::rng::SimRng;

/// A space of observations or actions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Space {
    /// The integers `0..n`.
    Discrete {
        /// Number of elements.
        n: usize,
    },
    /// A box of `f32` with per-element bounds, row-major with the given shape.
    Box {
        /// Lower bounds, one per element.
        low: Vec<f32>,
        /// Upper bounds, one per element.
        high: Vec<f32>,
        /// Shape; the product equals `low.len()`.
        shape: Vec<usize>,
    },
    /// Named sub-spaces, in a fixed order.
    Dict(Vec<(String, Space)>),
}

/// An element of a [`Space`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Value {
    /// An element of a `Discrete` space.
    Discrete(usize),
    /// An element of a `Box` space (flattened).
    Box(Vec<f32>),
    /// An element of a `Dict` space.
    Dict(Vec<(String, Value)>),
}

impl Space {
    /// A box with the same bounds for every element.
    pub fn uniform_box(low: f32, high: f32, shape: Vec<usize>) -> Self {
        let n = shape.iter().product();
        Space::Box {
            low: vec![low; n],
            high: vec![high; n],
            shape,
        }
    }

    /// Draws a uniform element (boxes need finite bounds).
    pub fn sample(&self, rng: &mut SimRng) -> Value {
        match self {
            Space::Discrete { n } => Value::Discrete(rng.random_range(0..*n)),
            Space::Box { low, high, .. } => Value::Box(
                low.iter()
                    .zip(high)
                    .map(|(&l, &h)| if h > l { rng.random_range(l..=h) } else { l })
                    .collect(),
            ),
            Space::Dict(items) => Value::Dict(
                items
                    .iter()
                    .map(|(k, s)| (k.clone(), s.sample(rng)))
                    .collect(),
            ),
        }
    }

    /// Whether `v` is an element of the space (shape, bounds, no NaN).
    pub fn contains(&self, v: &Value) -> bool {
        match (self, v) {
            (Space::Discrete { n }, Value::Discrete(i)) => i < n,
            (Space::Box { low, high, .. }, Value::Box(x)) => {
                x.len() == low.len()
                    && x.iter()
                        .zip(low.iter().zip(high))
                        .all(|(&v, (&l, &h))| v >= l && v <= h)
            }
            (Space::Dict(items), Value::Dict(values)) => {
                items.len() == values.len()
                    && items
                        .iter()
                        .zip(values)
                        .all(|((k, s), (kv, v))| k == kv && s.contains(v))
            }
            _ => false,
        }
    }

    /// The first element outside its bounds, as `(index, value, low, high)` (boxes only).
    pub fn first_violation(&self, x: &[f32]) -> Option<(usize, f32, f32, f32)> {
        match self {
            Space::Box { low, high, .. } => x
                .iter()
                .zip(low.iter().zip(high))
                .enumerate()
                .find(|(_, (v, (l, h)))| !(**v >= **l && **v <= **h))
                .map(|(i, (v, (l, h)))| (i, *v, *l, *h)),
            _ => None,
        }
    }

    /// Number of scalar elements (1 for `Discrete`).
    pub fn flat_len(&self) -> usize {
        match self {
            Space::Discrete { .. } => 1,
            Space::Box { low, .. } => low.len(),
            Space::Dict(items) => items.iter().map(|(_, s)| s.flat_len()).sum(),
        }
    }

    /// The sub-space named `key` of a `Dict`.
    pub fn get(&self, key: &str) -> Option<&Space> {
        match self {
            Space::Dict(items) => items.iter().find(|(k, _)| k == key).map(|(_, s)| s),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::derive_rng;

    #[test]
    fn samples_are_members_and_seeded() {
        let space = Space::Dict(vec![
            ("image".into(), Space::uniform_box(0.0, 1.0, vec![3, 4, 4])),
            ("action".into(), Space::Discrete { n: 3 }),
        ]);
        let mut a = derive_rng(1, 0, "t");
        let mut b = derive_rng(1, 0, "t");
        for _ in 0..50 {
            let v = space.sample(&mut a);
            assert!(space.contains(&v));
            assert_eq!(v, space.sample(&mut b));
        }
        assert!(!space.contains(&Value::Discrete(0)));
        let bx = Space::uniform_box(0.0, 1.0, vec![2]);
        assert!(!bx.contains(&Value::Box(vec![0.5, f32::NAN])));
        assert_eq!(bx.first_violation(&[0.5, 2.0]), Some((1, 2.0, 0.0, 1.0)));
    }
}
