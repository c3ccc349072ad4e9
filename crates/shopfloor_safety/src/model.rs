//! The detector networks, in candle on the CPU, with a sigmoid output trained by binary
//! cross-entropy. Both read the frame as conv1 patches (see `shopfloor_nn::encode`):
//! `(B·P, 4·5·5)` with `P = 169` cells for 64×64 frames (zero-padded to 65×65, see
//! [`padded_input`]).
//!
//! - [`Arch::Cnn`] (default, shipped): the CNN of paper Table 1 on four channels (conv
//!   16@5×5/5, 32@3×3/2, 32@2×2/2, ReLU; on the padded 65×65 frame: 13×13, 6×6, 3×3 maps, 288 features), then FC `hidden` ReLU and one
//!   logit. It reuses `shopfloor_nn`'s fast matmul formulation, so batch-1 inference costs
//!   tens of microseconds.
//! - [`Arch::ResNet`]: a ResNet-style option (the paper fine-tuned an ImageNet ResNet-50; no
//!   pretrained weights can be downloaded here, so it is trained from scratch): the same conv1
//!   stem, a residual block of two 3×3 convs (16 channels, padding 1) on the 13×13 map, a
//!   stride-2 3×3 conv to 32 channels, a second residual block on the 7×7 map, global average
//!   pooling, FC `hidden` ReLU and one logit. Its 3×3 convs use candle's stock `conv2d`.
//!
//! Output: logits `(B)`; [`DetectorNet::probabilities`] applies the sigmoid.

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};
use shopfloor_core::rng::derive_rng;
use shopfloor_nn::ops::{Activation, lin_act};
use shopfloor_nn::{Cnn, CnnGeometry, Dense, ImageEncoder, Mode, ParamBuilder, ParamStore, param};

use crate::SafetyError;

/// Which network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arch {
    /// Paper Table 1's CNN + FC + logit.
    #[default]
    Cnn,
    /// Residual blocks on the conv1 stem, global pooling, FC + logit.
    ResNet,
}

impl std::str::FromStr for Arch {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cnn" => Ok(Arch::Cnn),
            "resnet" => Ok(Arch::ResNet),
            _ => Err(format!("unknown detector model `{s}` (known: cnn, resnet)")),
        }
    }
}

impl std::fmt::Display for Arch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Arch::Cnn => "cnn",
            Arch::ResNet => "resnet",
        })
    }
}

/// Everything that fixes a detector's parameter shapes and input encoding; stored in its
/// checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorSpec {
    /// The network.
    pub arch: Arch,
    /// Input `[channels, height, width]` (`[4, 64, 64]`).
    pub input: [usize; 3],
    /// Units of the hidden FC layer.
    pub hidden: usize,
    /// Depth normalisation of the input's D channel, metres (see [`crate::input`]).
    pub depth_range: f64,
}

impl DetectorSpec {
    /// The default spec for a camera of `width x height` and a depth range.
    pub fn new(arch: Arch, width: usize, height: usize, depth_range: f64) -> Self {
        Self {
            arch,
            input: [crate::input::CHANNELS, height, width],
            hidden: 64,
            depth_range,
        }
    }
}

struct ResBody {
    stem: (candle_core::Var, candle_core::Var),
    convs: Vec<(candle_core::Var, candle_core::Var)>,
    stem_hw: (usize, usize),
}

enum Body {
    Cnn(Box<Cnn>),
    ResNet(ResBody),
}

/// A detector network with its parameters.
pub struct DetectorNet {
    spec: DetectorSpec,
    params: ParamStore,
    body: Body,
    fc: Dense,
    out: Dense,
    encoder: ImageEncoder,
}

impl std::fmt::Debug for DetectorNet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DetectorNet")
            .field("spec", &self.spec)
            .field("parameters", &self.params.num_scalars())
            .finish()
    }
}

/// The frame padded with zeros on the right and bottom to whole 5×5 cells, so that conv1
/// (5×5, stride 5) sees every pixel: 64×64 becomes 65×65 (13×13 cells). Without it the last
/// four columns and rows are never seen, and a person at the right edge of the view is missed.
pub fn padded_input(input: [usize; 3]) -> [usize; 3] {
    let k = shopfloor_nn::TABLE1[0].1;
    let up = |x: usize| x.div_ceil(k).saturating_mul(k);
    [input[0], up(input[1]), up(input[2])]
}

/// Residual-block convs of the ResNet option: `(cin, cout, stride)`, in order.
const RES_CONVS: [(usize, usize, usize); 5] = [
    (16, 16, 1),
    (16, 16, 1),
    (16, 32, 2),
    (32, 32, 1),
    (32, 32, 1),
];

impl DetectorNet {
    /// A freshly initialised network (parameters from the ChaCha stream `detector.init` of
    /// `seed`).
    pub fn new(spec: DetectorSpec, seed: u64) -> Result<Self, SafetyError> {
        Self::new_bounded(spec, seed, usize::MAX)
    }

