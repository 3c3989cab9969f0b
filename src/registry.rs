//! The registry of named systems: how a scenario's `systems: [Name(...)]`
//! entry becomes a boxed [`System`], for built-in and user systems alike.
//!
//! A system type is registered once with its RON name and stage; its
//! parameters are its serde fields (all with defaults). Each parameter's
//! dimension is declared in [`Configurable::PARAMS`] so the registry converts
//! it from the scenario's units to SI, exactly like the core fields.

use std::collections::BTreeMap;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::pipeline::{Stage, System};
use crate::units::{Dim, Units};

/// One documented parameter of a system.
#[derive(Clone, Copy, Debug)]
pub struct ParamDoc {
    /// The serde field name.
    pub name: &'static str,
    /// Its dimension (converted from the scenario's units at load).
    pub dim: Dim,
    /// What it means, with the paper's symbol and equation where there is one.
    pub doc: &'static str,
}

/// A system that can be named in a scenario file.
///
/// Implement it with `#[derive(Serialize, Deserialize, Default)]` and
/// `#[serde(default, deny_unknown_fields)]` so every parameter has a default and
/// a typo is an error.
pub trait Configurable: System + Serialize + DeserializeOwned + Default + 'static {
    /// One line: what the system does.
    const DOC: &'static str;
    /// Its parameters (every serde field that has a unit must be listed).
    /// Defaults are SI; values given in a scenario are in its units.
    const PARAMS: &'static [ParamDoc] = &[];

    /// The serde aliases of parameter `name` (so a value given under an alias
    /// is converted too).
    fn aliases(_name: &str) -> &'static [&'static str] {
        &[]
    }
}

/// A system built from a scenario entry, with its resolved (SI) parameters.
pub struct Built {
    pub system: Box<dyn System>,
    /// The parameters in SI, as RON (for `check` and summary.json).
    pub params: String,
}

/// Why an entry could not be built; `at` is a 1-based (line, col) in the entry's text.
#[derive(Debug)]
pub struct BuildError {
    pub at: Option<(usize, usize)>,
    pub message: String,
}

type BuildFn = fn(&str, &Units) -> Result<Built, BuildError>;

/// A registered system type.
pub struct Registered {
    pub name: String,
    pub stage: Stage,
    pub doc: &'static str,
    pub params: &'static [ParamDoc],
    defaults: fn() -> String,
    build: BuildFn,
}

impl Registered {
    /// The default parameters, as RON.
    pub fn defaults(&self) -> String {
        (self.defaults)()
    }

    /// Builds the system from the RON text of its parameters, `(a: 1, ...)`.
    pub fn build(&self, params: &str, units: &Units) -> Result<Built, BuildError> {
        (self.build)(params, units)
    }
}

/// Name → system type.
#[derive(Default)]
pub struct Registry {
    entries: BTreeMap<String, Registered>,
}

impl Registry {
    /// An empty registry (no built-in systems).
    pub fn empty() -> Self {
        Self::default()
    }

    /// Registers `T` under `name` in `stage`. A later registration of the same
    /// name replaces the earlier one.
    pub fn register<T: Configurable>(&mut self, name: &str, stage: Stage) -> &mut Self {
        self.entries.insert(
            name.to_string(),
            Registered {
                name: name.to_string(),
                stage,
                doc: T::DOC,
                params: T::PARAMS,
                defaults: defaults_of::<T>,
                build: build_system::<T>,
            },
        );
        self
    }

    /// Registers a force system (stage `Forces`).
    pub fn force<T: Configurable>(&mut self, name: &str) -> &mut Self {
        self.register::<T>(name, Stage::Forces)
    }

    pub fn get(&self, name: &str) -> Option<&Registered> {
        self.entries.get(name)
    }

    /// All registered systems, by name.
    pub fn iter(&self) -> impl Iterator<Item = &Registered> {
        self.entries.values()
    }

    pub fn names(&self) -> Vec<&str> {
        self.entries.keys().map(String::as_str).collect()
    }
}

fn to_ron<T: Serialize>(t: &T) -> String {
    ron::ser::to_string(t).unwrap_or_else(|e| format!("<unprintable: {e}>"))
}

fn defaults_of<T: Configurable>() -> String {
    to_ron(&T::default())
}

/// Multiplies every number in `v` (a number or a list of them) by `f`.
fn scale(v: &mut serde_json::Value, f: f64) {
    match v {
        serde_json::Value::Number(n) => {
            if let Some(x) = n.as_f64()
                && let Some(y) = serde_json::Number::from_f64(x * f)
            {
                *n = y;
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|x| scale(x, f)),
        _ => {}
    }
}

fn build_system<T: Configurable>(text: &str, units: &Units) -> Result<Built, BuildError> {
    let file_units: T = ron_options().from_str(text).map_err(|e| BuildError {
        at: Some((e.span.start.line, e.span.start.col)),
        message: e.code.to_string(),
    })?;
    let internal = |e: serde_json::Error| BuildError {
        at: None,
        message: format!("cannot convert parameters to SI: {e}"),
    };
    // only the fields the text gives are in file units; the defaults are SI
    let given: Vec<String> = match ron_options().from_str::<ron::Value>(text) {
        Ok(ron::Value::Map(m)) => m
            .keys()
            .filter_map(|k| match k {
                ron::Value::String(s) => Some(s.clone()),
                _ => None,
            })
            .collect(),
        _ => Vec::new(),
    };
    let mut v = serde_json::to_value(&file_units).map_err(internal)?;
    for p in T::PARAMS.iter().filter(|p| p.dim != Dim::None) {
        let named = given
            .iter()
            .any(|g| g == p.name || T::aliases(p.name).contains(&g.as_str()));
        if named && let Some(x) = v.get_mut(p.name) {
            scale(x, units.factor(p.dim));
        }
    }
    let system: T = serde_json::from_value(v).map_err(internal)?;
    Ok(Built {
        params: to_ron(&system),
        system: Box::new(system),
    })
}

/// RON options used for every scenario text: `implicit_some`, so an optional
/// field is written as its value (`stop: 2e-3`, not `stop: Some(2e-3)`).
pub fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}
