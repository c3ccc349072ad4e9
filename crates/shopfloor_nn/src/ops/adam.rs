//! Adam, fused and in place: one pass over each parameter's storage per step, with the moments
//! in plain `Vec<f32>`s.
//!
//! `candle_nn::AdamW` runs about fifteen tensor ops per parameter (each allocating a tensor) and
//! costs 0.5 to 1.3 ms per step for the 111k parameters of the paper's network; this kernel
//! costs about 0.05 ms. It evaluates exactly the same `f32` expressions in the same order as
//! `candle_nn::AdamW` with `weight_decay = 0`, so the two give bit-identical parameters (tested).
//! Optional gradient clipping by global norm (PyTorch's `clip_grad_norm_`) scales the gradients
//! inside the same pass.
//!
//! One deliberate difference: moments that fall below `f32::MIN_POSITIVE` are stored as zero.
//! A unit whose gradient stays zero (a dead ReLU) has its first moment decay by `beta1` every
//! step into the subnormal range, where every multiply and divide takes a microcode assist of
//! about a hundred cycles; in a factory training run a quarter of the moments were subnormal
//! after 18k updates and Adam took most of the update time. Flushing them changes a value by
//! less than `1.2e-38` and keeps the step at its benchmarked cost.

use std::cell::RefCell;

use candle_core::backprop::GradStore;
use candle_core::{CpuStorage, InplaceOp2, Layout, Result, Storage, Tensor, Var, bail};

/// Adam's first and second moments of one parameter tensor.
pub type Moments = (Vec<f32>, Vec<f32>);

/// Adam's hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamParams {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator epsilon.
    pub eps: f64,
}

impl Default for AdamParams {
    fn default() -> Self {
        Self {
            lr: 1e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam over a fixed list of variables.
#[derive(Debug)]
pub struct FusedAdam {
    vars: Vec<Var>,
    moments: Vec<(Vec<f32>, Vec<f32>)>,
    params: AdamParams,
    step: u64,
}

struct Kernel<'a> {
    m: RefCell<&'a mut [f32]>,
    v: RefCell<&'a mut [f32]>,
    beta1: f32,
    one_minus_beta1: f32,
    beta2: f32,
    one_minus_beta2: f32,
    scale_m: f32,
    scale_v: f32,
    lr: f32,
    eps: f32,
    grad_scale: Option<f32>,
}

impl InplaceOp2 for Kernel<'_> {
    fn name(&self) -> &'static str {
        "fused-adam"
    }

