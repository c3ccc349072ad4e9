//! The uniform experience-replay buffer, its batch sampler, and its file format for checkpoints.
//!
//! Each observation is stored once (images as 8-bit conv1 patches, see [`crate::encode`]);
//! a transition refers to its two observations by id. Consecutive transitions of an episode
//! share an observation, so the buffer holds about one image per transition instead of two
//! (10.8 KB per transition for a `[3, 64, 64]` stack). The observation ring is a quarter larger
//! than the transition ring; a transition whose observations were overwritten (only possible
//! with episodes shorter than four steps on average) is never sampled.
//!
//! The sampler writes batches straight in the network's input layout (patches, `f32`), so an
//! update does no im2col of its own.
//!
//! **Multi-step returns** ([`ReplayBuffer::with_returns`]): a sampled transition is extended
//! along its episode, `r_0 + γ r_1 + … + γ^(k-1) r_(k-1)` with `s_k` to bootstrap from and `γ^k`
//! as its discount, for `k` up to `n`. The next transition of an episode is the one that starts
//! at this one's next observation (observation ids are unique), found through an index from
//! observation slot to transition; the chain stops at a termination, at a time-limit end (no
//! transition starts at an episode's last observation) and at the newest transitions, whose
//! successors are not collected yet. The index is derived from the transitions alone, so the
//! file format is the one-step buffer's and a restored buffer samples alike.

use std::io::{Read, Write};

use candle_core::{Device, Tensor};
use rand::RngExt;
use shopfloor_core::rng::SimRng;

use crate::encode::ImageEncoder;
use crate::net::NetInput;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Transition {
    s: u64,
    s2: u64,
    action: u32,
    reward: f32,
    terminated: bool,
}

/// A uniform replay buffer of `(s, a, r, terminated, s')`.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    image_bytes: usize,
    vector_len: usize,
    obs_cap: usize,
    images: Vec<u8>,
    vectors: Vec<f32>,
    next_obs: u64,
    cap: usize,
    transitions: Vec<Transition>,
    head: usize,
    n_step: usize,
    gamma: f32,
    /// Multi-step returns only: per observation slot, the position of the transition that
    /// starts at the observation in it (`NO_TRANSITION` when none was pushed).
    starts_at: Vec<usize>,
}

const NO_TRANSITION: usize = usize::MAX;

/// A sampled batch in network input layout.
#[derive(Debug, Clone)]
pub struct Batch {
    /// States.
    pub s: NetInput,
    /// Actions `(B)` as `u32`.
    pub actions: Tensor,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// 1 where the episode terminated at `s'` (no bootstrap), else 0. Truncation is not
    /// termination.
    pub terminated: Vec<f32>,
    /// The discount of each transition's bootstrap: `γ` for one step, `γ^k` for `k` rewards.
    pub discounts: Vec<f32>,
    /// Next states.
    pub s2: NetInput,
}

/// Why a replay file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Reading or writing failed.
    #[error("replay file: {0}")]
    Io(#[from] std::io::Error),
    /// Not a replay file, or one for other shapes.
    #[error("replay file: {0}")]
    Format(String),
}

const MAGIC: &[u8; 8] = b"SFREPLAY";
const VERSION: u32 = 1;

impl ReplayBuffer {
    /// A buffer of `capacity` transitions for observations with `image_bytes` encoded image
    /// bytes (0 without an image) and `vector_len` vector values.
    pub fn new(capacity: usize, image_bytes: usize, vector_len: usize) -> Self {
        let obs_cap = capacity + capacity / 4 + 16;
        Self {
            image_bytes,
            vector_len,
            obs_cap,
            images: Vec::new(),
            vectors: Vec::new(),
            next_obs: 0,
            cap: capacity,
            transitions: Vec::new(),
            head: 0,
            n_step: 1,
            gamma: 0.99,
            starts_at: Vec::new(),
        }
    }

    /// Samples `n_step`-step returns discounted by `gamma` (1: one-step transitions, the
    /// default; `gamma` is then the discount of every transition).
    pub fn with_returns(mut self, n_step: usize, gamma: f32) -> Self {
        self.n_step = n_step.max(1);
        self.gamma = gamma;
        self.starts_at.clear();
        if self.n_step > 1 {
            self.starts_at = vec![NO_TRANSITION; self.obs_cap];
            for pos in 0..self.transitions.len() {
                let slot = self.obs_slot(self.transitions[pos].s);
                // Oldest first, so a slot used twice keeps its newer transition.
                let newer = self.starts_at[slot] == NO_TRANSITION
                    || self.transitions[self.starts_at[slot]].s < self.transitions[pos].s;
                if newer {
                    self.starts_at[slot] = pos;
                }
            }
        }
        self
    }

