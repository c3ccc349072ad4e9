//! The building blocks of every network (the fusion strategies and the person detector): a dense
//! layer and the shared CNN of paper Table 1 (conv 16@5×5/5, conv 32@3×3/2, conv 32@2×2/2, each
//! followed by ReLU; sizes in [`crate::geometry`]).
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

use crate::NnError;
use crate::geometry::{CnnGeometry, ConvShape};
use crate::mode::{Mode, param};
use crate::ops::{Activation, lin_act, lin_act_reference};
use crate::params::ParamBuilder;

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
    pub fn new(b: &mut ParamBuilder, inputs: usize, outputs: usize) -> Result<Self, NnError> {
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
    pub fn new(b: &mut ParamBuilder, image: [usize; 3]) -> Result<Self, NnError> {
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
