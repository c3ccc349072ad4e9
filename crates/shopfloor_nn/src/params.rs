//! Named network parameters: an insertion-ordered store of candle `Var`s, and a builder that
//! creates them with PyTorch's default initialisation drawn from our own ChaCha stream.
//!
//! candle's CPU random generator cannot be seeded (`Device::Cpu.set_seed` fails), and
//! `candle_nn::VarMap` keeps its variables in a `HashMap`, so neither the values nor the order
//! of its parameters is reproducible. The store here is a `Vec`, and every value comes from a
//! [`SimRng`] the caller seeds: the same seed gives the same network, bit for bit.

use std::collections::BTreeMap;

use candle_core::{DType, Device, Tensor, Var};
use rand::RngExt;
use shopfloor_core::rng::SimRng;

use crate::NnError;

/// Parameters in creation order, each with a hierarchical name (`f1.weight`, `cnn.c2.bias`).
#[derive(Debug, Default)]
pub struct ParamStore {
    entries: Vec<(String, Var)>,
    index: BTreeMap<String, usize>,
    /// Most scalars [`ParamBuilder`] may create in this store, if bounded.
    limit: Option<usize>,
    /// Scalars created so far.
    claimed: usize,
}

impl ParamStore {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty store in which [`ParamBuilder`] creates at most `max_scalars` scalars in all,
    /// refusing a larger network before allocating it (a network a file describes cannot need
    /// more parameters than the file holds).
    pub fn with_limit(max_scalars: usize) -> Self {
        Self {
            limit: Some(max_scalars),
            ..Self::default()
        }
    }

    /// Counts a new parameter of `shape` against the limit; its number of scalars.
    fn claim(&mut self, shape: &[usize]) -> Result<usize, NnError> {
        let n = shape
            .iter()
            .try_fold(1usize, |a, &d| a.checked_mul(d))
            .ok_or_else(|| {
                NnError::Build(format!("a parameter of shape {shape:?} is too large"))
            })?;
        let total = self.claimed.saturating_add(n);
        if let Some(limit) = self.limit
            && total > limit
        {
            return Err(NnError::Build(format!(
                "the network needs more than {limit} parameters"
            )));
        }
        self.claimed = total;
        Ok(n)
    }

    /// Adds a parameter; names must be unique.
    pub fn insert(&mut self, name: String, var: Var) -> Result<(), NnError> {
        if self.index.contains_key(&name) {
            return Err(NnError::Build(format!("duplicate parameter name `{name}`")));
        }
        self.index.insert(name.clone(), self.entries.len());
        self.entries.push((name, var));
        Ok(())
    }

    /// The parameters in creation order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &Var)> {
        self.entries.iter().map(|(n, v)| (n.as_str(), v))
    }

    /// The variables in creation order (for the optimiser).
    pub fn vars(&self) -> Vec<Var> {
        self.entries.iter().map(|(_, v)| v.clone()).collect()
    }

    /// A parameter by name.
    pub fn get(&self, name: &str) -> Option<&Var> {
        self.index.get(name).map(|&i| &self.entries[i].1)
    }

    /// Number of parameter tensors.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are no parameters.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Total number of scalar parameters.
    pub fn num_scalars(&self) -> usize {
        self.entries.iter().map(|(_, v)| v.elem_count()).sum()
    }

    /// Copies every value from `other`, which must have the same names and shapes.
    pub fn copy_from(&self, other: &ParamStore) -> Result<(), NnError> {
        self.check_same_layout(other)?;
        for ((_, dst), (_, src)) in self.entries.iter().zip(&other.entries) {
            dst.set(src.as_tensor())?;
        }
        Ok(())
    }

    /// Checks that `other` has the same parameter names and shapes, in the same order.
    pub fn check_same_layout(&self, other: &ParamStore) -> Result<(), NnError> {
        if self.entries.len() != other.entries.len() {
            return Err(NnError::Build(format!(
                "parameter count differs: {} vs {}",
                self.entries.len(),
                other.entries.len()
            )));
        }
        for ((na, a), (nb, b)) in self.entries.iter().zip(&other.entries) {
            if na != nb || a.dims() != b.dims() {
                return Err(NnError::Build(format!(
                    "parameter `{na}` {:?} does not match `{nb}` {:?}",
                    a.dims(),
                    b.dims()
                )));
            }
        }
        Ok(())
    }

    /// The values as named tensors, with `prefix` before each name.
    pub fn named_tensors(&self, prefix: &str) -> Vec<(String, Tensor)> {
        self.entries
            .iter()
            .map(|(n, v)| (format!("{prefix}{n}"), v.as_detached_tensor()))
            .collect()
    }

    /// Sets every parameter from `lookup(prefix + name)`; every one must be present with the
    /// right shape.
    pub fn load_from(
        &self,
        prefix: &str,
        mut lookup: impl FnMut(&str) -> Option<Tensor>,
    ) -> Result<(), String> {
        for (name, var) in &self.entries {
            let key = format!("{prefix}{name}");
            let t = lookup(&key).ok_or_else(|| format!("tensor `{key}` is missing"))?;
            if t.dims() != var.dims() {
                return Err(format!(
                    "tensor `{key}` has shape {:?}, the network expects {:?}",
                    t.dims(),
                    var.dims()
                ));
            }
            if t.dtype() != DType::F32 {
                return Err(format!("tensor `{key}` is {:?}, expected f32", t.dtype()));
            }
            var.set(&t).map_err(|e| format!("setting `{key}`: {e}"))?;
        }
        Ok(())
    }
}