    fn obs_slot(&self, id: u64) -> usize {
        (id % self.obs_cap as u64) as usize
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.transitions.len()
    }

    /// Whether no transition is stored.
    pub fn is_empty(&self) -> bool {
        self.transitions.is_empty()
    }

    /// Capacity in transitions.
    pub fn capacity(&self) -> usize {
        self.cap
    }

    /// Bytes of observation storage in use.
    pub fn memory_bytes(&self) -> usize {
        self.images.len() + self.vectors.len() * 4 + self.transitions.len() * 32
    }

    /// Stores an observation and returns its id.
    pub fn push_obs(&mut self, image: &[u8], vector: &[f32]) -> u64 {
        debug_assert_eq!(image.len(), self.image_bytes);
        debug_assert_eq!(vector.len(), self.vector_len);
        let id = self.next_obs;
        let slot = (id % self.obs_cap as u64) as usize;
        if self.images.len() < (slot + 1) * self.image_bytes
            || self.vectors.len() < (slot + 1) * self.vector_len
        {
            self.images.extend_from_slice(image);
            self.vectors.extend_from_slice(vector);
        } else {
            self.images[slot * self.image_bytes..(slot + 1) * self.image_bytes]
                .copy_from_slice(image);
            self.vectors[slot * self.vector_len..(slot + 1) * self.vector_len]
                .copy_from_slice(vector);
        }
        self.next_obs += 1;
        id
    }

    /// The stored observation `id`, if it is still in the ring.
    pub fn obs(&self, id: u64) -> Option<(&[u8], &[f32])> {
        if !self.alive(id) {
            return None;
        }
        let slot = (id % self.obs_cap as u64) as usize;
        Some((
            &self.images[slot * self.image_bytes..(slot + 1) * self.image_bytes],
            &self.vectors[slot * self.vector_len..(slot + 1) * self.vector_len],
        ))
    }

    fn alive(&self, id: u64) -> bool {
        id < self.next_obs && id + self.obs_cap as u64 >= self.next_obs
    }

    /// Stores a transition between two stored observations, evicting the oldest when full.
    pub fn push(&mut self, s: u64, action: usize, reward: f32, terminated: bool, s2: u64) {
        let t = Transition {
            s,
            s2,
            action: action as u32,
            reward,
            terminated,
        };
        let pos = if self.transitions.len() < self.cap {
            self.transitions.push(t);
            self.transitions.len() - 1
        } else {
            let pos = self.head;
            self.transitions[pos] = t;
            self.head = (self.head + 1) % self.cap;
            pos
        };
        if !self.starts_at.is_empty() {
            let slot = self.obs_slot(s);
            self.starts_at[slot] = pos;
        }
    }

    /// The transition that starts at observation `id`, if it is stored.
    fn starting_at(&self, id: u64) -> Option<&Transition> {
        let pos = *self.starts_at.get(self.obs_slot(id))?;
        let t = self.transitions.get(pos)?;
        // The slot may hold a later observation's transition, or its transition was evicted.
        (t.s == id).then_some(t)
    }

    /// Transition `first` extended along its episode to at most `n_step` rewards: the return,
    /// the observation to bootstrap from, whether the episode terminated there, the discount.
    fn extend(&self, first: &Transition) -> (f32, u64, bool, f32) {
        let (mut ret, mut last, mut terminated) = (first.reward, first.s2, first.terminated);
        let mut discount = self.gamma;
        for _ in 1..self.n_step {
            if terminated {
                break;
            }
            let Some(t) = self.starting_at(last) else {
                break;
            };
            if !self.alive(t.s2) {
                break;
            }
            ret += discount * t.reward;
            discount *= self.gamma;
            last = t.s2;
            terminated = t.terminated;
        }
        (ret, last, terminated, discount)
    }

    fn sample_index(&self, rng: &mut SimRng) -> usize {
        let n = self.transitions.len();
        for _ in 0..64 {
            // Logical index (oldest first), so a buffer restored from a file samples alike.
            let i = (self.head + rng.random_range(0..n)) % n;
            let t = &self.transitions[i];
            if self.alive(t.s) && self.alive(t.s2) {
                return i;
            }
        }
        // Pathologically short episodes: fall back to the newest transition, always alive.
        (self.head + n - 1) % n
    }

