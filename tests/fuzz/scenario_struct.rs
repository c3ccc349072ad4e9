//! Target (b): generated scenario structures. A bundled scenario's serde tree (every default
//! written out) gets random edits (a leaf replaced by an edge value, a list item removed or
//! duplicated, a list cleared), is read back through the schema and validated. Every issue must
//! name a field; a scenario that validates must build an `Env` with the standard plugins, reset
//! and run a few steps without a panic and with finite observations and rewards.

use proptest::prelude::*;
use proptest::sample::Index;
use serde_json::Value;
use shopfloor_core::Env;
use shopfloor_core::scenario::{Scenario, validate};

use crate::corpus::{SCENARIOS, pick};
use crate::harness::fuzz;
use crate::located;

/// One edit of a scenario's serde tree.
#[derive(Debug, Clone)]
pub enum Edit {
    /// Replace the leaf (number, string, bool, null) at an index of the leaves.
    Leaf(Index, Value),
    /// Scale a numeric leaf.
    Scale(Index, f64),
    /// Remove an item of a list.
    Remove(Index, Index),
    /// Append a copy of an item of a list.
    Duplicate(Index, Index),
    /// Empty a list.
    Clear(Index),
}

fn value() -> impl Strategy<Value = Value> {
    let numbers = [
        0.0,
        -0.0,
        -1.0,
        1.0,
        0.5,
        2.0,
        3.0,
        1e-300,
        1e-9,
        1e9,
        1e12,
        1e300,
        -1e300,
        4294967296.0,
        1.8446744073709552e19,
        65536.0,
        1000.0,
        -1000.0,
    ];
    prop_oneof![
        4 => prop::sample::select(numbers.to_vec()).prop_map(|x| serde_json::json!(x)),
        2 => (-50.0..50.0f64).prop_map(|x| serde_json::json!(x)),
        2 => (0u64..2000).prop_map(|x| serde_json::json!(x)),
        1 => any::<u64>().prop_map(|x| serde_json::json!(x)),
        1 => any::<i64>().prop_map(|x| serde_json::json!(x)),
        1 => any::<bool>().prop_map(Value::Bool),
        1 => Just(Value::Null),
        1 => prop::sample::select(vec!["", "x", "Oracle", "Off", "Box", "late", "/", "../none"])
            .prop_map(|s| Value::String(s.to_string())),
    ]
}

/// One edit.
pub fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        6 => (any::<Index>(), value()).prop_map(|(i, v)| Edit::Leaf(i, v)),
        3 => (any::<Index>(), prop::sample::select(vec![-1.0, 0.0, 0.1, 0.5, 2.0, 10.0, 1e6]))
            .prop_map(|(i, f)| Edit::Scale(i, f)),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::Remove(a, b)),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::Duplicate(a, b)),
        1 => any::<Index>().prop_map(Edit::Clear),
    ]
}

/// JSON pointers of every leaf and of every list in `v`, in document order.
fn walk(v: &Value, at: &str, leaves: &mut Vec<String>, lists: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                walk(c, &format!("{at}/{k}"), leaves, lists);
            }
        }
        Value::Array(items) => {
            lists.push(at.to_string());
            for (i, c) in items.iter().enumerate() {
                walk(c, &format!("{at}/{i}"), leaves, lists);
            }
        }
        _ => leaves.push(at.to_string()),
    }
}

