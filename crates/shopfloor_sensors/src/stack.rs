//! The policy image: a stack of depth-shaded grayscale frames taken `skip` control steps apart
//! ("skipframe"), most recent first, filled with the first frame after a reset.

use crate::camera::CameraFrame;

/// A ring of the last `(stack - 1) * skip + 1` grayscale frames.
#[derive(bevy_ecs::prelude::Component, Debug, Clone, PartialEq)]
pub struct FrameStack {
    stack: usize,
    skip: usize,
    pixels: usize,
    ring: Vec<f32>,
    slots: usize,
    head: usize,
    filled: bool,
}

impl FrameStack {
    /// A stack of `stack` frames of `pixels` pixels, `skip` steps apart (both at least 1).
    pub fn new(stack: usize, skip: usize, pixels: usize) -> Self {
        let stack = stack.max(1);
        let skip = skip.max(1);
        let slots = (stack - 1) * skip + 1;
        Self {
            stack,
            skip,
            pixels,
            ring: vec![0.0; slots * pixels],
            slots,
            head: 0,
            filled: false,
        }
    }

    /// Frames in the stack.
    pub fn frames(&self) -> usize {
        self.stack
    }

    /// Forgets the history: the next frame fills every slot.
    pub fn clear(&mut self) {
        self.filled = false;
    }

    /// Adds the grayscale of a new camera frame (of `pixels` pixels).
    pub fn push(&mut self, frame: &CameraFrame) {
        let n = self.pixels;
        self.head = (self.head + 1) % self.slots;
        let start = self.head * n;
        frame.luminance_into(&mut self.ring[start..start + n]);
        if !self.filled {
            for slot in (0..self.slots).filter(|&s| s != self.head) {
                self.ring.copy_within(start..start + n, slot * n);
            }
            self.filled = true;
        }
    }

    /// The `k`-th frame back in the stack (`k = 0` the newest, `k * skip` steps ago).
    pub fn frame(&self, k: usize) -> &[f32] {
        let back = (k.min(self.stack - 1) * self.skip) % self.slots;
        let slot = (self.head + self.slots - back) % self.slots;
        &self.ring[slot * self.pixels..(slot + 1) * self.pixels]
    }

    /// Writes the stack `[stack, height, width]`, newest frame first, into `out`.
    pub fn write_to(&self, out: &mut Vec<f32>) {
        out.clear();
        for k in 0..self.stack {
            out.extend_from_slice(self.frame(k));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(level: u8) -> CameraFrame {
        let mut f = CameraFrame::new(2, 1);
        f.rgb.fill(level);
        f
    }

    #[test]
    fn skipframe_order_and_fill() {
        let mut s = FrameStack::new(3, 2, 2);
        s.push(&frame(10));
        let mut out = Vec::new();
        s.write_to(&mut out);
        assert_eq!(out.len(), 6);
        assert!(out.iter().all(|v| (v - 10.0 / 255.0).abs() < 1e-6));
        for level in [20, 30, 40, 50] {
            s.push(&frame(level));
        }
        // Newest 50, two steps back 30, four steps back 10.
        s.write_to(&mut out);
        let firsts: Vec<u8> = (0..3).map(|k| (out[2 * k] * 255.0).round() as u8).collect();
        assert_eq!(firsts, vec![50, 30, 10]);
        s.clear();
        s.push(&frame(60));
        s.write_to(&mut out);
        assert!(out.iter().all(|v| (v - 60.0 / 255.0).abs() < 1e-6));
    }
}