    /// Draws `batch` transitions uniformly (with replacement) from `rng`, in network layout.
    /// `encoder` decodes the images (it must match the stored image bytes).
    pub fn sample(
        &self,
        rng: &mut SimRng,
        batch: usize,
        encoder: Option<&ImageEncoder>,
    ) -> candle_core::Result<Batch> {
        if self.transitions.is_empty() {
            candle_core::bail!("cannot sample from an empty replay buffer");
        }
        let idx: Vec<usize> = (0..batch).map(|_| self.sample_index(rng)).collect();
        let mut img = [Vec::new(), Vec::new()];
        let mut vec = [
            Vec::with_capacity(batch * self.vector_len),
            Vec::with_capacity(batch * self.vector_len),
        ];
        if let Some(enc) = encoder {
            for v in &mut img {
                v.resize(batch * self.image_bytes, 0.0);
            }
            debug_assert_eq!(enc.encoded_len(), self.image_bytes);
        }
        let mut actions = Vec::with_capacity(batch);
        let mut rewards = Vec::with_capacity(batch);
        let mut terminated = Vec::with_capacity(batch);
        let mut discounts = Vec::with_capacity(batch);
        for (k, &i) in idx.iter().enumerate() {
            let t = self.transitions[i];
            let (reward, s2, done, discount) = self.extend(&t);
            for (j, id) in [t.s, s2].into_iter().enumerate() {
                let (bytes, v) = self.obs(id).expect("sampled transitions are alive");
                if let Some(enc) = encoder {
                    enc.decode_to(
                        bytes,
                        &mut img[j][k * self.image_bytes..(k + 1) * self.image_bytes],
                    );
                }
                vec[j].extend_from_slice(v);
            }
            actions.push(t.action);
            rewards.push(reward);
            terminated.push(if done { 1.0 } else { 0.0 });
            discounts.push(discount);
        }
        let [img_s, img_s2] = img;
        let [vec_s, vec_s2] = vec;
        let make = |img: Vec<f32>, v: Vec<f32>| -> candle_core::Result<NetInput> {
            let image = match encoder {
                Some(enc) => {
                    let g = enc.geometry();
                    Some(Tensor::from_vec(
                        img,
                        (batch * g.patches(), g.patch_len()),
                        &Device::Cpu,
                    )?)
                }
                None => None,
            };
            let vector = if self.vector_len > 0 {
                Some(Tensor::from_vec(v, (batch, self.vector_len), &Device::Cpu)?)
            } else {
                None
            };
            Ok(NetInput {
                batch,
                image,
                vector,
            })
        };
        Ok(Batch {
            s: make(img_s, vec_s)?,
            actions: Tensor::from_vec(actions, batch, &Device::Cpu)?,
            rewards,
            terminated,
            discounts,
            s2: make(img_s2, vec_s2)?,
        })
    }

    /// Writes the buffer's contents (observations still alive, transitions oldest first).
    pub fn write_to(&self, w: &mut impl Write) -> std::io::Result<()> {
        let stored = self.next_obs.min(self.obs_cap as u64);
        let first = self.next_obs - stored;
        w.write_all(MAGIC)?;
        w.write_all(&VERSION.to_le_bytes())?;
        for x in [
            self.image_bytes as u64,
            self.vector_len as u64,
            self.cap as u64,
            self.obs_cap as u64,
            self.next_obs,
            stored,
            self.transitions.len() as u64,
        ] {
            w.write_all(&x.to_le_bytes())?;
        }
        for id in first..self.next_obs {
            let (img, _) = self.obs(id).expect("alive by construction");
            w.write_all(img)?;
        }
        let mut buf = Vec::with_capacity(self.vector_len * 4);
        for id in first..self.next_obs {
            let (_, v) = self.obs(id).expect("alive by construction");
            buf.clear();
            for x in v {
                buf.extend_from_slice(&x.to_le_bytes());
            }
            w.write_all(&buf)?;
        }
        let n = self.transitions.len();
        for k in 0..n {
            let t = &self.transitions[(self.head + k) % n.max(1)];
            w.write_all(&t.s.to_le_bytes())?;
            w.write_all(&t.s2.to_le_bytes())?;
            w.write_all(&t.action.to_le_bytes())?;
            w.write_all(&t.reward.to_le_bytes())?;
            w.write_all(&[t.terminated as u8])?;
        }
        Ok(())
    }

