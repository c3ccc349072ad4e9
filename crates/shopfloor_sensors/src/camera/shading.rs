//! Shading shared by the column renderer and the per-pixel reference: the material colour lit
//! by a fixed directional light (so faces facing different ways differ and edges show) and
//! darkened linearly with depth (so distance shows in the grayscale policy image).
//!
//! `rgb = colour * (AMBIENT + DIFFUSE * n . L) * (1 - FOG * min(depth / max_range, 1))`,
//! rounded to 8 bits. With the constants below a face lies between 0.32 and 0.92 of its colour
//! before the fog, and the fog takes off up to 70 % at `max_range`.

use shopfloor_core::scenario::Rgb;

/// Constant part of the lighting.
pub const AMBIENT: f32 = 0.62;
/// Directional part of the lighting.
pub const DIFFUSE: f32 = 0.3;
/// Darkening at `max_range`.
pub const FOG: f32 = 0.7;
/// Unit vector toward the light (from the upper right-front of the +x, +y quadrant).
pub const LIGHT: [f32; 3] = [0.572_371, 0.312_202_4, 0.758_235_5];

/// The lighting factor of a surface with unit normal `n`.
pub fn lighting(n: [f32; 3]) -> f32 {
    AMBIENT + DIFFUSE * (n[0] * LIGHT[0] + n[1] * LIGHT[1] + n[2] * LIGHT[2])
}

/// The fog factor at `depth` for a camera of range `max_range`.
pub fn fog(depth: f32, max_range: f32) -> f32 {
    1.0 - FOG * (depth / max_range).min(1.0)
}

/// The 8-bit shaded colour of a surface point.
pub fn shade(colour: Rgb, lighting: f32, depth: f32, max_range: f32) -> [u8; 3] {
    let k = lighting * fog(depth, max_range);
    let c = |v: f32| ((v * k).clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
    [c(colour.0), c(colour.1), c(colour.2)]
}

/// Luminance in `[0, 1]` of an 8-bit colour (ITU-R BT.601 weights).
pub fn luminance(rgb: [u8; 3]) -> f32 {
    (0.299 * rgb[0] as f32 + 0.587 * rgb[1] as f32 + 0.114 * rgb[2] as f32) / 255.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn light_is_unit_and_faces_differ() {
        let n = LIGHT.iter().map(|v| v * v).sum::<f32>();
        assert!((n - 1.0).abs() < 1e-6);
        let faces = [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let k: Vec<f32> = faces.iter().map(|f| lighting(*f)).collect();
        for i in 0..k.len() {
            for j in 0..i {
                assert!((k[i] - k[j]).abs() > 0.02, "faces {i} and {j} look alike");
            }
        }
    }

    #[test]
    fn darker_with_distance() {
        let c = Rgb(0.8, 0.8, 0.8);
        let near = shade(c, 0.8, 1.0, 12.0);
        let far = shade(c, 0.8, 10.0, 12.0);
        assert!(far[0] < near[0]);
        assert!(luminance([255, 255, 255]) > 0.999);
    }
}
