//! # shopfloor_nn
//!
//! The network building blocks that the learner (`shopfloor_learn`) and the person detector
//! (`shopfloor_safety`) share, in candle on the CPU:
//!
//! - [`params`]: named parameters in creation order, initialised from a seeded ChaCha stream;
//! - [`ops`]: the custom ops that make an update as fast as PyTorch's (a fused dense layer and
//!   a fused Adam);
//! - [`geometry`]: the sizes of the CNN of paper Table 1 for an image shape;
//! - [`blocks`]: a dense layer and that CNN, with a fast and a reference forward path
//!   ([`Mode`]);
//! - [`encode`]: observation images as quantised conv1 patches;
//! - [`tensor_file`]: the safetensors-plus-JSON container of every checkpoint.
//!
//! ```
//! use shopfloor_nn::{Cnn, Mode, ParamBuilder, ParamStore};
//! let mut store = ParamStore::new();
//! let mut rng = shopfloor_core::rng::derive_rng(7, 0, "example");
//! let cnn = Cnn::new(&mut ParamBuilder::new(&mut store, &mut rng).pp("cnn"), [3, 64, 64]).unwrap();
//! assert_eq!(cnn.geometry().features(), 128);
//! assert_eq!(store.len(), 6);
//! let image = candle_core::Tensor::zeros((1, 3, 64, 64), candle_core::DType::F32, &candle_core::Device::Cpu).unwrap();
//! let reference = Mode { grad: false, reference: true };
//! assert_eq!(cnn.forward(&image, 1, [None; 3], reference).unwrap().dims(), [1, 128]);
//! ```

pub mod blocks;
pub mod encode;
mod error;
pub mod geometry;
pub mod mode;
pub mod ops;
pub mod params;
pub mod tensor_file;

pub use blocks::{ChannelMultipliers, Cnn, Dense};
pub use encode::{ImageEncoder, quantise};
pub use error::NnError;
pub use geometry::{CnnGeometry, ConvShape, TABLE1};
pub use mode::{Mode, param};
pub use params::{ParamBuilder, ParamStore};
