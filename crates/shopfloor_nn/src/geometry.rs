//! The geometry of the shared CNN of paper Table 1 (conv 16@5×5/5, conv 32@3×3/2, conv 32@2×2/2):
//! the size of every layer for one image shape, and the conv1 patch layout the fast path and the
//! [`ImageEncoder`](crate::encode::ImageEncoder) share.

use serde::{Deserialize, Serialize};

use crate::NnError;

/// Paper Table 1: `(filters, kernel, stride)` of the three conv layers.
pub const TABLE1: [(usize, usize, usize); 3] = [(16, 5, 5), (32, 3, 2), (32, 2, 2)];

/// Most values (`C·H·W`) an input image stack may have: a 16-frame RGBD stack of the largest
/// camera a scenario allows (1024×1024). A larger one can only come from a corrupt file.
pub const MAX_INPUT_VALUES: usize = 16 * 4 * 1024 * 1024;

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
    pub fn table1(input: [usize; 3]) -> Result<Self, NnError> {
        let [c, h, w] = input;
        if c == 0 {
            return Err(NnError::Build("the image stack has no frames".into()));
        }
        let values = c.checked_mul(h).and_then(|x| x.checked_mul(w));
        if values.is_none_or(|v| v > MAX_INPUT_VALUES) {
            return Err(NnError::Build(format!(
                "a {c}x{h}x{w} image stack is larger than any camera gives (at most \
                 {MAX_INPUT_VALUES} values)"
            )));
        }
        let mut cin = c;
        let (mut ih, mut iw) = (h, w);
        let mut layers = Vec::with_capacity(3);
        for (i, &(cout, k, stride)) in TABLE1.iter().enumerate() {
            if ih < k || iw < k {
                return Err(NnError::Build(format!(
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
