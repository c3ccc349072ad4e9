//! DQN and Double DQN agents: an online and a target network, the TD target (paper Eqs. 1 and
//! 3), the MSE or Huber loss, gradient clipping, Adam, and target syncing by period or Polyak.
//!
//! One update on a batch of `B` transitions:
//! 1. `Q_online(s)` with gradients, gathered at the taken actions;
//! 2. without gradients: `Q_target(s')`, and for Double DQN `Q_online(s')` to pick the action;
//! 3. `y = r + γ·(1 − terminated)·Q_target(s', a*)` with `a* = argmax Q_online(s')` (DDQN) or
//!    `argmax Q_target(s')` (DQN), computed in plain Rust ([`td_targets`]); with multi-step
//!    returns `r` is the discounted sum of the sampled rewards and `γ` the batch's per-transition
//!    discount `γ^k` (see [`crate::replay`]);
//! 4. loss, backward, optional clipping by global norm, one Adam step;
//! 5. target sync.

use candle_core::{Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};

use crate::config::{Algo, Loss, TargetUpdate, TrainConfig};
use crate::net::{FusionRegistry, Mode, NetError, NetInput, NetSpec, QNet, argmax};
use crate::ops::{AdamParams, FusedAdam, Moments, grad_sq_norm};
use crate::replay::Batch;

/// TD targets for a batch. `discounts` holds each transition's bootstrap discount (`γ` for a
/// one-step transition, `γ^k` for a `k`-step return); `q_next_online` and `q_next_target` are
/// `(B, A)` row-major; for DQN `q_next_online` is ignored.
pub fn td_targets(
    algo: Algo,
    discounts: &[f32],
    rewards: &[f32],
    terminated: &[f32],
    q_next_online: &[f32],
    q_next_target: &[f32],
    actions: usize,
) -> Vec<f32> {
    rewards
        .iter()
        .zip(terminated)
        .zip(discounts)
        .enumerate()
        .map(|(i, ((&r, &done), &gamma))| {
            let qt = &q_next_target[i * actions..(i + 1) * actions];
            let next = match algo {
                Algo::Dqn => qt[argmax(qt)],
                Algo::Ddqn => qt[argmax(&q_next_online[i * actions..(i + 1) * actions])],
            };
            r + gamma * (1.0 - done) * next
        })
        .collect()
}

/// Which implementation an agent runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AgentOptions {
    /// Stock candle layers and `candle_nn::AdamW`: the reference the fast path is checked
    /// against (and the baseline of the `ddqn_update` bench).
    pub reference: bool,
}

enum Optim {
    Fused(FusedAdam),
    Stock(AdamW),
}

/// A DQN or Double DQN learner.
pub struct Agent {
    online: QNet,
    target: QNet,
    optim: Optim,
    vars: Vec<Var>,
    algo: Algo,
    loss: Loss,
    max_grad_norm: Option<f64>,
    target_update: TargetUpdate,
    updates: u64,
    reference: bool,
}

impl std::fmt::Debug for Agent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Agent")
            .field("online", &self.online)
            .field("algo", &self.algo)
            .field("updates", &self.updates)
            .finish()
    }
}

impl Agent {
    /// An agent for `spec` with the hyper-parameters of `cfg`, weights drawn from `cfg.seed`;
    /// the target starts as a copy of the online network.
    pub fn new(
        registry: &FusionRegistry,
        spec: &NetSpec,
        cfg: &TrainConfig,
        options: AgentOptions,
    ) -> Result<Self, NetError> {
        let online = registry.build(spec, cfg.seed)?;
        let target = registry.build(spec, cfg.seed)?;
        target.params().copy_from(online.params())?;
        let vars = online.params().vars();
        let o = cfg.optimizer;
        let optim = if options.reference {
            Optim::Stock(AdamW::new(
                vars.clone(),
                ParamsAdamW {
                    lr: o.lr,
                    beta1: o.beta1,
                    beta2: o.beta2,
                    eps: o.eps,
                    weight_decay: 0.0,
                },
            )?)
        } else {
            Optim::Fused(FusedAdam::new(
                vars.clone(),
                AdamParams {
                    lr: o.lr,
                    beta1: o.beta1,
                    beta2: o.beta2,
                    eps: o.eps,
                },
            ))
        };
        Ok(Self {
            online,
            target,
            optim,
            vars,
            algo: cfg.algo,
            loss: cfg.loss,
            max_grad_norm: cfg.max_grad_norm,
            target_update: cfg.target_update,
            updates: 0,
            reference: options.reference,
        })
    }

    /// The online network.
    pub fn online(&self) -> &QNet {
        &self.online
    }

    /// The target network.
    pub fn target(&self) -> &QNet {
        &self.target
    }

    /// The algorithm.
    pub fn algo(&self) -> Algo {
        self.algo
    }

