//! A camera frame as the detector reads it: `4 x H x W` bytes, channels R, G, B (the shaded
//! colour) and D (`min(depth / depth_range, 1)` quantised to 256 levels; 1 where nothing is
//! seen, which is as far as the detector cares), row 0 at the top. The depth range is the
//! dataset's `depth_range` (default twice the near distance, so the near boundary sits at
//! D = 0.5 and the near range gets half the levels: a person 1.2 m away and one 2.5 m away
//! differ by 0.33, not by 0.1 as they would scaled by the camera's 12 m range). The network divides by 255, so its inputs lie in `[0, 1]`. The dataset stores
//! these bytes and the arbiter encodes every frame the same way, so training and inference
//! see identical inputs.

use shopfloor_nn::quantise;
use shopfloor_sensors::CameraFrame;

/// Number of input channels (RGB + depth).
pub const CHANNELS: usize = 4;

/// Writes the `4 x H x W` detector bytes of `frame` into `out` (resized to fit).
pub fn encode_frame(frame: &CameraFrame, depth_range: f64, out: &mut Vec<u8>) {
    let n = frame.len();
    out.resize(CHANNELS * n, 0);
    let (rgb, d) = out.split_at_mut(3 * n);
    for (i, c) in frame.rgb.chunks_exact(3).enumerate() {
        rgb[i] = c[0];
        rgb[n + i] = c[1];
        rgb[2 * n + i] = c[2];
    }
    let inv = if depth_range > 0.0 {
        (1.0 / depth_range) as f32
    } else {
        0.0
    };
    for (o, &z) in d.iter_mut().zip(&frame.depth) {
        *o = if z > 0.0 { quantise(z * inv) } else { 255 };
    }
}

/// The bytes as network values in `[0, 1]` (appended to `out`).
pub fn to_unit(bytes: &[u8], out: &mut Vec<f32>) {
    out.extend(bytes.iter().map(|&b| b as f32 / 255.0));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_are_planar_rgb_then_depth() {
        let mut f = CameraFrame::new(2, 1);
        f.rgb = vec![10, 20, 30, 40, 50, 60];
        f.depth = vec![0.0, 2.0];
        let mut out = Vec::new();
        encode_frame(&f, 4.0, &mut out);
        assert_eq!(out, vec![10, 40, 20, 50, 30, 60, 255, 128]);
        f.depth = vec![9.0, 1.0];
        encode_frame(&f, 4.0, &mut out);
        assert_eq!(&out[6..], &[255, 64]);
    }
}
