//! The three fusion strategies of the paper (sections 4 and 6.2), over the shared CNN.
//!
//! | strategy | image | vector | head |
//! |---|---|---|---|
//! | `pure` | CNN → 128 | ignored | FC 512 ReLU → 3 |
//! | `late` | CNN → 128 | FC1 64 ReLU | concat 192 → FC 512 ReLU → 3 |
//! | `interactive` | CNN, each conv's channels × multipliers | FC1 64 ReLU → 3 heads (16, 32, 32) | CNN 128 → FC 512 ReLU → 3 |
//!
//! Interactive fusion follows Duanmu et al.'s channel-wise multiplication (the paper's ref. 7):
//! the vector network's outputs multiply the conv feature maps, channel by channel, at every
//! conv layer. The multipliers are `1 + tanh(z)`, in `(0, 2)` and centred on 1, so a fresh
//! network starts near the plain CNN and the vector can switch channels off or double them.
//! Late fusion also runs without an image (FC1 → FC 512 → 3); pure and interactive fusion
//! need one.

use candle_core::Tensor;

use super::{Cnn, Dense, Mode, NetError, NetInput, NetSpec, QNetwork};
use crate::ops::Activation;
use crate::params::ParamBuilder;

fn need_image(spec: &NetSpec) -> Result<[usize; 3], NetError> {
    spec.image.ok_or_else(|| NetError::MissingImage {
        fusion: spec.fusion.clone(),
    })
}

fn image(input: &NetInput) -> candle_core::Result<&Tensor> {
    input
        .image
        .as_ref()
        .ok_or_else(|| candle_core::Error::Msg("this network needs an image input".into()))
}

fn vector(input: &NetInput) -> candle_core::Result<&Tensor> {
    input
        .vector
        .as_ref()
        .ok_or_else(|| candle_core::Error::Msg("this network needs a vector input".into()))
}

/// Camera only: CNN → FC 512 ReLU → Q.
#[derive(Debug)]
pub struct Pure {
    cnn: Cnn,
    f1: Dense,
    out: Dense,
}

impl Pure {
    /// Builds the network (`cnn.*`, `f1`, `out`).
    pub fn new(spec: &NetSpec, b: &mut ParamBuilder) -> Result<Self, NetError> {
        let img = need_image(spec)?;
        let cnn = Cnn::new(&mut b.pp("cnn"), img)?;
        let f = cnn.geometry().features();
        Ok(Self {
            f1: Dense::new(&mut b.pp("f1"), f, spec.layers.hidden)?,
            out: Dense::new(&mut b.pp("out"), spec.layers.hidden, spec.actions)?,
            cnn,
        })
    }
}

impl QNetwork for Pure {
    fn forward(&self, input: &NetInput, mode: Mode) -> candle_core::Result<Tensor> {
        let x = self
            .cnn
            .forward(image(input)?, input.batch, [None; 3], mode)?;
        let h = self.f1.forward(&x, Activation::Relu, mode)?;
        self.out.forward(&h, Activation::Identity, mode)
    }
}

/// Modified late fusion: CNN features concatenated with FC1(vector) → FC 512 ReLU → Q.
#[derive(Debug)]
pub struct Late {
    cnn: Option<Cnn>,
    fv: Option<Dense>,
    f1: Dense,
    out: Dense,
}

impl Late {
    /// Builds the network (`cnn.*` if there is an image, `fv` if there is a vector, `f1`, `out`).
    pub fn new(spec: &NetSpec, b: &mut ParamBuilder) -> Result<Self, NetError> {
        let cnn = match spec.image {
            Some(img) => Some(Cnn::new(&mut b.pp("cnn"), img)?),
            None => None,
        };
        let fv = if spec.vector_len > 0 {
            Some(Dense::new(
                &mut b.pp("fv"),
                spec.vector_len,
                spec.layers.vector_hidden,
            )?)
        } else {
            None
        };
        let width = cnn.as_ref().map_or(0, |c| c.geometry().features())
            + fv.as_ref().map_or(0, |_| spec.layers.vector_hidden);
        if width == 0 {
            return Err(NetError::Build(
                "late fusion needs an image or a non-empty vector".into(),
            ));
        }
        Ok(Self {
            cnn,
            fv,
            f1: Dense::new(&mut b.pp("f1"), width, spec.layers.hidden)?,
            out: Dense::new(&mut b.pp("out"), spec.layers.hidden, spec.actions)?,
        })
    }
}

impl QNetwork for Late {
    fn forward(&self, input: &NetInput, mode: Mode) -> candle_core::Result<Tensor> {
        let mut parts = Vec::with_capacity(2);
        if let Some(cnn) = &self.cnn {
            parts.push(cnn.forward(image(input)?, input.batch, [None; 3], mode)?);
        }
        if let Some(fv) = &self.fv {
            parts.push(fv.forward(vector(input)?, Activation::Relu, mode)?);
        }
        let x = if parts.len() == 1 {
            parts.pop().expect("one part")
        } else {
            Tensor::cat(&parts, 1)?
        };
        let h = self.f1.forward(&x, Activation::Relu, mode)?;
        self.out.forward(&h, Activation::Identity, mode)
    }
}

/// Interactive fusion: FC(vector) gives channel multipliers for every conv layer, then
/// CNN features → FC 512 ReLU → Q.
#[derive(Debug)]
pub struct Interactive {
    cnn: Cnn,
    fv: Dense,
    heads: [Dense; 3],
    f1: Dense,
    out: Dense,
}

impl Interactive {
    /// Builds the network (`cnn.*`, `fv`, `m1`..`m3`, `f1`, `out`).
    pub fn new(spec: &NetSpec, b: &mut ParamBuilder) -> Result<Self, NetError> {
        let img = need_image(spec)?;
        if spec.vector_len == 0 {
            return Err(NetError::MissingVector {
                fusion: spec.fusion.clone(),
            });
        }
        let cnn = Cnn::new(&mut b.pp("cnn"), img)?;
        let vh = spec.layers.vector_hidden;
        let fv = Dense::new(&mut b.pp("fv"), spec.vector_len, vh)?;
        let [c1, c2, c3] = cnn.channels();
        let heads = [
            Dense::new(&mut b.pp("m1"), vh, c1)?,
            Dense::new(&mut b.pp("m2"), vh, c2)?,
            Dense::new(&mut b.pp("m3"), vh, c3)?,
        ];
        let f = cnn.geometry().features();
        Ok(Self {
            f1: Dense::new(&mut b.pp("f1"), f, spec.layers.hidden)?,
            out: Dense::new(&mut b.pp("out"), spec.layers.hidden, spec.actions)?,
            cnn,
            fv,
            heads,
        })
    }
}

impl QNetwork for Interactive {
    fn forward(&self, input: &NetInput, mode: Mode) -> candle_core::Result<Tensor> {
        let v = self.fv.forward(vector(input)?, Activation::Relu, mode)?;
        let mut m = Vec::with_capacity(3);
        for head in &self.heads {
            m.push((head.forward(&v, Activation::Identity, mode)?.tanh()? + 1.0)?);
        }
        let x = self.cnn.forward(
            image(input)?,
            input.batch,
            [Some(&m[0]), Some(&m[1]), Some(&m[2])],
            mode,
        )?;
        let h = self.f1.forward(&x, Activation::Relu, mode)?;
        self.out.forward(&h, Activation::Identity, mode)
    }
}