    /// Reads a buffer written by [`write_to`](Self::write_to); its shapes and capacity must be
    /// those given.
    pub fn read_from(
        r: &mut impl Read,
        capacity: usize,
        image_bytes: usize,
        vector_len: usize,
    ) -> Result<Self, ReplayError> {
        let mut magic = [0u8; 8];
        r.read_exact(&mut magic)?;
        if &magic != MAGIC {
            return Err(ReplayError::Format("not a shopfloor replay file".into()));
        }
        let mut b4 = [0u8; 4];
        r.read_exact(&mut b4)?;
        if u32::from_le_bytes(b4) != VERSION {
            return Err(ReplayError::Format(format!(
                "version {} is not supported (expected {VERSION})",
                u32::from_le_bytes(b4)
            )));
        }
        let mut head = [0u64; 7];
        for h in &mut head {
            let mut b = [0u8; 8];
            r.read_exact(&mut b)?;
            *h = u64::from_le_bytes(b);
        }
        let [ib, vl, cap, obs_cap, next_obs, stored, n] = head;
        let mut buf = Self::new(capacity, image_bytes, vector_len);
        if (ib, vl, cap, obs_cap)
            != (
                image_bytes as u64,
                vector_len as u64,
                capacity as u64,
                buf.obs_cap as u64,
            )
            || stored > obs_cap
            || stored > next_obs
            || n > cap
        {
            return Err(ReplayError::Format(format!(
                "shapes do not match the run (file: image {ib} B, vector {vl}, capacity {cap}; \
                 run: image {image_bytes} B, vector {vector_len}, capacity {capacity})"
            )));
        }
        let stored = stored as usize;
        let mut images = vec![0u8; stored * image_bytes];
        r.read_exact(&mut images)?;
        let mut raw = vec![0u8; stored * vector_len * 4];
        r.read_exact(&mut raw)?;
        let vectors: Vec<f32> = raw
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        buf.next_obs = next_obs - stored as u64;
        if buf.next_obs > 0 {
            // The ring had wrapped: every slot is in use and the oldest observation is not in
            // slot 0, so lay out the whole ring and let each one go to its own slot.
            buf.images = vec![0; buf.obs_cap * image_bytes];
            buf.vectors = vec![0.0; buf.obs_cap * vector_len];
        }
        for k in 0..stored {
            buf.push_obs(
                &images[k * image_bytes..(k + 1) * image_bytes],
                &vectors[k * vector_len..(k + 1) * vector_len],
            );
        }
        let mut rec = [0u8; 25];
        for _ in 0..n {
            r.read_exact(&mut rec)?;
            let u64_at = |o: usize| u64::from_le_bytes(rec[o..o + 8].try_into().expect("8 bytes"));
            let s = u64_at(0);
            let s2 = u64_at(8);
            let action = u32::from_le_bytes(rec[16..20].try_into().expect("4 bytes"));
            let reward = f32::from_le_bytes(rec[20..24].try_into().expect("4 bytes"));
            buf.push(s, action as usize, reward, rec[24] != 0, s2);
        }
        let mut rest = [0u8; 1];
        if r.read(&mut rest)? != 0 {
            return Err(ReplayError::Format(
                "trailing bytes after the transitions".into(),
            ));
        }
        Ok(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shopfloor_core::rng::derive_rng;

    fn filled() -> ReplayBuffer {
        let mut b = ReplayBuffer::new(8, 2, 1);
        let mut prev = b.push_obs(&[0, 0], &[0.0]);
        for i in 1..20u8 {
            let id = b.push_obs(&[i, i], &[i as f32]);
            b.push(prev, (i % 3) as usize, i as f32, i % 5 == 0, id);
            prev = if i % 5 == 0 {
                b.push_obs(&[100 + i, 0], &[-1.0])
            } else {
                id
            };
        }
        b
    }

    #[test]
    fn keeps_the_newest_transitions() {
        let b = filled();
        assert_eq!(b.len(), 8);
        let rewards: Vec<f32> = (0..8)
            .map(|k| b.transitions[(b.head + k) % 8].reward)
            .collect();
        assert_eq!(rewards, (12..20).map(|i| i as f32).collect::<Vec<_>>());
    }

    #[test]
    fn samples_consistent_pairs() {
        let b = filled();
        let mut rng = derive_rng(1, 0, "learn.replay");
        let batch = b.sample(&mut rng, 16, None).unwrap();
        let s = batch
            .s
            .vector
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let s2 = batch
            .s2
            .vector
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        for k in 0..16 {
            // s' of reward i is observation i; s is i-1 unless an episode started in between.
            assert_eq!(s2[k], batch.rewards[k]);
            assert!(s[k] == batch.rewards[k] - 1.0 || s[k] == -1.0);
        }
    }

    #[test]
    fn file_round_trip() {
        let b = filled();
        let mut bytes = Vec::new();
        b.write_to(&mut bytes).unwrap();
        let back = ReplayBuffer::read_from(&mut bytes.as_slice(), 8, 2, 1).unwrap();
        let mut again = Vec::new();
        back.write_to(&mut again).unwrap();
        assert_eq!(bytes, again);
        let (mut r1, mut r2) = (derive_rng(2, 0, "x"), derive_rng(2, 0, "x"));
        let a = b.sample(&mut r1, 5, None).unwrap();
        let c = back.sample(&mut r2, 5, None).unwrap();
        assert_eq!(a.rewards, c.rewards);
        assert!(ReplayBuffer::read_from(&mut bytes.as_slice(), 9, 2, 1).is_err());
        assert!(ReplayBuffer::read_from(&mut &bytes[..bytes.len() - 3], 8, 2, 1).is_err());
    }

    #[test]
    fn a_wrapped_ring_restores_to_the_same_slots() {
        // Found by tests/chaos.rs: a run resumed after the observation ring had wrapped put
        // the observations in the wrong slots (and panicked on the next push).
        let fill = |b: &mut ReplayBuffer, from: u8, to: u8| {
            for i in from..to {
                let s = b.push_obs(&[i, 0], &[i as f32]);
                let s2 = b.push_obs(&[i, 1], &[i as f32 + 0.5]);
                b.push(s, 0, i as f32, false, s2);
            }
        };
        let mut b = ReplayBuffer::new(8, 2, 1);
        fill(&mut b, 0, 23); // 46 observations through a ring of 26
        let mut bytes = Vec::new();
        b.write_to(&mut bytes).unwrap();
        let mut back = ReplayBuffer::read_from(&mut bytes.as_slice(), 8, 2, 1).unwrap();
        for id in 0..b.next_obs {
            assert_eq!(back.obs(id), b.obs(id), "observation {id}");
        }
        fill(&mut b, 23, 40);
        fill(&mut back, 23, 40);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        b.write_to(&mut x).unwrap();
        back.write_to(&mut y).unwrap();
        assert_eq!(x, y);
        let (mut r1, mut r2) = (derive_rng(3, 0, "x"), derive_rng(3, 0, "x"));
        let (p, q) = (
            b.sample(&mut r1, 6, None).unwrap(),
            back.sample(&mut r2, 6, None).unwrap(),
        );
        assert_eq!(p.rewards, q.rewards);
        let v = |n: &NetInput| {
            n.vector
                .as_ref()
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        };
        assert_eq!(v(&p.s2), v(&q.s2));
    }

    /// What [`ReplayBuffer::extend`] should give, by a linear search for each successor.
    fn extend_by_search(b: &ReplayBuffer, first: &Transition) -> (f32, u64, bool, f32) {
        let (mut ret, mut last, mut done, mut discount) =
            (first.reward, first.s2, first.terminated, b.gamma);
        for _ in 1..b.n_step {
            let next = b.transitions.iter().find(|t| t.s == last);
            match next {
                Some(t) if !done && b.alive(t.s2) => {
                    ret += discount * t.reward;
                    discount *= b.gamma;
                    last = t.s2;
                    done = t.terminated;
                }
                _ => break,
            }
        }
        (ret, last, done, discount)
    }

    #[test]
    fn multi_step_returns_follow_each_episode_through_interleaved_environments() {
        let mut b = ReplayBuffer::new(16, 0, 1).with_returns(3, 0.5);
        let obs = |b: &mut ReplayBuffer, label: f32| b.push_obs(&[], &[label]);
        // Two environments step in lock step: A never ends, B terminates at its second step.
        let (a0, b0) = (obs(&mut b, 0.0), obs(&mut b, 100.0));
        let a1 = obs(&mut b, 1.0);
        b.push(a0, 0, 1.0, false, a1);
        let b1 = obs(&mut b, 101.0);
        b.push(b0, 0, 10.0, false, b1);
        let a2 = obs(&mut b, 2.0);
        b.push(a1, 0, 2.0, false, a2);
        let b2 = obs(&mut b, 102.0);
        b.push(b1, 0, 20.0, true, b2);
        let a3 = obs(&mut b, 3.0);
        b.push(a2, 0, 3.0, false, a3);
        let a4 = obs(&mut b, 4.0);
        b.push(a3, 0, 4.0, false, a4);
        let at = |s: u64| *b.transitions.iter().find(|t| t.s == s).unwrap();
        // Three rewards, then the bootstrap from a3 discounted by 0.5^3.
        assert_eq!(
            b.extend(&at(a0)),
            (1.0 + 0.5 * 2.0 + 0.25 * 3.0, a3, false, 0.125)
        );
        // The termination ends B's chain.
        assert_eq!(b.extend(&at(b0)), (10.0 + 0.5 * 20.0, b2, true, 0.25));
        assert_eq!(b.extend(&at(b1)), (20.0, b2, true, 0.5));
        // The newest transitions have no successors yet.
        assert_eq!(b.extend(&at(a2)), (3.0 + 0.5 * 4.0, a4, false, 0.25));
        assert_eq!(b.extend(&at(a3)), (4.0, a4, false, 0.5));
        // The batch carries the return, the bootstrap observation and its discount.
        let mut rng = derive_rng(4, 0, "x");
        let batch = b.sample(&mut rng, 32, None).unwrap();
        let s2 = batch.s2.vector.unwrap().flatten_all().unwrap();
        // (return, bootstrap observation's label, discount) of each of the six transitions.
        let six = [
            (2.75, 3.0, 0.125),
            (4.5, 4.0, 0.125),
            (5.0, 4.0, 0.25),
            (4.0, 4.0, 0.5),
            (20.0, 102.0, 0.25),
            (20.0, 102.0, 0.5),
        ];
        let labels = s2.to_vec1::<f32>().unwrap();
        for (k, &label) in labels.iter().enumerate() {
            let got = (batch.rewards[k], label, batch.discounts[k]);
            assert!(six.contains(&got), "sampled {got:?}");
        }
    }

    #[test]
    fn one_step_sampling_discounts_every_transition_by_gamma() {
        let b = filled().with_returns(1, 0.9);
        let mut rng = derive_rng(1, 0, "learn.replay");
        let batch = b.sample(&mut rng, 16, None).unwrap();
        assert!(batch.discounts.iter().all(|&d| d == 0.9));
        // The same draws and rewards as the buffer without returns set.
        let mut rng = derive_rng(1, 0, "learn.replay");
        assert_eq!(
            filled().sample(&mut rng, 16, None).unwrap().rewards,
            batch.rewards
        );
    }

    #[test]
    fn multi_step_returns_survive_wrapped_rings_and_a_file_round_trip() {
        // Episodes of 1 to 6 steps through rings that wrap many times: every stored
        // transition extends as a linear search says, before and after a round trip.
        let mut b = ReplayBuffer::new(8, 1, 1).with_returns(4, 0.9);
        let mut s = b.push_obs(&[0], &[0.0]);
        let mut len = 0;
        for i in 1..200u32 {
            let s2 = b.push_obs(&[i as u8], &[i as f32]);
            len += 1;
            let ends = len > i % 6;
            b.push(s, 0, i as f32, ends && i % 2 == 0, s2);
            s = if ends {
                len = 0;
                b.push_obs(&[0], &[-1.0])
            } else {
                s2
            };
            for t in &b.transitions {
                if b.alive(t.s) && b.alive(t.s2) {
                    assert_eq!(b.extend(t), extend_by_search(&b, t), "after step {i}");
                }
            }
        }
        let mut bytes = Vec::new();
        b.write_to(&mut bytes).unwrap();
        let back = ReplayBuffer::read_from(&mut bytes.as_slice(), 8, 1, 1)
            .unwrap()
            .with_returns(4, 0.9);
        let (mut r1, mut r2) = (derive_rng(5, 0, "x"), derive_rng(5, 0, "x"));
        let (p, q) = (
            b.sample(&mut r1, 32, None).unwrap(),
            back.sample(&mut r2, 32, None).unwrap(),
        );
        assert!(q.discounts.iter().any(|&d| d < 0.9 * 0.9 * 0.9 + 1e-6));
        assert_eq!((p.rewards, p.discounts), (q.rewards, q.discounts));
    }
}
