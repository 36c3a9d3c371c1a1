//! The `Stage` trait and the registry of stage kinds.
//!
//! A stage is a pure function of (its own params, its inputs' bytes) -> output files. It
//! declares an id and a version (bump the version whenever equal inputs would give different
//! output); the cache key is derived from those, never written by hand.

use anyhow::{anyhow, Context, Result};
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Progress reporting for one running stage (an indicatif bar, hidden off a terminal).
#[derive(Clone)]
pub struct Progress {
    bar: indicatif::ProgressBar,
}

impl Progress {
    pub fn new(bar: indicatif::ProgressBar) -> Self {
        Progress { bar }
    }
    pub fn hidden() -> Self {
        Progress { bar: indicatif::ProgressBar::hidden() }
    }
    /// Announce the total amount of work (e.g. time steps).
    pub fn set_length(&self, n: u64) {
        self.bar.set_length(n);
    }
    pub fn set_position(&self, n: u64) {
        self.bar.set_position(n);
    }
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
    }
    pub fn message(&self, m: impl Into<String>) {
        self.bar.set_message(m.into());
    }
    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// What a running stage sees: its params, its inputs (verified entry folders) and the folder
/// it writes its outputs to.
pub struct RunCtx<'a> {
    pub node: &'a str,
    pub params: &'a serde_json::Value,
    pub inputs: &'a BTreeMap<String, PathBuf>,
    pub out: &'a Path,
    pub progress: &'a Progress,
}

impl RunCtx<'_> {
    /// The stage's params, typed.
    pub fn params<T: DeserializeOwned>(&self) -> Result<T> {
        serde_json::from_value(self.params.clone())
            .with_context(|| format!("stage `{}`: params do not match its type", self.node))
    }
    /// The output folder of the input with this role.
    pub fn input(&self, port: super::role::Port) -> Result<&Path> {
        self.input_named(port.as_str())
    }
    /// An input by a role name made at run time (a replicate's `seed3`, a composite's `b/summary`).
    pub fn input_named(&self, role: &str) -> Result<&Path> {
        self.inputs.get(role).map(|p| p.as_path()).ok_or_else(|| anyhow!("stage `{}` has no input `{role}`", self.node))
    }
    /// Inputs whose role starts with `prefix`, in role order (e.g. all seeds).
    pub fn inputs_with_prefix(&self, prefix: &str) -> Vec<(&str, &Path)> {
        self.inputs.iter().filter(|(k, _)| k.starts_with(prefix)).map(|(k, v)| (k.as_str(), v.as_path())).collect()
    }
    /// Path of an output file (the folder exists).
    pub fn out_file(&self, name: &str) -> PathBuf {
        self.out.join(name)
    }
}

/// One kind of stage.
pub trait Stage: Send + Sync {
    /// Stable identifier, part of every cache key.
    fn id(&self) -> &'static str;
    /// Bump when equal inputs would give different output bytes.
    fn version(&self) -> u32;
    /// One line for `list`.
    fn describe(&self) -> &'static str;
    /// Compute the outputs into `ctx.out`.
    fn run(&self, ctx: &RunCtx) -> Result<()>;
}

/// Every stage kind the program knows, by id.
#[derive(Default)]
pub struct Registry {
    stages: BTreeMap<&'static str, Box<dyn Stage>>,
}

impl Registry {
    pub fn new() -> Self {
        Self::default()
    }
    /// Register a stage kind; a duplicate id is a programming error.
    pub fn add(&mut self, s: Box<dyn Stage>) {
        let id = s.id();
        assert!(self.stages.insert(id, s).is_none(), "stage `{id}` registered twice");
    }
    pub fn get(&self, id: &str) -> Result<&dyn Stage> {
        self.stages.get(id).map(|b| b.as_ref()).ok_or_else(|| anyhow!("unknown stage kind `{id}`"))
    }
    pub fn ids(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.stages.keys().copied()
    }
}
