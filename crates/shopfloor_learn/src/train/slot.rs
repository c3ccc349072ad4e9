//! One collecting environment ([`Slot`]): its env, its current and next observation (encoded
//! as the replay buffer stores them), the last transition, and its unfinished episode's
//! running figures and actions (saved in checkpoints so resume can replay the episode).

use std::sync::Arc;

use shopfloor_core::navigation::Navigator;
use shopfloor_core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor_core::{Env, EnvError};

use crate::checkpoint::SlotState;
use crate::encode::ImageEncoder;

/// One collecting environment.
pub(super) struct Slot {
    pub(super) env: Env,
    /// The seed-episode index of the episode it is running.
    pub(super) episode: u64,
    /// The replay buffer's id of its current observation.
    pub(super) obs_id: u64,
    pub(super) enc: Vec<u8>,
    pub(super) vec: Vec<f32>,
    pub(super) next_enc: Vec<u8>,
    pub(super) next_vec: Vec<f32>,
    pub(super) action: usize,
    pub(super) reward: f64,
    pub(super) terminated: bool,
    pub(super) done: bool,
    pub(super) error: Option<EnvError>,
    /// The episode it starts at the next reset, once its current one is done.
    pub(super) pending_reset: Option<u64>,
    pub(super) ep_reward: f64,
    pub(super) loss_sum: f64,
    pub(super) loss_n: u64,
    pub(super) actions: Vec<u8>,
    /// The guide's navigator and the `(seed, episode)` world it is of (guided exploration,
    /// `exploration.guide`); `None` inside when the world's gates cannot be routed.
    guide_navigator: Option<GuideNavigator>,
}

/// A world's `(seed, episode)` and its navigator (`None` when its gates cannot be routed).
type GuideNavigator = ((u64, u64), Option<Arc<Navigator>>);

/// Copies `env`'s observation: the image encoded into `enc` (when there is an encoder), the
/// vector into `vec`.
pub(super) fn capture(
    env: &Env,
    encoder: Option<&ImageEncoder>,
    enc: &mut Vec<u8>,
    vec: &mut Vec<f32>,
) {
    let obs = env.observation();
    if let Some(e) = encoder {
        enc.resize(e.encoded_len(), 0);
        e.encode(&obs.image, enc);
    }
    vec.clear();
    vec.extend_from_slice(&obs.vector);
}

impl Slot {
    pub(super) fn new(env: Env) -> Self {
        Self {
            env,
            episode: 0,
            obs_id: 0,
            enc: Vec::new(),
            vec: Vec::new(),
            next_enc: Vec::new(),
            next_vec: Vec::new(),
            action: 0,
            reward: 0.0,
            terminated: false,
            done: false,
            error: None,
            pending_reset: None,
            ep_reward: 0.0,
            loss_sum: 0.0,
            loss_n: 0,
            actions: Vec::new(),
            guide_navigator: None,
        }
    }

    /// The scripted gate follower's action now. The follower is fresh at every call (it plans
    /// from the current pose), so the action depends only on the environment's state: a resumed
    /// run, which rebuilds the state by replaying actions, guides exactly as the first did.
    pub(super) fn guide_action(&mut self) -> usize {
        let id = self.env.episode_id();
        let navigator = match &self.guide_navigator {
            Some((built_for, navigator)) if *built_for == id => navigator.clone(),
            _ => {
                let navigator = Navigator::new(self.env.floor_map(), self.env.scenario())
                    .ok()
                    .map(Arc::new);
                self.guide_navigator = Some((id, navigator.clone()));
                navigator
            }
        };
        let mut follower =
            navigator.map_or_else(ScriptedPolicy::default, ScriptedPolicy::with_navigator);
        let ctx = PolicyContext::from_env(&self.env);
        follower.reset(&ctx);
        follower.act(self.env.observation(), &ctx)
    }

    /// Steps the env with `self.action`, keeping the transition and the next observation (or
    /// the error, for the caller to raise in environment order).
    pub(super) fn step(&mut self, encoder: Option<&ImageEncoder>) {
        match self.env.step(self.action) {
            Ok(s) => {
                self.reward = s.reward;
                self.terminated = s.terminated;
                self.done = s.terminated || s.truncated;
                capture(&self.env, encoder, &mut self.next_enc, &mut self.next_vec);
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Resets the env into its pending episode, if it has one.
    pub(super) fn reset(&mut self, seed: u64, encoder: Option<&ImageEncoder>) {
        if let Some(ep) = self.pending_reset {
            self.env.reset_episode(seed, ep);
            capture(&self.env, encoder, &mut self.enc, &mut self.vec);
        }
    }

    /// Starts the running figures of episode `episode`.
    pub(super) fn start_episode(&mut self, episode: u64) {
        self.episode = episode;
        self.ep_reward = 0.0;
        self.loss_sum = 0.0;
        self.loss_n = 0;
        self.actions.clear();
        self.pending_reset = None;
    }

    /// What a checkpoint saves of it.
    pub(super) fn state(&self) -> SlotState {
        SlotState {
            episode: self.episode,
            obs_id: self.obs_id,
            actions: self.actions.clone(),
            reward: self.ep_reward,
            loss_sum: self.loss_sum,
            loss_n: self.loss_n,
        }
    }
}