/// Creates parameters under a name prefix, initialised from a seeded stream.
pub struct ParamBuilder<'a> {
    store: &'a mut ParamStore,
    rng: &'a mut SimRng,
    prefix: String,
}

impl<'a> ParamBuilder<'a> {
    /// A builder at the root of `store`, drawing initial values from `rng`.
    pub fn new(store: &'a mut ParamStore, rng: &'a mut SimRng) -> Self {
        Self {
            store,
            rng,
            prefix: String::new(),
        }
    }

    /// A builder for the sub-namespace `name` (`vb.pp("c1")` in candle's terms).
    pub fn pp(&mut self, name: &str) -> ParamBuilder<'_> {
        ParamBuilder {
            store: self.store,
            rng: self.rng,
            prefix: format!("{}{name}.", self.prefix),
        }
    }

    /// A parameter of `shape` with values uniform in `[-bound, bound)`.
    pub fn uniform(&mut self, name: &str, shape: &[usize], bound: f32) -> Result<Var, NnError> {
        let n = self.store.claim(shape)?;
        let values: Vec<f32> = if bound > 0.0 {
            (0..n)
                .map(|_| self.rng.random_range(-bound..bound))
                .collect()
        } else {
            vec![0.0; n]
        };
        let t = Tensor::from_vec(values, shape, &Device::Cpu)?;
        let var = Var::from_tensor(&t)?;
        self.store
            .insert(format!("{}{name}", self.prefix), var.clone())?;
        Ok(var)
    }

    /// A parameter of `shape` filled with `value` (e.g. zero-initialised heads).
    pub fn constant(&mut self, name: &str, shape: &[usize], value: f32) -> Result<Var, NnError> {
        let n = self.store.claim(shape)?;
        let t = Tensor::from_vec(vec![value; n], shape, &Device::Cpu)?;
        let var = Var::from_tensor(&t)?;
        self.store
            .insert(format!("{}{name}", self.prefix), var.clone())?;
        Ok(var)
    }

    /// Weight `[out, fan_in / ...]` and bias `[out]` with PyTorch's default bounds
    /// (`1/sqrt(fan_in)` for both, what `kaiming_uniform_(a = sqrt(5))` amounts to).
    pub fn weight_and_bias(
        &mut self,
        weight_shape: &[usize],
        fan_in: usize,
    ) -> Result<(Var, Var), NnError> {
        let bound = 1.0 / (fan_in.max(1) as f32).sqrt();
        let w = self.uniform("weight", weight_shape, bound)?;
        let b = self.uniform("bias", &weight_shape[..1], bound)?;
        Ok((w, b))
    }
}
