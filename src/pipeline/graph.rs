//! The stage DAG of a build: nodes (a stage kind, its params, its inputs by role), kept in
//! topological order by construction (a node's inputs are always earlier nodes).

use anyhow::{bail, Result};
use std::collections::HashMap;

/// Index of a node in its graph.
pub type NodeIx = usize;

#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// Human-readable unique name, e.g. `simulate/base/L200/seed1`.
    pub name: String,
    /// Stage kind id.
    pub stage: &'static str,
    /// The stage's own params (only its slice of paper.toml).
    pub params: serde_json::Value,
    /// Inputs: (role, upstream node), sorted by role.
    pub inputs: Vec<(String, NodeIx)>,
}

#[derive(Debug, Default, Clone)]
pub struct Graph {
    pub nodes: Vec<Node>,
    by_name: HashMap<String, NodeIx>,
    /// Named targets: target name -> the nodes whose outputs the target delivers.
    pub targets: Vec<(String, Vec<NodeIx>)>,
}

impl Graph {
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a node, or return the existing one of the same name (which must be identical).
    pub fn add(
        &mut self,
        name: impl Into<String>,
        stage: &'static str,
        params: serde_json::Value,
        mut inputs: Vec<(String, NodeIx)>,
    ) -> Result<NodeIx> {
        let name = name.into();
        inputs.sort_by(|a, b| a.0.cmp(&b.0));
        for w in inputs.windows(2) {
            if w[0].0 == w[1].0 {
                bail!("node `{name}`: input role `{}` given twice", w[0].0);
            }
        }
        let node = Node { name: name.clone(), stage, params, inputs };
        if let Some(&ix) = self.by_name.get(&name) {
            if self.nodes[ix] != node {
                bail!("node `{name}` declared twice with different definitions");
            }
            return Ok(ix);
        }
        for (_, i) in &node.inputs {
            assert!(*i < self.nodes.len(), "input of `{name}` is not an earlier node");
        }
        self.nodes.push(node);
        self.by_name.insert(name, self.nodes.len() - 1);
        Ok(self.nodes.len() - 1)
    }

    pub fn find(&self, name: &str) -> Option<NodeIx> {
        self.by_name.get(name).copied()
    }

    /// Add a node of stage kind `id`, named `<its prefix>/<rest>` (`gr/base/L400/seed1`).
    pub fn add_stage(
        &mut self,
        id: super::StageId,
        rest: impl std::fmt::Display,
        params: serde_json::Value,
        inputs: Vec<(String, NodeIx)>,
    ) -> Result<NodeIx> {
        self.add(id.node(rest), id.as_str(), params, inputs)
    }

    pub fn add_target(&mut self, name: impl Into<String>, nodes: Vec<NodeIx>) {
        self.targets.push((name.into(), nodes));
    }

    pub fn target(&self, name: &str) -> Option<&[NodeIx]> {
        self.targets.iter().find(|t| t.0 == name).map(|t| t.1.as_slice())
    }

    /// All nodes the given roots need, in topological order.
    pub fn closure(&self, roots: &[NodeIx]) -> Vec<NodeIx> {
        let mut need = vec![false; self.nodes.len()];
        let mut stack: Vec<NodeIx> = roots.to_vec();
        while let Some(i) = stack.pop() {
            if !need[i] {
                need[i] = true;
                stack.extend(self.nodes[i].inputs.iter().map(|x| x.1));
            }
        }
        (0..self.nodes.len()).filter(|&i| need[i]).collect()
    }
}
