//! Plugins configured from the scenario file: a plugin's settings type implements
//! [`ScenarioSection`], and its `build` reads them with [`SimBuilder::section`], so a scenario
//! file sets the plugin up (`plugins: {"proximity": (noise_std: 0.05)}`) and two files can set
//! it up differently.
//!
//! ```
//! use serde::{Deserialize, Serialize};
//! use shopfloor_core::external::bevy_ecs::prelude::Resource;
//! use shopfloor_core::prelude::*;
//! use shopfloor_core::scenario::{Issue, range_issue};
//! use shopfloor_core::sections::ScenarioSection;
//!
//! #[derive(Debug, Clone, Default, Serialize, Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct Beeper {
//!     #[serde(default)]
//!     volume: f64,
//! }
//!
//! impl ScenarioSection for Beeper {
//!     const NAME: &'static str = "beeper";
//!     fn validate(&self) -> Vec<Issue> {
//!         range_issue("volume", self.volume, 0.0, 1.0).into_iter().collect()
//!     }
//! }
//!
//! struct BeeperPlugin;
//! impl Plugin for BeeperPlugin {
//!     fn build(&self, sim: &mut SimBuilder) {
//!         let settings: Beeper = sim.section();
//!         sim.insert_resource(BeeperVolume(settings.volume));
//!     }
//! }
//! #[derive(Resource)]
//! struct BeeperVolume(f64);
//!
//! let mut s = Scenario::bundled("factory").unwrap();
//! s.plugins.insert("beeper".into(), PluginSection::from_ron("(volume: 0.5)").unwrap());
//! let env = PluginSet::new().with(TruthObservationPlugin).with(BeeperPlugin).build(s.clone());
//! assert_eq!(env.unwrap().world().resource::<BeeperVolume>().0, 0.5);
//! // Out of range names the field; without the plugin the section is unknown.
//! s.plugins.insert("beeper".into(), PluginSection::from_ron("(volume: 2.0)").unwrap());
//! let e = PluginSet::new().with(TruthObservationPlugin).with(BeeperPlugin).build(s.clone());
//! assert!(e.err().unwrap().to_string().contains("plugins.beeper.volume: 2 is out of range"));
//! let e = PluginSet::new().with(TruthObservationPlugin).build(s);
//! assert!(e.err().unwrap().to_string().contains("no loaded plugin reads"));
//! ```
//!
//! What the builder checks: the section parses as the type (a typo or a wrong type is located at
//! the file, line and column inside the section), its [`ScenarioSection::validate`] finds no
//! issue (each named `plugins.<name>.<field>`), and every section of the file is read by some
//! plugin (an unknown section names the sections the loaded plugins read, and the plugins).
//! A section that is left out reads as the type's `Default`.

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::scenario::Issue;
use crate::schedule::SimBuilder;

/// A plugin's settings as a section of the scenario file.
pub trait ScenarioSection: Serialize + DeserializeOwned + Default + 'static {
    /// The section's name under `plugins` (by convention the plugin's name, snake case).
    const NAME: &'static str;

    /// Semantic checks beyond the schema (ranges, consistency); each issue's `field` is a path
    /// inside the section (`noise_std`), which the builder reports as
    /// `plugins.<NAME>.noise_std`. [`crate::scenario::range_issue`] words range checks as the
    /// scenario's own are.
    fn validate(&self) -> Vec<Issue> {
        Vec::new()
    }
}

impl SimBuilder {
    /// The scenario's section `T::NAME` as `T` (its `Default` when the file leaves it out),
    /// checked by `T::validate`. A section that does not parse or has issues makes
    /// [`SimBuilder::build`] fail with located messages (and reads as the default meanwhile, so
    /// `build` can go on and report every problem). Call it in `Plugin::build` whether or not
    /// the plugin ends up using the section: a section no plugin reads is an error.
    pub fn section<T: ScenarioSection>(&mut self) -> T {
        self.sections_read.insert(T::NAME.to_string());
        let Some(section) = self.scenario().plugins.get(T::NAME).cloned() else {
            return T::default();
        };
        let value = match section.parse::<T>(T::NAME) {
            Ok(value) => value,
            Err(e) => {
                self.fail(e.to_string());
                return T::default();
            }
        };
        let place = section
            .at()
            .map(|at| format!("{}:{}:{}: ", at.origin, at.line, at.col))
            .unwrap_or_default();
        for issue in value.validate() {
            self.fail(format!(
                "{place}plugins.{}.{}: {}",
                T::NAME,
                issue.field,
                issue.message
            ));
        }
        value
    }

    /// [`SimBuilder::section`] for a plugin that the section's presence turns on: `None` when
    /// the file leaves it out (`plugins: {"shield": ()}` turns it on with the defaults).
    pub fn optional_section<T: ScenarioSection>(&mut self) -> Option<T> {
        let present = self.scenario().plugins.contains_key(T::NAME);
        let value = self.section::<T>();
        present.then_some(value)
    }

    /// The plugin sections read so far (by [`SimBuilder::section`]).
    pub fn sections_read(&self) -> impl Iterator<Item = &str> {
        self.sections_read.iter().map(String::as_str)
    }

    /// The error for the scenario's sections that no plugin read, if any.
    pub(crate) fn unread_sections(&self) -> Option<String> {
        let unread: Vec<&String> = self
            .scenario()
            .plugins
            .keys()
            .filter(|k| !self.sections_read.contains(*k))
            .collect();
        if unread.is_empty() {
            return None;
        }
        let list = |v: Vec<&str>| {
            if v.is_empty() {
                "none".to_string()
            } else {
                v.join(", ")
            }
        };
        Some(
            unread
                .iter()
                .map(|name| {
                    format!(
                        "plugins.{name}: no loaded plugin reads a section named `{name}` \
                         (sections the loaded plugins read: {}; plugins loaded: {}); add the \
                         plugin that reads it, or fix the name",
                        list(self.sections_read().collect()),
                        // A type name's last segment says which plugin it is.
                        list(
                            self.plugins()
                                .iter()
                                .map(|p| p.rsplit("::").next().unwrap_or(p))
                                .collect()
                        ),
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        )
    }
}
