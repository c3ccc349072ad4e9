//! Q-networks: the spec that fixes a network's shape, the [`QNetwork`] trait every fusion
//! strategy implements, its inputs, and [`QNet`], a network together with its parameters.
//!
//! Shapes (`B` the batch, `C, H, W` the image stack, `V` the vector length, `A` the actions):
//! - fast path (training and acting): image as conv1 patches `(B·P, C·5·5)` where `P` is the
//!   number of 5×5 cells (144 for 64×64), vector `(B, V)`, output `(B, A)`;
//! - reference path (stock candle layers, for checks and benches): image `(B, C, H, W)`.
//!
//! Both paths use the same parameters, so a checkpoint written by one loads in the other.

mod fusion;
mod registry;

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};
use shopfloor_nn::NnError;

pub use fusion::{Interactive, Late, Pure};
pub use registry::{FusionBuilder, FusionRegistry};
pub use shopfloor_nn::{Cnn, CnnGeometry, ConvShape, Dense, Mode, TABLE1, param};

use crate::encode::ImageEncoder;
use crate::params::ParamStore;

/// Why a network could not be built or run.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// No strategy of that name in the registry.
    #[error("unknown fusion strategy `{name}` (known: {known})")]
    UnknownFusion {
        /// The name asked for.
        name: String,
        /// The registered names.
        known: String,
    },
    /// The strategy needs a camera image and the observation has none.
    #[error(
        "fusion `{fusion}` needs a camera image, but this observation has none (enable \
         `observation.image` and the camera in the scenario, or use `--fusion late`)"
    )]
    MissingImage {
        /// The strategy.
        fusion: String,
    },
    /// The strategy needs the non-visual vector and the observation has none.
    #[error("fusion `{fusion}` needs a non-visual vector, but the observation vector is empty")]
    MissingVector {
        /// The strategy.
        fusion: String,
    },
    /// Inconsistent shapes or names.
    #[error("{0}")]
    Build(String),
    /// A tensor operation failed.
    #[error("tensor error: {0}")]
    Candle(#[from] candle_core::Error),
}

impl From<NnError> for NetError {
    fn from(e: NnError) -> Self {
        match e {
            NnError::Build(reason) => NetError::Build(reason),
            NnError::Candle(e) => NetError::Candle(e),
        }
    }
}

/// Sizes of the fully connected layers (the convolutions are fixed by paper Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Units of the DDQN-FC hidden layer (paper: 512).
    pub hidden: usize,
    /// Units of FC1, the layer on the non-visual vector (late and interactive fusion).
    pub vector_hidden: usize,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            hidden: 512,
            vector_hidden: 64,
        }
    }
}

/// Everything that fixes a network's parameter shapes; stored in checkpoints.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetSpec {
    /// Fusion strategy name in the registry (`pure`, `late`, `interactive`, or a user's).
    pub fusion: String,
    /// Image stack `[frames, height, width]`, if the observation has one.
    pub image: Option<[usize; 3]>,
    /// Length of the non-visual vector.
    pub vector_len: usize,
    /// Number of discrete actions (Q-values).
    pub actions: usize,
    /// Hidden layer sizes.
    pub layers: NetworkConfig,
}

/// A batch of network inputs.
#[derive(Debug, Clone)]
pub struct NetInput {
    /// Batch size.
    pub batch: usize,
    /// The image: patches `(B·P, C·25)` on the fast path, `(B, C, H, W)` on the reference path.
    pub image: Option<Tensor>,
    /// The vector `(B, V)`, if `V > 0`.
    pub vector: Option<Tensor>,
}

/// A fusion strategy: maps observations to Q-values.
pub trait QNetwork: Send + Sync {
    /// Q-values `(B, actions)` for a batch.
    fn forward(&self, input: &NetInput, mode: Mode) -> candle_core::Result<Tensor>;
}

/// A network with its parameters and spec.
pub struct QNet {
    spec: NetSpec,
    params: ParamStore,
    net: Box<dyn QNetwork>,
    encoder: Option<ImageEncoder>,
}