    fn cpu_fwd(
        &self,
        s1: &mut CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<()> {
        let (Some((t0, t1)), Some((g0, g1))) = (l1.contiguous_offsets(), l2.contiguous_offsets())
        else {
            bail!("fused-adam: parameter and gradient must be contiguous");
        };
        let (CpuStorage::F32(theta), CpuStorage::F32(grad)) = (s1, s2) else {
            bail!("fused-adam: only f32 is supported");
        };
        let theta = &mut theta[t0..t1];
        let grad = &grad[g0..g1];
        let mut m = self.m.borrow_mut();
        let mut v = self.v.borrow_mut();
        if theta.len() != grad.len() || m.len() != theta.len() {
            bail!("fused-adam: size mismatch");
        }
        // Each line is one of candle_nn::AdamW's tensor ops, in its order; `x * c` on a tensor
        // is candle's affine `x * c + 0`, kept so the results stay bit-identical.
        for i in 0..theta.len() {
            let g = match self.grad_scale {
                Some(s) => grad[i] * s,
                None => grad[i],
            };
            let next_m = (m[i] * self.beta1 + 0.0) + (g * self.one_minus_beta1 + 0.0);
            let next_v = (v[i] * self.beta2 + 0.0) + ((g * g) * self.one_minus_beta2 + 0.0);
            let m_hat = next_m * self.scale_m + 0.0;
            let v_hat = next_v * self.scale_v + 0.0;
            let decayed = theta[i] * 1.0 + 0.0;
            let adjusted = m_hat / (v_hat.sqrt() * 1.0 + self.eps);
            theta[i] = decayed - (adjusted * self.lr + 0.0);
            m[i] = flush_subnormal(next_m);
            v[i] = flush_subnormal(next_v);
        }
        Ok(())
    }
}

/// `x`, or zero where `x` is subnormal (see the module doc).
#[inline]
fn flush_subnormal(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE { 0.0 } else { x }
}

impl FusedAdam {
    /// Adam over `vars`, with zero moments.
    pub fn new(vars: Vec<Var>, params: AdamParams) -> Self {
        let moments = vars
            .iter()
            .map(|v| (vec![0.0; v.elem_count()], vec![0.0; v.elem_count()]))
            .collect();
        Self {
            vars,
            moments,
            params,
            step: 0,
        }
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The hyper-parameters.
    pub fn params(&self) -> AdamParams {
        self.params
    }

    /// One update from `grads`, first scaling every gradient by `grad_scale` if given.
    /// Variables without a gradient are left alone (as candle's optimisers do).
    pub fn step(&mut self, grads: &GradStore, grad_scale: Option<f32>) -> Result<()> {
        self.step += 1;
        let p = self.params;
        let t = self.step.min(i32::MAX as u64) as i32;
        let scale_m = 1f64 / (1f64 - p.beta1.powi(t));
        let scale_v = 1f64 / (1f64 - p.beta2.powi(t));
        for (var, (m, v)) in self.vars.iter().zip(self.moments.iter_mut()) {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let g = g.contiguous()?;
            let kernel = Kernel {
                m: RefCell::new(m.as_mut_slice()),
                v: RefCell::new(v.as_mut_slice()),
                beta1: p.beta1 as f32,
                one_minus_beta1: (1.0 - p.beta1) as f32,
                beta2: p.beta2 as f32,
                one_minus_beta2: (1.0 - p.beta2) as f32,
                scale_m: scale_m as f32,
                scale_v: scale_v as f32,
                lr: p.lr as f32,
                eps: p.eps as f32,
                grad_scale,
            };
            var.as_tensor().inplace_op2(&g, &kernel)?;
        }
        Ok(())
    }

    /// The moments, as `(first, second)` per variable in order (for checkpoints).
    pub fn moments(&self) -> &[Moments] {
        &self.moments
    }

    /// Restores the step count and moments saved by [`moments`](Self::moments).
    pub fn restore(&mut self, step: u64, moments: Vec<Moments>) -> Result<()> {
        if moments.len() != self.vars.len()
            || moments
                .iter()
                .zip(&self.vars)
                .any(|((m, v), var)| m.len() != var.elem_count() || v.len() != var.elem_count())
        {
            bail!("optimiser state does not match the network's parameters");
        }
        self.step = step;
        self.moments = moments;
        Ok(())
    }
}

/// `sum(g²)` over every gradient of `vars`, in `f64`.
pub fn grad_sq_norm(vars: &[Var], grads: &GradStore) -> Result<f64> {
    let mut total = 0f64;
    for var in vars {
        let Some(g) = grads.get(var.as_tensor()) else {
            continue;
        };
        total += sq_sum(g)?;
    }
    Ok(total)
}

fn sq_sum(t: &Tensor) -> Result<f64> {
    let t = t.contiguous()?;
    let (s, l) = t.storage_and_layout();
    let (Storage::Cpu(CpuStorage::F32(v)), Some((a, b))) = (&*s, l.contiguous_offsets()) else {
        bail!("gradient norm: expected a contiguous f32 CPU tensor");
    };
    Ok(v[a..b].iter().map(|x| (*x as f64) * (*x as f64)).sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;
    use candle_nn::{AdamW, Optimizer, ParamsAdamW};

    #[test]
    fn moments_of_dead_units_never_turn_subnormal() {
        let dev = Device::Cpu;
        let a = Var::from_vec(vec![0.5f32, -0.25, 1.0], (3,), &dev).unwrap();
        let mut adam = FusedAdam::new(vec![a.clone()], AdamParams::default());
        // One informative step, then gradients that are exactly zero: the first moment decays
        // by 0.9 per step: from 0.1 it would be subnormal from step 808 to step 958, then zero.
        let loss = a.as_tensor().sqr().unwrap().sum_all().unwrap();
        adam.step(&loss.backward().unwrap(), None).unwrap();
        let zeros = Tensor::zeros(3, candle_core::DType::F32, &dev).unwrap();
        let zero = (a.as_tensor() * &zeros).unwrap().sum_all().unwrap();
        for _ in 0..850 {
            adam.step(&zero.backward().unwrap(), None).unwrap();
        }
        let (m, v) = &adam.moments()[0];
        assert!(
            m.iter().chain(v).all(|x| x.is_normal() || *x == 0.0),
            "{m:?} {v:?}"
        );
        assert!(
            m.iter().all(|x| *x == 0.0),
            "the first moments decayed away: {m:?}"
        );
        assert!(
            v.iter().all(|x| x.is_normal()),
            "the second moments are still normal: {v:?}"
        );
    }

    #[test]
    fn bit_identical_to_candle_adamw() {
        let dev = Device::Cpu;
        let init: Vec<f32> = (0..37)
            .map(|i| ((i * 7919) % 101) as f32 / 50.0 - 1.0)
            .collect();
        let a = Var::from_vec(init.clone(), (37,), &dev).unwrap();
        let b = Var::from_vec(init, (37,), &dev).unwrap();
        let params = AdamParams {
            lr: 3e-3,
            ..Default::default()
        };
        let mut ours = FusedAdam::new(vec![a.clone()], params);
        let mut theirs = AdamW::new(
            vec![b.clone()],
            ParamsAdamW {
                lr: params.lr,
                beta1: params.beta1,
                beta2: params.beta2,
                eps: params.eps,
                weight_decay: 0.0,
            },
        )
        .unwrap();
        for step in 0..5 {
            let coef = Tensor::from_vec(
                (0..37)
                    .map(|i| ((i + step) % 5) as f32 - 2.0)
                    .collect::<Vec<_>>(),
                37,
                &dev,
            )
            .unwrap();
            let la = (a.as_tensor().sqr().unwrap() * &coef)
                .unwrap()
                .sum_all()
                .unwrap();
            let lb = (b.as_tensor().sqr().unwrap() * &coef)
                .unwrap()
                .sum_all()
                .unwrap();
            ours.step(&la.backward().unwrap(), None).unwrap();
            theirs.backward_step(&lb).unwrap();
            assert_eq!(
                a.as_tensor().to_vec1::<f32>().unwrap(),
                b.as_tensor().to_vec1::<f32>().unwrap(),
                "step {step}"
            );
        }
    }
}
