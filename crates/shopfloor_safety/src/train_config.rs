//! The settings of a detector training run ([`TrainConfig`]) and the row it records per epoch
//! ([`EpochRow`]), shared by the training loop and its resume state.

use serde::{Deserialize, Serialize};

use crate::model::Arch;

/// Training settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// The network.
    pub arch: Arch,
    /// Passes over the training split.
    pub epochs: usize,
    /// Frames per mini-batch.
    pub batch_size: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Units of the hidden FC layer.
    pub hidden: usize,
    /// Seed of the initial parameters and the shuffling.
    pub seed: u64,
    /// Probability threshold for the accuracy figures and the arbiter.
    pub threshold: f32,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            arch: Arch::Cnn,
            epochs: 20,
            batch_size: 64,
            lr: 1e-3,
            hidden: 64,
            seed: 0,
            threshold: 0.5,
        }
    }
}

/// One row of `training.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochRow {
    /// Epoch, from 1.
    pub epoch: usize,
    /// Mean training loss over the epoch's batches.
    pub train_loss: f64,
    /// Training accuracy over the epoch (while it was learning).
    pub train_accuracy: f64,
    /// Validation loss after the epoch.
    pub val_loss: f64,
    /// Validation accuracy after the epoch.
    pub val_accuracy: f64,
}
