//! The pipeline engine: stages, their DAG, the content-addressed store, and the executor.
//!
//! Knows stages only through the [`Stage`] trait and the names of their kinds ([`StageId`]);
//! nothing here knows about physics.

pub mod atomic;
pub mod exec;
pub mod graph;
pub mod hash;
mod id;
pub mod role;
pub mod slurm;
pub mod stage;
pub mod store;
pub mod synthetic;

pub use exec::{exec_stage, BuildOptions, BuildReport, DirtyReason, Engine, Freshness, Ui};
pub use graph::{Graph, Node, NodeIx};
pub use id::StageId;
pub use stage::{Progress, Registry, RunCtx, Stage};
pub use store::{CacheKey, Manifest, Store};
