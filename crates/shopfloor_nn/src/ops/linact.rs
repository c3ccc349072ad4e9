//! `LinAct`: a dense layer `y = act(x · Wᵀ + b)` as one candle custom op with a hand-written
//! backward, CPU only.
//!
//! Shapes: `x (N, in)`, `W (out, in)`, `b (out)`, `y (N, out)`. The forward is candle's own CPU
//! matmul (gemm) followed by one pass that adds the bias and applies the activation. The
//! backward masks the incoming gradient with `y > 0` (ReLU) and sums its columns for `db` in one
//! pass, then `dW = gᵀ·x` and, only when `x` needs a gradient, `dx = g·W`. In stock candle
//! the same layer is about ten graph nodes (matmul, transpose, broadcast add, ReLU, and in the
//! backward `zeros_like`, `ge`, `to_dtype`, `mul`, a slow reduction over dim 0 for the bias and
//! a `dx` nobody needs for the first layer); this op replaces them. The forward is bitwise the
//! same as `x.matmul(&w.t())?.broadcast_add(&b)?.relu()?`.

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Storage, Tensor, bail};

/// Activation applied after the affine map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    /// None (linear output).
    Identity,
    /// `max(0, x)`.
    Relu,
}

#[derive(Debug, Clone, Copy)]
struct LinAct {
    act: Activation,
}

fn f32_slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [f32]> {
    let Some((start, end)) = l.contiguous_offsets() else {
        bail!("lin-act: {what} must be contiguous");
    };
    match s {
        CpuStorage::F32(v) => Ok(&v[start..end]),
        _ => bail!("lin-act: {what} must be f32"),
    }
}

impl CustomOp3 for LinAct {
    fn name(&self) -> &'static str {
        "lin-act"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (&[n, k], &[m, k2], &[m2]) = (l1.dims(), l2.dims(), l3.dims()) else {
            bail!(
                "lin-act: expected x (N, in), w (out, in), b (out), got {:?} {:?} {:?}",
                l1.dims(),
                l2.dims(),
                l3.dims()
            );
        };
        if k != k2 || m != m2 {
            bail!(
                "lin-act: shape mismatch x {:?} w {:?} b {:?}",
                l1.dims(),
                l2.dims(),
                l3.dims()
            );
        }
        let bias = f32_slice(s3, l3, "bias")?;
        // x · Wᵀ with W read through a transposed layout: no copy of the weights.
        let wt = l2.transpose(0, 1)?;
        let y = s1.matmul(s2, (1, n, m, k), l1, &wt)?;
        let CpuStorage::F32(mut y) = y else {
            bail!("lin-act: only f32 is supported");
        };
        for row in y.chunks_exact_mut(m) {
            match self.act {
                Activation::Identity => {
                    for (v, b) in row.iter_mut().zip(bias) {
                        *v += *b;
                    }
                }
                Activation::Relu => {
                    for (v, b) in row.iter_mut().zip(bias) {
                        let z = *v + *b;
                        // Same as candle's relu (`max(z, 0)`) for every non-NaN input.
                        *v = if z > 0.0 { z } else { 0.0 };
                    }
                }
            }
        }
        Ok((CpuStorage::F32(y), Shape::from((n, m))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _b: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (n, m) = res.dims2()?;
        let grad_res = grad_res.contiguous()?;
        let mut g = vec![0f32; n * m];
        let mut db = vec![0f32; m];
        {
            let (gs, gl) = grad_res.storage_and_layout();
            let Storage::Cpu(gs) = &*gs else {
                bail!("lin-act: CPU only")
            };
            let gv = f32_slice(gs, gl, "grad")?;
            match self.act {
                Activation::Identity => g.copy_from_slice(gv),
                Activation::Relu => {
                    let (rs, rl) = res.storage_and_layout();
                    let Storage::Cpu(rs) = &*rs else {
                        bail!("lin-act: CPU only")
                    };
                    let rv = f32_slice(rs, rl, "output")?;
                    for ((o, &gi), &yi) in g.iter_mut().zip(gv).zip(rv) {
                        *o = if yi > 0.0 { gi } else { 0.0 };
                    }
                }
            }
            for row in g.chunks_exact(m) {
                for (acc, v) in db.iter_mut().zip(row) {
                    *acc += *v;
                }
            }
        }
        let g = Tensor::from_vec(g, (n, m), res.device())?;
        let dw = g.t()?.matmul(x)?;
        let db = Tensor::from_vec(db, m, res.device())?;
        let dx = if x.track_op() {
            Some(g.matmul(w)?)
        } else {
            None
        };
        Ok((dx, Some(dw), Some(db)))
    }
}

/// `act(x · wᵀ + b)` for `x (N, in)`, `w (out, in)`, `b (out)`, differentiable in all three.
pub fn lin_act(x: &Tensor, w: &Tensor, b: &Tensor, act: Activation) -> Result<Tensor> {
    let x = x.contiguous()?;
    let w = w.contiguous()?;
    x.apply_op3(&w, b, LinAct { act })
}

/// The same layer in stock candle ops (the reference `lin_act` must match).
pub fn lin_act_reference(x: &Tensor, w: &Tensor, b: &Tensor, act: Activation) -> Result<Tensor> {
    let y = x.matmul(&w.t()?)?.broadcast_add(b)?;
    match act {
        Activation::Identity => Ok(y),
        Activation::Relu => y.relu(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn data(n: usize, seed: u32) -> Vec<f32> {
        (0..n)
            .map(|i| {
                (((i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) >> 8) % 2001) as f32
                    / 1000.0
                    - 1.0
            })
            .collect()
    }

    fn max_rel(a: &Tensor, b: &Tensor) -> f32 {
        let a = a.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let b = b.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let scale = a.iter().fold(0f32, |m, v| m.max(v.abs())).max(1e-12);
        a.iter()
            .zip(&b)
            .fold(0f32, |m, (x, y)| m.max((x - y).abs()))
            / scale
    }

    #[test]
    fn matches_stock_ops_forward_and_backward() {
        let dev = Device::Cpu;
        for act in [Activation::Relu, Activation::Identity] {
            let x = Var::from_vec(data(7 * 5, 1), (7, 5), &dev).unwrap();
            let w = Var::from_vec(data(4 * 5, 2), (4, 5), &dev).unwrap();
            let b = Var::from_vec(data(4, 3), 4, &dev).unwrap();
            let fast = lin_act(&x, &w, &b, act).unwrap();
            let slow = lin_act_reference(&x, &w, &b, act).unwrap();
            assert_eq!(max_rel(&fast, &slow), 0.0, "forward differs");
            let weights = Tensor::from_vec(data(7 * 4, 9), (7, 4), &dev).unwrap();
            let gf = (fast * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            let gs = (slow * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            for v in [&x, &w, &b] {
                let (a, b) = (gf.get(v).unwrap(), gs.get(v).unwrap());
                assert!(max_rel(a, b) < 1e-6, "gradient differs: {}", max_rel(a, b));
            }
        }
    }

    #[test]
    fn skips_input_gradient_for_plain_inputs() {
        let dev = Device::Cpu;
        let x = Tensor::from_vec(data(6, 4), (2, 3), &dev).unwrap();
        let w = Var::from_vec(data(6, 5), (2, 3), &dev).unwrap();
        let b = Var::from_vec(vec![0.1f32, -0.2], 2, &dev).unwrap();
        let g = lin_act(&x, &w, &b, Activation::Relu)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        assert!(g.get(&x).is_none());
        assert!(g.get(&w).is_some());
    }
}
