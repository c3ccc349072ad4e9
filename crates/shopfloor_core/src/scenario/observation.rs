//! The observation spec: which image and which non-visual readings the policy sees.

use serde::{Deserialize, Serialize};

/// What the policy observes: an optional image stack and a vector of named readings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationSpec {
    /// Include the camera's depth-shaded image stack `[stack, height, width]` (default true).
    #[serde(default = "yes")]
    pub image: bool,
    /// The non-visual readings, concatenated in this order.
    #[serde(default = "default_vector")]
    pub vector: Vec<VectorField>,
    /// Where pose-derived fields come from (default `Gps`: raw fix and integrated gyro).
    #[serde(default)]
    pub pose_source: PoseSource,
}

fn yes() -> bool {
    true
}

/// The default vector: position, heading, yaw rate, wheel speeds, next gate, gate range.
pub fn default_vector() -> Vec<VectorField> {
    vec![
        VectorField::Position,
        VectorField::Heading,
        VectorField::YawRate,
        VectorField::WheelSpeeds,
        VectorField::NextGate,
        VectorField::GateRange,
    ]
}

impl Default for ObservationSpec {
    fn default() -> Self {
        Self {
            image: true,
            vector: default_vector(),
            pose_source: PoseSource::default(),
        }
    }
}

/// One group of readings in the observation vector. Each lies in a documented range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum VectorField {
    /// 2 values: x / floor width and y / floor depth, clamped to `[0, 1]`.
    Position,
    /// 2 values: sin and cos of the heading, `[-1, 1]`.
    Heading,
    /// 1 value: yaw rate / (2 max_speed / axle_length), clamped to `[-1, 1]`.
    YawRate,
    /// 2 values: left and right wheel rim speeds / max_speed, clamped to `[-1, 1]`.
    WheelSpeeds,
    /// `gates + 1` values: one-hot of the next gate's index; the last entry is "all passed".
    NextGate,
    /// 3 values: distance to the next gate's midpoint / floor diagonal (`[0, 1]`), and sin and cos
    /// of its bearing relative to the heading (`[-1, 1]`), from the pose source. Zeros when done.
    GateRange,
    /// 4 values: the pose in the next gate's frame: offset along the gate's forward axis
    /// (negative before it) and across it (toward the right post), each / [`GATE_FRAME_SCALE`]
    /// and clamped to `[-1, 1]`, and sin and cos of the heading relative to the forward axis
    /// (`[-1, 1]`), from the pose source. Zeros when done. Not in the paper: it tells the policy
    /// how the opening is oriented, which distance and bearing alone do not.
    GateFrame,
}

/// Metres per unit of `GateFrame`'s offsets: offsets beyond it read as ±1.
pub const GATE_FRAME_SCALE: f64 = 4.0;

impl VectorField {
    /// How many values the field contributes for a scenario with `gates` gates.
    pub fn len(self, gates: usize) -> usize {
        match self {
            VectorField::Position | VectorField::Heading | VectorField::WheelSpeeds => 2,
            VectorField::YawRate => 1,
            VectorField::NextGate => gates + 1,
            VectorField::GateRange => 3,
            VectorField::GateFrame => 4,
        }
    }

    /// The lower and upper bound of each value of the field, in order.
    pub fn bounds(self, gates: usize) -> Vec<(f32, f32)> {
        match self {
            VectorField::Position => vec![(0.0, 1.0); 2],
            VectorField::NextGate => vec![(0.0, 1.0); gates + 1],
            VectorField::Heading | VectorField::WheelSpeeds => vec![(-1.0, 1.0); 2],
            VectorField::YawRate => vec![(-1.0, 1.0)],
            VectorField::GateRange => vec![(0.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)],
            VectorField::GateFrame => vec![(-1.0, 1.0); 4],
        }
    }
}

/// Source of the pose used for `Position`, `Heading`, `GateRange` and `GateFrame`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PoseSource {
    /// The raw GPS fix and the integrated gyro heading.
    #[default]
    Gps,
    /// The EKF estimate (needs `sensors.estimator.enabled`).
    Estimate,
    /// The ground-truth pose (an ablation: no noise at all).
    Truth,
}