    /// [`new`](Self::new), refusing (before allocating) a network of more than `max_scalars`
    /// parameters: what loading a checkpoint uses, with the scalars the file holds.
    pub fn new_bounded(
        spec: DetectorSpec,
        seed: u64,
        max_scalars: usize,
    ) -> Result<Self, SafetyError> {
        if spec.hidden == 0 {
            return Err(SafetyError::Invalid(
                "the hidden layer needs at least 1 unit".into(),
            ));
        }
        if spec.depth_range.is_nan() || spec.depth_range <= 0.0 {
            return Err(SafetyError::Invalid("depth_range must be positive".into()));
        }
        let padded = padded_input(spec.input);
        let geometry = CnnGeometry::table1(padded)?;
        let mut params = ParamStore::with_limit(max_scalars);
        let mut rng = derive_rng(seed, 0, "detector.init");
        let mut b = ParamBuilder::new(&mut params, &mut rng);
        let (body, features) = match spec.arch {
            Arch::Cnn => {
                let cnn = Cnn::new(&mut b.pp("cnn"), padded)?;
                let f = cnn.geometry().features();
                (Body::Cnn(Box::new(cnn)), f)
            }
            Arch::ResNet => {
                let l = geometry.layers[0];
                let stem = b
                    .pp("stem")
                    .weight_and_bias(&[l.cout, l.cin, l.k, l.k], l.cin * l.k * l.k)?;
                let mut convs = Vec::new();
                for (i, &(cin, cout, _)) in RES_CONVS.iter().enumerate() {
                    convs.push(
                        b.pp(&format!("res{i}"))
                            .weight_and_bias(&[cout, cin, 3, 3], cin * 9)?,
                    );
                }
                let body = ResBody {
                    stem,
                    convs,
                    stem_hw: (l.out_h, l.out_w),
                };
                (Body::ResNet(body), RES_CONVS[4].1)
            }
        };
        let fc = Dense::new(&mut b.pp("fc"), features, spec.hidden)?;
        let out = Dense::new(&mut b.pp("out"), spec.hidden, 1)?;
        Ok(Self {
            encoder: ImageEncoder::new(geometry),
            spec,
            params,
            body,
            fc,
            out,
        })
    }

    /// The spec.
    pub fn spec(&self) -> &DetectorSpec {
        &self.spec
    }

    /// The parameters (named, in creation order).
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// The conv1 patch encoder of the input.
    pub fn encoder(&self) -> &ImageEncoder {
        &self.encoder
    }

    /// Bytes per input frame (`C·H·W`).
    pub fn input_len(&self) -> usize {
        self.spec.input.iter().product()
    }

    /// Writes the patch-order bytes of one `C x H x W` input into `out`
    /// (length `encoder().encoded_len()`).
    pub fn encode_patches(&self, input: &[u8], out: &mut [u8]) {
        let [c, h, w] = self.spec.input;
        let [_, ph, pw] = self.encoder.geometry().input;
        let mut unit = vec![0f32; c * ph * pw];
        for ch in 0..c {
            for y in 0..h {
                let src = &input[(ch * h + y) * w..(ch * h + y + 1) * w];
                let dst = &mut unit[(ch * ph + y) * pw..(ch * ph + y) * pw + w];
                for (d, &b) in dst.iter_mut().zip(src) {
                    *d = b as f32 / 255.0;
                }
            }
        }
        self.encoder.encode(&unit, out);
    }

    /// The patch tensor `(B·P, C·25)` of a batch of patch-order byte rows.
    pub fn patch_tensor(&self, rows: &[&[u8]]) -> Result<Tensor, SafetyError> {
        let g = self.encoder.geometry();
        let mut data = Vec::with_capacity(rows.len() * self.encoder.encoded_len());
        for r in rows {
            self.encoder.decode_into(r, &mut data);
        }
        Ok(Tensor::from_vec(
            data,
            (rows.len() * g.patches(), g.patch_len()),
            &Device::Cpu,
        )?)
    }

    /// Logits `(B)` of a batch of conv1 patches.
    pub fn logits(
        &self,
        patches: &Tensor,
        batch: usize,
        mode: Mode,
    ) -> candle_core::Result<Tensor> {
        let features = match &self.body {
            Body::Cnn(cnn) => cnn.forward(patches, batch, [None, None, None], mode)?,
            Body::ResNet(r) => self.resnet_features(r, patches, batch, mode)?,
        };
        let h = self.fc.forward(&features, Activation::Relu, mode)?;
        self.out
            .forward(&h, Activation::Identity, mode)?
            .reshape(batch)
    }