    /// Gradient updates done.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    fn modes(&self) -> (Mode, Mode) {
        (
            Mode {
                grad: true,
                reference: self.reference,
            },
            Mode {
                grad: false,
                reference: self.reference,
            },
        )
    }

    /// The loss of a batch and the graph to differentiate (no parameter changes).
    pub fn loss(&self, batch: &Batch) -> Result<Tensor, NetError> {
        let (train, infer) = self.modes();
        let b = batch.rewards.len();
        let actions = self.online.spec().actions;
        let q = self.online.forward(&batch.s, train)?;
        let q_sa = q.gather(&batch.actions.unsqueeze(1)?, 1)?.squeeze(1)?;
        let qt = self
            .target
            .forward(&batch.s2, infer)?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let qo = match self.algo {
            Algo::Ddqn => self
                .online
                .forward(&batch.s2, infer)?
                .flatten_all()?
                .to_vec1::<f32>()?,
            Algo::Dqn => Vec::new(),
        };
        let y = td_targets(
            self.algo,
            &batch.discounts,
            &batch.rewards,
            &batch.terminated,
            &qo,
            &qt,
            actions,
        );
        let y = Tensor::from_vec(y, b, &Device::Cpu)?;
        let d = (q_sa - y)?;
        let loss = match self.loss {
            Loss::Mse => d.sqr()?.mean_all()?,
            Loss::Huber { delta } => {
                let a = d.abs()?;
                let c = a.minimum(delta)?;
                ((c.sqr()? * 0.5)? + ((a - &c)? * delta)?)?.mean_all()?
            }
        };
        Ok(loss)
    }

    /// One gradient update on `batch`; returns the loss before the step.
    pub fn update(&mut self, batch: &Batch) -> Result<f32, NetError> {
        let loss = self.loss(batch)?;
        let value = loss.to_scalar::<f32>()?;
        let mut grads = loss.backward()?;
        let scale = match self.max_grad_norm {
            Some(max) => {
                let norm = grad_sq_norm(&self.vars, &grads)?.sqrt();
                let coef = max / (norm + 1e-6);
                (coef < 1.0).then_some(coef as f32)
            }
            None => None,
        };
        match &mut self.optim {
            Optim::Fused(adam) => adam.step(&grads, scale)?,
            Optim::Stock(adam) => {
                if let Some(s) = scale {
                    for v in &self.vars {
                        if let Some(g) = grads.remove(v.as_tensor()) {
                            grads.insert(v.as_tensor(), (g * s as f64)?);
                        }
                    }
                }
                adam.step(&grads)?
            }
        }
        self.updates += 1;
        match self.target_update {
            TargetUpdate::Hard { period } => {
                if self.updates.is_multiple_of(period) {
                    self.sync_target()?;
                }
            }
            TargetUpdate::Polyak { tau } => {
                for ((_, t), (_, o)) in self.target.params().iter().zip(self.online.params().iter())
                {
                    let mixed = ((o.as_tensor() * tau)? + (t.as_tensor() * (1.0 - tau))?)?;
                    t.set(&mixed)?;
                }
            }
        }
        Ok(value)
    }

    /// Copies the online weights into the target network.
    pub fn sync_target(&self) -> Result<(), NetError> {
        Ok(self.target.params().copy_from(self.online.params())?)
    }

    /// Greedy actions for a prepared input.
    pub fn greedy(&self, input: &NetInput) -> Result<Vec<usize>, NetError> {
        let (_, infer) = self.modes();
        let q = self.online.forward(input, infer)?.to_vec2::<f32>()?;
        Ok(q.iter().map(|r| argmax(r)).collect())
    }

    /// Adam's step count and moments, when the fused optimiser runs.
    pub fn optimizer_state(&self) -> Option<(u64, &[Moments])> {
        match &self.optim {
            Optim::Fused(a) => Some((a.steps(), a.moments())),
            Optim::Stock(_) => None,
        }
    }

    /// Restores a saved state: update count, optimiser and (via the networks' parameters,
    /// set by the caller) the weights.
    pub fn restore_optimizer(
        &mut self,
        updates: u64,
        step: u64,
        moments: Vec<Moments>,
    ) -> Result<(), NetError> {
        match &mut self.optim {
            Optim::Fused(a) => a.restore(step, moments)?,
            Optim::Stock(_) => {
                return Err(NetError::Build(
                    "the reference optimiser cannot be restored".into(),
                ));
            }
        }
        self.updates = updates;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ddqn_and_dqn_targets_by_hand() {
        // Two transitions, three actions, γ = 0.9.
        let rewards = [1.0, -1.0];
        let terminated = [0.0, 1.0];
        // Online prefers action 2 in s'0; the target's maximum is action 0.
        let q_online = [0.1, 0.2, 0.9, 5.0, 0.0, 0.0];
        let q_target = [3.0, 1.0, 2.0, 7.0, 7.0, 7.0];
        let ddqn = td_targets(
            Algo::Ddqn,
            &[0.9, 0.9],
            &rewards,
            &terminated,
            &q_online,
            &q_target,
            3,
        );
        let dqn = td_targets(
            Algo::Dqn,
            &[0.9, 0.9],
            &rewards,
            &terminated,
            &q_online,
            &q_target,
            3,
        );
        // DDQN: 1 + 0.9 * Q_target(s'0, 2) = 1 + 0.9 * 2 = 2.8; DQN: 1 + 0.9 * 3 = 3.7.
        assert!((ddqn[0] - 2.8).abs() < 1e-6);
        assert!((dqn[0] - 3.7).abs() < 1e-6);
        // Terminal: no bootstrap for either.
        assert_eq!(ddqn[1], -1.0);
        assert_eq!(dqn[1], -1.0);
        // A three-step return bootstraps with its own discount, 0.9^3.
        let three = td_targets(
            Algo::Ddqn,
            &[0.729, 0.9],
            &rewards,
            &terminated,
            &q_online,
            &q_target,
            3,
        );
        assert!((three[0] - (1.0 + 0.729 * 2.0)).abs() < 1e-6);
        assert_eq!(three[1], -1.0);
    }
}