/// Applies `edit` to `tree`.
pub fn apply_edit(tree: &mut Value, edit: &Edit) {
    let (mut leaves, mut lists) = (Vec::new(), Vec::new());
    walk(tree, "", &mut leaves, &mut lists);
    let list = |tree: &mut Value, i: &Index| -> Option<Vec<Value>> {
        let p = lists.get(i.index(lists.len().max(1)))?;
        tree.pointer_mut(p)?.as_array_mut().map(std::mem::take)
    };
    let put_back = |tree: &mut Value, i: &Index, items: Vec<Value>| {
        let p = &lists[i.index(lists.len())];
        *tree.pointer_mut(p).unwrap() = Value::Array(items);
    };
    match edit {
        Edit::Leaf(i, v) if !leaves.is_empty() => {
            *tree.pointer_mut(&leaves[i.index(leaves.len())]).unwrap() = v.clone();
        }
        Edit::Scale(i, f) if !leaves.is_empty() => {
            let slot = tree.pointer_mut(&leaves[i.index(leaves.len())]).unwrap();
            if let Some(x) = slot.as_f64() {
                *slot = serde_json::json!(x * f);
            }
        }
        Edit::Remove(l, k) | Edit::Duplicate(l, k) => {
            if let Some(mut items) = list(tree, l) {
                if !items.is_empty() {
                    let k = k.index(items.len());
                    if matches!(edit, Edit::Remove(..)) {
                        items.remove(k);
                    } else {
                        items.push(items[k].clone());
                    }
                }
                put_back(tree, l, items);
            }
        }
        Edit::Clear(l) if list(tree, l).is_some() => put_back(tree, l, Vec::new()),
        _ => {}
    }
}

/// A few steps of `env` with `actions` (taken modulo the action count): no panic, finite
/// observations and rewards, errors only where the API documents them.
pub fn run_steps(env: &mut Env, seed: u64, actions: &[usize]) -> Result<(), String> {
    let n = env.scenario().actions.len();
    let (obs, _) = env.reset(Some(seed));
    finite_observation(obs, "after reset")?;
    for (t, a) in actions.iter().enumerate() {
        let step = env
            .step(a % n)
            .map_err(|e| format!("step {t} of a running episode failed: {e}"))?;
        if !step.reward.is_finite() {
            return Err(format!("step {t}: reward {}", step.reward));
        }
        finite_observation(step.observation, &format!("step {t}"))?;
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(())
}

/// Every value of an observation is finite; image values lie in `[0, 1]`.
pub fn finite_observation(
    obs: &shopfloor_core::observation::Observation,
    when: &str,
) -> Result<(), String> {
    if let Some((i, x)) = obs.vector.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(format!("{when}: observation vector[{i}] = {x}"));
    }
    if let Some((i, x)) = obs
        .image
        .iter()
        .enumerate()
        .find(|(_, x)| !(0.0..=1.0).contains(*x))
    {
        return Err(format!("{when}: observation image[{i}] = {x}"));
    }
    Ok(())
}

type Input = (Index, Vec<Edit>, u64, Vec<usize>);

fn case((file, edits, seed, actions): Input) -> Result<(), String> {
    let (name, text) = pick(&SCENARIOS, &file);
    let base = Scenario::from_ron_str(text, name).map_err(|e| e.to_string())?;
    let mut tree = serde_json::to_value(&base).map_err(|e| e.to_string())?;
    for e in &edits {
        apply_edit(&mut tree, e);
    }
    let Ok(mut s) = serde_json::from_value::<Scenario>(tree) else {
        return Ok(()); // the schema rejects it: target (a) checks those messages
    };
    if let Err(issue) = s.load_map(None) {
        return located::issues(&[issue]);
    }
    let issues = validate(&s);
    if !issues.is_empty() {
        return located::issues(&issues);
    }
    // Validation vouches for a distribution's worlds of its own seed (it draws and checks the
    // first); a plain scenario is the same world under every seed.
    let seed = if s.is_distribution() { s.seed } else { seed };
    let mut env = match shopfloor::standard_plugins().build(s) {
        Ok(env) => env,
        Err(e) => return located::build_error(&e.to_string()).map_err(|m| format!("{name}: {m}")),
    };
    run_steps(&mut env, seed, &actions).map_err(|e| format!("{name}: {e}"))
}

#[test]
fn generated_scenarios() {
    fuzz(
        "scenario_struct",
        64,
        (
            any::<Index>(),
            prop::collection::vec(edit(), 1..=3),
            any::<u64>(),
            prop::collection::vec(0usize..64, 0..12),
        ),
        case,
    );
}