    fn resnet_features(
        &self,
        r: &ResBody,
        patches: &Tensor,
        batch: usize,
        mode: Mode,
    ) -> candle_core::Result<Tensor> {
        let (w, b) = (param(&r.stem.0, mode), param(&r.stem.1, mode));
        let c = w.dim(0)?;
        let wm = w.reshape((c, ()))?;
        let (h, ww) = r.stem_hw;
        // (B·P, C) NHWC rows to NCHW.
        let x = lin_act(patches, &wm, &b, Activation::Relu)?
            .reshape((batch, h, ww, c))?
            .permute((0, 3, 1, 2))?
            .contiguous()?;
        let conv = |x: &Tensor, i: usize| -> candle_core::Result<Tensor> {
            let (w, b) = (param(&r.convs[i].0, mode), param(&r.convs[i].1, mode));
            let (_, cout, stride) = RES_CONVS[i];
            x.conv2d(&w, 1, stride, 1, 1)?
                .broadcast_add(&b.reshape((1, cout, 1, 1))?)
        };
        let y = conv(&conv(&x, 0)?.relu()?, 1)?;
        let x = (x + y)?.relu()?;
        let x = conv(&x, 2)?.relu()?;
        let y = conv(&conv(&x, 3)?.relu()?, 4)?;
        let x = (x + y)?.relu()?;
        x.mean((2, 3))
    }

    /// Person probabilities of `C x H x W` input byte frames (no gradients).
    pub fn probabilities(&self, inputs: &[&[u8]]) -> Result<Vec<f32>, SafetyError> {
        if inputs.is_empty() {
            return Ok(Vec::new());
        }
        let z = self.logit_tensor(inputs)?;
        Ok(candle_nn::ops::sigmoid(&z)?.to_vec1::<f32>()?)
    }

    /// The logits (log-odds of a person near) of `C x H x W` input byte frames (no gradients):
    /// the probabilities before the sigmoid, which do not saturate at 0 or 1.
    pub fn logits_of(&self, inputs: &[&[u8]]) -> Result<Vec<f32>, SafetyError> {
        if inputs.is_empty() {
            return Ok(Vec::new());
        }
        Ok(self.logit_tensor(inputs)?.to_vec1::<f32>()?)
    }

    fn logit_tensor(&self, inputs: &[&[u8]]) -> Result<Tensor, SafetyError> {
        let n = self.input_len();
        let mut rows = Vec::with_capacity(inputs.len());
        for x in inputs {
            if x.len() != n {
                return Err(SafetyError::Incompatible(format!(
                    "a detector input has {} values, the network expects {:?} = {n}",
                    x.len(),
                    self.spec.input
                )));
            }
            let mut r = vec![0u8; self.encoder.encoded_len()];
            self.encode_patches(x, &mut r);
            rows.push(r);
        }
        let refs: Vec<&[u8]> = rows.iter().map(Vec::as_slice).collect();
        let patches = self.patch_tensor(&refs)?;
        Ok(self.logits(&patches, inputs.len(), Mode::INFER)?)
    }
}

/// Mean binary cross-entropy of logits `z` against labels `y` (both `(B)`, `y` in {0, 1}),
/// in the stable form `max(z, 0) - z·y + log(1 + exp(-|z|))`.
pub fn bce_with_logits(z: &Tensor, y: &Tensor) -> candle_core::Result<Tensor> {
    let softplus = (z.abs()?.neg()?.exp()? + 1.0)?.log()?;
    ((z.relu()? - (z * y)?)? + softplus)?.mean_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bce_matches_the_textbook_formula() {
        let z = Tensor::new(&[-3.0f32, 0.0, 2.0, 10.0], &Device::Cpu).unwrap();
        let y = Tensor::new(&[0.0f32, 1.0, 1.0, 0.0], &Device::Cpu).unwrap();
        let got = bce_with_logits(&z, &y).unwrap().to_scalar::<f32>().unwrap();
        let s = |x: f64| 1.0 / (1.0 + (-x).exp());
        let want = (-(1.0 - s(-3.0)).ln() - s(0.0).ln() - s(2.0).ln() - (1.0 - s(10.0)).ln()) / 4.0;
        assert!((f64::from(got) - want).abs() < 1e-5, "{got} vs {want}");
    }

    #[test]
    fn both_architectures_give_one_probability_per_frame() {
        for arch in [Arch::Cnn, Arch::ResNet] {
            let net = DetectorNet::new(DetectorSpec::new(arch, 64, 64, 4.0), 3).unwrap();
            let a = vec![0u8; net.input_len()];
            let b = vec![200u8; net.input_len()];
            let p = net.probabilities(&[&a, &b]).unwrap();
            assert_eq!(p.len(), 2);
            assert!(p.iter().all(|p| (0.0..=1.0).contains(p)));
            // Seeded initialisation: the same seed gives the same network.
            let again = DetectorNet::new(DetectorSpec::new(arch, 64, 64, 4.0), 3).unwrap();
            assert_eq!(again.probabilities(&[&a, &b]).unwrap(), p);
            assert!(net.probabilities(&[&a[1..]]).is_err());
        }
    }
}
