//! Person detectors: the [`Detector`] trait the arbiter calls every step, the ground-truth
//! [`OracleDetector`] (for ablations and for labelling) and the learned [`CnnDetector`].
//!
//! **What "a person is near" means** (the label of the dataset and the oracle's answer): at
//! least one pixel of the frame is labelled [`PixelLabel::Person`] and its depth (distance along
//! the optical axis) is at most `near_distance`. So a person must be *visible*: one behind a
//! wall, behind the robot or outside the field of view does not count, however close.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock, Weak};

use shopfloor_sensors::{CameraFrame, PixelLabel};

use crate::SafetyError;
use crate::checkpoint::DetectorCheckpoint;
use crate::input::encode_frame;
use crate::model::DetectorNet;

/// Something that estimates, from one camera frame, the probability that a person is near.
pub trait Detector: Send + Sync {
    /// Probability in `[0, 1]` that a person is near in `frame`.
    fn probability(&mut self, frame: &CameraFrame) -> Result<f32, SafetyError>;
    /// A score that grows with the same evidence and does not saturate (a network's logit),
    /// for attributing the evidence to parts of the frame ([`crate::localise`]); by default the
    /// probability.
    fn evidence(&mut self, frame: &CameraFrame) -> Result<f32, SafetyError> {
        self.probability(frame)
    }
    /// A short name for logs and reports (`oracle`, `detector:PATH`).
    fn name(&self) -> String;
}

/// The depth of the nearest visible person pixel, if any person is in view.
pub fn nearest_person_depth(frame: &CameraFrame) -> Option<f32> {
    let person = PixelLabel::Person.to_u8();
    frame
        .label
        .iter()
        .zip(&frame.depth)
        .filter(|(l, _)| **l == person)
        .map(|(_, d)| *d)
        .reduce(f32::min)
}

/// Number of pixels labelled Person with depth at most `near_distance`.
pub fn near_person_pixels(frame: &CameraFrame, near_distance: f64) -> usize {
    let person = PixelLabel::Person.to_u8();
    frame
        .label
        .iter()
        .zip(&frame.depth)
        .filter(|(l, d)| **l == person && f64::from(**d) <= near_distance)
        .count()
}

/// Whether a person is near in `frame` (the ground truth, see the module docs).
pub fn person_near(frame: &CameraFrame, near_distance: f64) -> bool {
    nearest_person_depth(frame).is_some_and(|d| f64::from(d) <= near_distance)
}

/// Ground truth from the frame's pixel labels: probability 1 when a person is near, else 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OracleDetector {
    /// A person counts as near within this depth, metres.
    pub near_distance: f64,
}

impl Detector for OracleDetector {
    fn probability(&mut self, frame: &CameraFrame) -> Result<f32, SafetyError> {
        Ok(if person_near(frame, self.near_distance) {
            1.0
        } else {
            0.0
        })
    }

    fn name(&self) -> String {
        "oracle".into()
    }
}

/// A trained detector network: encodes the frame ([`crate::input`]) and runs the network
/// (batch 1, no gradients). Loaded networks are shared between all detectors of the process
/// that name the same file, so a 300-episode evaluation reads the checkpoint once.
#[derive(Debug, Clone)]
pub struct CnnDetector {
    net: Arc<DetectorNet>,
    path: PathBuf,
    bytes: Vec<u8>,
}

fn cache() -> &'static Mutex<HashMap<PathBuf, Weak<DetectorNet>>> {
    static CACHE: OnceLock<Mutex<HashMap<PathBuf, Weak<DetectorNet>>>> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(HashMap::new()))
}

impl CnnDetector {
    /// Loads (or reuses) the network of the checkpoint at `path`.
    pub fn load(path: &Path) -> Result<Self, SafetyError> {
        let key = std::fs::canonicalize(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                SafetyError::MissingCheckpoint {
                    path: path.to_path_buf(),
                }
            } else {
                SafetyError::Io {
                    path: path.to_path_buf(),
                    source: e,
                }
            }
        })?;
        let mut map = cache()
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let net = match map.get(&key).and_then(Weak::upgrade) {
            Some(net) => net,
            None => {
                let ckpt = DetectorCheckpoint::read(&key)?;
                let net = Arc::new(ckpt.into_net()?);
                map.insert(key, Arc::downgrade(&net));
                net
            }
        };
        Ok(Self {
            net,
            path: path.to_path_buf(),
            bytes: Vec::new(),
        })
    }

    /// Wraps a network already in memory (tests, benches).
    pub fn from_net(net: Arc<DetectorNet>) -> Self {
        Self {
            net,
            path: PathBuf::from("<memory>"),
            bytes: Vec::new(),
        }
    }

    /// The network.
    pub fn net(&self) -> &DetectorNet {
        &self.net
    }

    /// Checks that frames of `width x height` fit the network.
    pub fn check_frame_size(&self, width: u32, height: u32) -> Result<(), SafetyError> {
        let [_, h, w] = self.net.spec().input;
        if (width as usize, height as usize) != (w, h) {
            return Err(SafetyError::Incompatible(format!(
                "detector {} reads {w}x{h} frames, but the camera renders {width}x{height} \
                 (set sensors.camera.width/height to {w}x{h} or train a detector for this camera)",
                self.path.display()
            )));
        }
        Ok(())
    }
}

impl CnnDetector {
    /// Checks `frame`'s size and encodes it into the input buffer.
    fn encode(&mut self, frame: &CameraFrame) -> Result<(), SafetyError> {
        self.check_frame_size(frame.width, frame.height)?;
        encode_frame(frame, self.net.spec().depth_range, &mut self.bytes);
        Ok(())
    }
}

impl Detector for CnnDetector {
    fn probability(&mut self, frame: &CameraFrame) -> Result<f32, SafetyError> {
        self.encode(frame)?;
        Ok(self.net.probabilities(&[&self.bytes])?[0])
    }

    fn evidence(&mut self, frame: &CameraFrame) -> Result<f32, SafetyError> {
        self.encode(frame)?;
        Ok(self.net.logits_of(&[&self.bytes])?[0])
    }

    fn name(&self) -> String {
        format!("detector:{}", self.path.display())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oracle_needs_a_person_pixel_within_range() {
        let mut f = CameraFrame::new(3, 1);
        let mut o = OracleDetector { near_distance: 2.0 };
        assert_eq!(o.probability(&f).unwrap(), 0.0);
        f.label[1] = PixelLabel::Person.to_u8();
        f.depth[1] = 2.5;
        assert_eq!(o.probability(&f).unwrap(), 0.0);
        f.label[2] = PixelLabel::Person.to_u8();
        f.depth[2] = 1.9;
        assert_eq!(o.probability(&f).unwrap(), 1.0);
        assert_eq!(nearest_person_depth(&f), Some(1.9));
        // A wall pixel at 1 m is not a person.
        f.label = vec![PixelLabel::Wall.to_u8(); 3];
        f.depth = vec![1.0; 3];
        assert_eq!(o.probability(&f).unwrap(), 0.0);
    }
}