impl std::fmt::Debug for QNet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QNet")
            .field("spec", &self.spec)
            .field("parameters", &self.params.num_scalars())
            .finish()
    }
}

impl QNet {
    /// Wraps a built network (see [`FusionRegistry::build`]).
    pub fn from_parts(
        spec: NetSpec,
        params: ParamStore,
        net: Box<dyn QNetwork>,
    ) -> Result<Self, NetError> {
        let encoder = match spec.image {
            Some(shape) => Some(ImageEncoder::new(CnnGeometry::table1(shape)?)),
            None => None,
        };
        Ok(Self {
            spec,
            params,
            net,
            encoder,
        })
    }

    /// The spec.
    pub fn spec(&self) -> &NetSpec {
        &self.spec
    }

    /// The parameters.
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// The image encoder (observation image to quantised conv1 patches), if there is an image.
    pub fn encoder(&self) -> Option<&ImageEncoder> {
        self.encoder.as_ref()
    }

    /// Q-values for a prepared batch.
    pub fn forward(&self, input: &NetInput, mode: Mode) -> candle_core::Result<Tensor> {
        self.net.forward(input, mode)
    }

    /// Builds a batch from raw observations (`images[i]` `[C, H, W]` in `[0, 1]`, empty
    /// without an image; `vectors[i]` of length `V`). Images are quantised to 8 bits, exactly as
    /// the replay buffer stores them, so acting and learning see the same inputs.
    pub fn input(
        &self,
        images: &[&[f32]],
        vectors: &[&[f32]],
        reference: bool,
    ) -> Result<NetInput, NetError> {
        let b = vectors.len();
        if images.len() != b && !(images.is_empty() && self.encoder.is_none()) {
            return Err(NetError::Build(format!(
                "{} images for {} vectors",
                images.len(),
                b
            )));
        }
        let image = match &self.encoder {
            None => None,
            Some(enc) => {
                let g = enc.geometry();
                let [c, h, w] = g.input;
                let mut data = Vec::with_capacity(b * c * h * w);
                for img in images {
                    if img.len() != c * h * w {
                        return Err(NetError::Build(format!(
                            "observation image has {} values, the network expects {c}x{h}x{w} = {}",
                            img.len(),
                            c * h * w
                        )));
                    }
                    if reference {
                        enc.quantised_nchw_into(img, &mut data);
                    } else {
                        enc.patches_into(img, &mut data);
                    }
                }
                let t = if reference {
                    Tensor::from_vec(data, (b, c, h, w), &Device::Cpu)?
                } else {
                    Tensor::from_vec(data, (b * g.patches(), g.patch_len()), &Device::Cpu)?
                };
                Some(t)
            }
        };
        let v = self.spec.vector_len;
        let vector = if v == 0 {
            None
        } else {
            let mut data = Vec::with_capacity(b * v);
            for x in vectors {
                if x.len() != v {
                    return Err(NetError::Build(format!(
                        "observation vector has {} values, the network expects {v}",
                        x.len()
                    )));
                }
                data.extend_from_slice(x);
            }
            Some(Tensor::from_vec(data, (b, v), &Device::Cpu)?)
        };
        Ok(NetInput {
            batch: b,
            image,
            vector,
        })
    }

    /// Q-values for raw observations, one row per observation, without gradients.
    pub fn q_values(
        &self,
        images: &[&[f32]],
        vectors: &[&[f32]],
    ) -> Result<Vec<Vec<f32>>, NetError> {
        if vectors.is_empty() {
            return Ok(Vec::new());
        }
        let input = self.input(images, vectors, false)?;
        Ok(self.forward(&input, Mode::INFER)?.to_vec2::<f32>()?)
    }
}

/// Index of the largest value (the first on ties); 0 for an empty slice.
pub fn argmax(q: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in q.iter().enumerate() {
        if *v > q[best] {
            best = i;
        }
    }
    best
}
