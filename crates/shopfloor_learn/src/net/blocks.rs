//! The building blocks of every fusion strategy: a dense layer and the shared CNN of paper
//! Table 1 (conv 16@5×5/5, conv 32@3×3/2, conv 32@2×2/2, each followed by ReLU).
//!
//! The CNN has two forward paths over the same `Var`s:
//! - **fast**: activations are row-major NHWC matrices `(B·H·W, C)` and no convolution op runs.
//!   conv1 (stride = kernel) is one matmul of the patch matrix; conv2 and conv3 gather their
//!   receptive fields with one `index_select` of rows (each row all channels of one pixel),
//!   reshape to `(B·H'·W', k·k·C)` and matmul. Each matmul is a fused [`lin_act`]. The output
//!   is flattened in NCHW order, as the stock path does.
//! - **reference**: candle's `conv2d` on `(B, C, H, W)` plus `broadcast_add` and `relu`.
//!
//! candle 0.11's CPU convolution backward computes a `conv_transpose2d` for every input gradient
//! (6 ms for the image alone, which nobody needs) and a dilated conv for the kernel gradient
//! that computes 81 outputs to keep 25; the fast path avoids both (see
//! `docs/learning.md`, "Performance").

use std::collections::HashMap;
use std::sync::Mutex;

use candle_core::{Device, Tensor, Var};
use serde::{Deserialize, Serialize};

use super::{Mode, NetError, param};
use crate::ops::{Activation, lin_act, lin_act_reference};
use crate::params::ParamBuilder;

/// Paper Table 1: `(filters, kernel, stride)` of the three conv layers.
pub const TABLE1: [(usize, usize, usize); 3] = [(16, 5, 5), (32, 3, 2), (32, 2, 2)];

/// Sizes of one conv layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConvShape {
    /// Input channels.
    pub cin: usize,
    /// Output channels.
    pub cout: usize,
    /// Square kernel size.
    pub k: usize,
    /// Stride.
    pub stride: usize,
    /// Input height.
    pub in_h: usize,
    /// Input width.
    pub in_w: usize,
    /// Output height.
    pub out_h: usize,
    /// Output width.
    pub out_w: usize,
}

/// The conv stack's sizes for one image shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CnnGeometry {
    /// `[C, H, W]` of the input image stack.
    pub input: [usize; 3],
    /// The three layers.
    pub layers: [ConvShape; 3],
}

impl CnnGeometry {
    /// Table 1's stack for an input of `[C, H, W]`.
    pub fn table1(input: [usize; 3]) -> Result<Self, NetError> {
        let [c, h, w] = input;
        if c == 0 {
            return Err(NetError::Build("the image stack has no frames".into()));
        }
        let mut cin = c;
        let (mut ih, mut iw) = (h, w);
        let mut layers = Vec::with_capacity(3);
        for (i, &(cout, k, stride)) in TABLE1.iter().enumerate() {
            if ih < k || iw < k {
                return Err(NetError::Build(format!(
                    "a {h}x{w} image is too small for the CNN of paper Table 1: conv{} ({k}x{k}) \
                     gets a {ih}x{iw} input (64x64 gives 12x12, 5x5, 2x2)",
                    i + 1
                )));
            }
            let (oh, ow) = ((ih - k) / stride + 1, (iw - k) / stride + 1);
            layers.push(ConvShape {
                cin,
                cout,
                k,
                stride,
                in_h: ih,
                in_w: iw,
                out_h: oh,
                out_w: ow,
            });
            cin = cout;
            (ih, iw) = (oh, ow);
        }
        Ok(Self {
            input,
            layers: [layers[0], layers[1], layers[2]],
        })
    }

    /// conv1 cells per image (`P`, 144 for 64×64).
    pub fn patches(&self) -> usize {
        self.layers[0].out_h * self.layers[0].out_w
    }

    /// Values per conv1 cell (`C · k · k`, 75 for three frames).
    pub fn patch_len(&self) -> usize {
        let l = self.layers[0];
        l.cin * l.k * l.k
    }

    /// Length of the flattened feature vector (128 for 64×64).
    pub fn features(&self) -> usize {
        let l = self.layers[2];
        l.cout * l.out_h * l.out_w
    }
}

/// A dense layer `y = act(x · Wᵀ + b)`, `W (out, in)`.
#[derive(Debug, Clone)]
pub struct Dense {
    /// Weight `(out, in)`.
    pub weight: Var,
    /// Bias `(out)`.
    pub bias: Var,
}

impl Dense {
    /// A layer `inputs -> outputs` named by `b`'s prefix, with PyTorch's default initialisation.
    pub fn new(b: &mut ParamBuilder, inputs: usize, outputs: usize) -> Result<Self, NetError> {
        let (weight, bias) = b.weight_and_bias(&[outputs, inputs], inputs)?;
        Ok(Self { weight, bias })
    }

    /// Applies the layer to `x (N, in)`.
    pub fn forward(&self, x: &Tensor, act: Activation, mode: Mode) -> candle_core::Result<Tensor> {
        let (w, b) = (param(&self.weight, mode), param(&self.bias, mode));
        if mode.reference {
            lin_act_reference(x, &w, &b, act)
        } else {
            lin_act(x, &w, &b, act)
        }
    }
}

/// The shared CNN of paper Table 1.
#[derive(Debug)]
pub struct Cnn {
    geometry: CnnGeometry,
    convs: [(Var, Var); 3],
    /// Row indices of the im2col gathers of conv2 and conv3, by batch size.
    gathers: Mutex<HashMap<usize, [Tensor; 2]>>,
}

/// Channel-wise multipliers for the three conv outputs, each `(B, channels)`.
pub type ChannelMultipliers<'a> = [Option<&'a Tensor>; 3];

