//! Plain state: what a part of a run carries between steps, as named arrays
//! of numbers.
//!
//! A system, a solver or the simulation puts its carried state into a
//! [`State`] and takes it back ([`crate::System::save_state`],
//! [`crate::Simulation::save_state`]); the checkpoint file format that
//! stores it on disk is in [`crate::output::checkpoint`], so nothing here
//! touches a file. Integers are stored as f64 (exact below 2⁵³).

use std::collections::BTreeMap;

use glam::DVec2;

/// Named arrays of numbers: what a part of the run carries between steps.
/// Integers are stored as f64 (exact below 2⁵³).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State(BTreeMap<String, Vec<f64>>);

impl State {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn put(&mut self, name: impl Into<String>, values: Vec<f64>) {
        self.0.insert(name.into(), values);
    }

    pub fn put_vec2(&mut self, name: impl Into<String>, values: &[DVec2]) {
        self.put(name, values.iter().flat_map(|v| [v.x, v.y]).collect());
    }

    /// The section `name`, or an error naming it.
    pub fn get(&self, name: &str) -> Result<&[f64], String> {
        self.0
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| format!("the checkpoint has no section `{name}`"))
    }

    /// The section `name` as `len` values (any length when `None`).
    pub fn get_len(&self, name: &str, len: Option<usize>) -> Result<&[f64], String> {
        let v = self.get(name)?;
        match len {
            Some(n) if v.len() != n => Err(format!(
                "section `{name}` holds {} values, this run expects {n}",
                v.len()
            )),
            _ => Ok(v),
        }
    }

    /// The section `name` as points (`len` of them when given).
    pub fn get_vec2(&self, name: &str, len: Option<usize>) -> Result<Vec<DVec2>, String> {
        let v = self.get_len(name, len.map(|n| 2 * n))?;
        if v.len() % 2 != 0 {
            return Err(format!("section `{name}` does not hold (x, y) pairs"));
        }
        Ok(v.chunks_exact(2).map(|c| DVec2::new(c[0], c[1])).collect())
    }

    /// Copies `name` into `out`, checking the length.
    pub fn fill_vec2(&self, name: &str, out: &mut [DVec2]) -> Result<(), String> {
        let v = self.get_vec2(name, Some(out.len()))?;
        out.copy_from_slice(&v);
        Ok(())
    }

    /// Adds every section of `inner` under `prefix/`.
    pub fn nest(&mut self, prefix: &str, inner: State) {
        for (k, v) in inner.0 {
            self.0.insert(format!("{prefix}/{k}"), v);
        }
    }

    /// The sections under `prefix/`, with the prefix taken off.
    pub fn sub(&self, prefix: &str) -> State {
        let p = format!("{prefix}/");
        State(
            self.0
                .range(p.clone()..)
                .take_while(|(k, _)| k.starts_with(&p))
                .map(|(k, v)| (k[p.len()..].to_string(), v.clone()))
                .collect(),
        )
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.0.keys().map(String::as_str)
    }

    /// Every section, (name, values), in name order (the file order).
    pub fn sections(&self) -> impl Iterator<Item = (&str, &[f64])> {
        self.0.iter().map(|(k, v)| (k.as_str(), v.as_slice()))
    }
}
