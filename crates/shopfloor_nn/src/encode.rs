//! Observation images as the network reads them: quantised to 8 bits and laid out as conv1
//! patches.
//!
//! conv1 of paper Table 1 has a 5×5 kernel and stride 5, so its receptive fields tile the image
//! without overlap and the convolution is one matmul of a `(B·P, C·25)` patch matrix with the
//! `(C·25, 16)` kernel matrix. Writing each observation in that patch order once, when it enters
//! the replay buffer, removes the im2col copy from every update. The order is a permutation of
//! the pixels: row `oy·W₁ + ox` holds the cell at `(oy, ox)`, columns `(c, ky, kx)` in the order
//! of the kernel's `(in, ky, kx)` dimensions; pixels beyond the last full cell (4 rows and
//! columns for 64×64) are never seen by conv1 and are dropped.
//!
//! Images are stored as `u8` (`round(255·x)`), which divides replay memory by four; acting,
//! evaluation and learning all read the same quantised values.

use crate::geometry::CnnGeometry;

/// Converts `[C, H, W]` observation images into quantised patch rows.
#[derive(Debug, Clone)]
pub struct ImageEncoder {
    geometry: CnnGeometry,
    lut: Box<[f32; 256]>,
    /// For each patch-order byte, its index in the `[C, H, W]` image.
    gather: Vec<u32>,
}

/// `x` in `[0, 1]` to the nearest of 256 levels.
pub fn quantise(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

impl ImageEncoder {
    /// An encoder for a conv stack.
    pub fn new(geometry: CnnGeometry) -> Self {
        let mut lut = Box::new([0f32; 256]);
        for (i, v) in lut.iter_mut().enumerate() {
            *v = i as f32 / 255.0;
        }
        let [c, h, w] = geometry.input;
        let l = geometry.layers[0];
        let k = l.k;
        let mut gather = Vec::with_capacity(geometry.patches() * geometry.patch_len());
        for oy in 0..l.out_h {
            for ox in 0..l.out_w {
                for ch in 0..c {
                    for ky in 0..k {
                        for kx in 0..k {
                            let y = oy * l.stride + ky;
                            let x = ox * l.stride + kx;
                            gather.push((ch * h * w + y * w + x) as u32);
                        }
                    }
                }
            }
        }
        Self {
            geometry,
            lut,
            gather,
        }
    }

    /// The conv stack geometry.
    pub fn geometry(&self) -> &CnnGeometry {
        &self.geometry
    }

    /// Bytes per encoded image (`P · C · 25`).
    pub fn encoded_len(&self) -> usize {
        self.gather.len()
    }

    /// Values per raw image (`C · H · W`).
    pub fn image_len(&self) -> usize {
        self.geometry.input.iter().product()
    }

    /// Writes the quantised patch bytes of `image` into `out` (length [`encoded_len`](Self::encoded_len)).
    pub fn encode(&self, image: &[f32], out: &mut [u8]) {
        for (o, &i) in out.iter_mut().zip(&self.gather) {
            *o = quantise(image[i as usize]);
        }
    }

    /// Appends the dequantised patch values of encoded bytes to `out`.
    pub fn decode_into(&self, bytes: &[u8], out: &mut Vec<f32>) {
        out.extend(bytes.iter().map(|&b| self.lut[b as usize]));
    }

    /// Writes the dequantised patch values of encoded bytes into `out` (same length).
    pub fn decode_to(&self, bytes: &[u8], out: &mut [f32]) {
        for (o, &b) in out.iter_mut().zip(bytes) {
            *o = self.lut[b as usize];
        }
    }

    /// Appends the quantised patch values of a raw image to `out` (acting).
    pub fn patches_into(&self, image: &[f32], out: &mut Vec<f32>) {
        out.extend(
            self.gather
                .iter()
                .map(|&i| self.lut[quantise(image[i as usize]) as usize]),
        );
    }

    /// Appends the quantised image in its `[C, H, W]` order to `out` (the reference path).
    pub fn quantised_nchw_into(&self, image: &[f32], out: &mut Vec<f32>) {
        out.extend(image.iter().map(|&x| self.lut[quantise(x) as usize]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_round_trips_levels() {
        for i in 0..=255u8 {
            assert_eq!(quantise(i as f32 / 255.0), i);
        }
        assert_eq!(quantise(-1.0), 0);
        assert_eq!(quantise(2.0), 255);
    }

    #[test]
    fn patch_order_matches_kernel_order() {
        let enc = ImageEncoder::new(CnnGeometry::table1([3, 64, 64]).unwrap());
        assert_eq!(enc.encoded_len(), 144 * 75);
        // Patch (oy=1, ox=2), channel 2, ky=3, kx=4 reads pixel (c=2, y=8, x=14).
        let row = 12 + 2;
        let col = 2 * 25 + 3 * 5 + 4;
        assert_eq!(enc.gather[row * 75 + col] as usize, 2 * 4096 + 8 * 64 + 14);
    }
}