impl Cnn {
    /// The CNN for images of `[C, H, W]`; parameters `c1`, `c2`, `c3` under `b`'s prefix.
    pub fn new(b: &mut ParamBuilder, image: [usize; 3]) -> Result<Self, NetError> {
        let geometry = CnnGeometry::table1(image)?;
        let mut convs = Vec::with_capacity(3);
        for (i, l) in geometry.layers.iter().enumerate() {
            let mut lb = b.pp(&format!("c{}", i + 1));
            convs.push(lb.weight_and_bias(&[l.cout, l.cin, l.k, l.k], l.cin * l.k * l.k)?);
        }
        let convs = [convs[0].clone(), convs[1].clone(), convs[2].clone()];
        Ok(Self {
            geometry,
            convs,
            gathers: Mutex::new(HashMap::new()),
        })
    }

    /// The sizes.
    pub fn geometry(&self) -> &CnnGeometry {
        &self.geometry
    }

    /// Output channels of each conv layer (the multiplier widths for interactive fusion).
    pub fn channels(&self) -> [usize; 3] {
        self.geometry.layers.map(|l| l.cout)
    }

    /// Flattened features `(B, F)` of an image batch, optionally multiplying each conv layer's
    /// output channels by per-sample factors after its ReLU (interactive fusion).
    pub fn forward(
        &self,
        image: &Tensor,
        batch: usize,
        multipliers: ChannelMultipliers,
        mode: Mode,
    ) -> candle_core::Result<Tensor> {
        if mode.reference {
            self.forward_reference(image, multipliers, mode)
        } else {
            self.forward_fast(image, batch, multipliers, mode)
        }
    }

    fn gather_indices(&self, batch: usize) -> candle_core::Result<[Tensor; 2]> {
        let mut cache = self
            .gathers
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(t) = cache.get(&batch) {
            return Ok(t.clone());
        }
        let mk = |l: &ConvShape| {
            let mut idx = Vec::with_capacity(batch * l.out_h * l.out_w * l.k * l.k);
            for b in 0..batch {
                for oy in 0..l.out_h {
                    for ox in 0..l.out_w {
                        for ky in 0..l.k {
                            for kx in 0..l.k {
                                let y = oy * l.stride + ky;
                                let x = ox * l.stride + kx;
                                idx.push((b * l.in_h * l.in_w + y * l.in_w + x) as u32);
                            }
                        }
                    }
                }
            }
            let n = idx.len();
            Tensor::from_vec(idx, n, &Device::Cpu)
        };
        let t = [mk(&self.geometry.layers[1])?, mk(&self.geometry.layers[2])?];
        if cache.len() > 16 {
            cache.clear();
        }
        cache.insert(batch, t.clone());
        Ok(t)
    }

    fn forward_fast(
        &self,
        patches: &Tensor,
        batch: usize,
        multipliers: ChannelMultipliers,
        mode: Mode,
    ) -> candle_core::Result<Tensor> {
        let g = &self.geometry;
        let expected = (batch * g.patches(), g.patch_len());
        if patches.dims() != [expected.0, expected.1] {
            candle_core::bail!(
                "cnn: fast path expects conv1 patches {:?}, got {:?}",
                expected,
                patches.dims()
            );
        }
        let [gather2, gather3] = self.gather_indices(batch)?;
        let mut h = patches.clone();
        for (i, (l, (w, b))) in g.layers.iter().zip(&self.convs).enumerate() {
            let (w, b) = (param(w, mode), param(b, mode));
            // Kernel (out, in, ky, kx) as a matrix whose columns follow the input's column order:
            // (c, ky, kx) for conv1 patches, (ky, kx, c) for the NHWC gathers.
            let wm = if i == 0 {
                w.reshape((l.cout, l.cin * l.k * l.k))?
            } else {
                w.permute((0, 2, 3, 1))?
                    .reshape((l.cout, l.k * l.k * l.cin))?
            };
            let x = match i {
                0 => h,
                _ => {
                    let idx = if i == 1 { &gather2 } else { &gather3 };
                    h.index_select(idx, 0)?
                        .reshape((batch * l.out_h * l.out_w, l.k * l.k * l.cin))?
                }
            };
            h = lin_act(&x, &wm, &b, Activation::Relu)?;
            if let Some(m) = multipliers[i] {
                let p = l.out_h * l.out_w;
                h = h
                    .reshape((batch, p, l.cout))?
                    .broadcast_mul(&m.reshape((batch, 1, l.cout))?)?
                    .reshape((batch * p, l.cout))?;
            }
        }
        let l = g.layers[2];
        h.reshape((batch, l.out_h * l.out_w, l.cout))?
            .transpose(1, 2)?
            .reshape((batch, g.features()))
    }

    fn forward_reference(
        &self,
        image: &Tensor,
        multipliers: ChannelMultipliers,
        mode: Mode,
    ) -> candle_core::Result<Tensor> {
        let g = &self.geometry;
        let [c, hh, ww] = g.input;
        let (b, c2, h2, w2) = image.dims4()?;
        if (c2, h2, w2) != (c, hh, ww) {
            candle_core::bail!(
                "cnn: expected images (B, {c}, {hh}, {ww}), got {:?}",
                image.dims()
            );
        }
        let mut h = image.clone();
        for (i, (l, (w, bias))) in g.layers.iter().zip(&self.convs).enumerate() {
            let (w, bias) = (param(w, mode), param(bias, mode));
            h = h
                .conv2d(&w, 0, l.stride, 1, 1)?
                .broadcast_add(&bias.reshape((1, l.cout, 1, 1))?)?
                .relu()?;
            if let Some(m) = multipliers[i] {
                h = h.broadcast_mul(&m.reshape((b, l.cout, 1, 1))?)?;
            }
        }
        h.flatten_from(1)
    }
}
