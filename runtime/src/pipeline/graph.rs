//! The staged plan graph: the typed interface between the compiler and the runtime.
//!
//! Nodes are stages (path planning per waypoint pair, path joining, time parameterisation, simulation,
//! compensation, verification, emit); an edge `a → b` means stage `b` consumes the artifact stage `a`
//! produces. The compiler lowers a checked mission into a graph; the executor (`pipeline::executor`) runs it. Nodes are
//! stored in a topological order (every input precedes its consumer), which [`PlanGraph::new`] checks.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::base::model::WaypointId;

/// Index of a node in its graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct StageId(pub usize);

/// What a stage does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "stage", rename_all = "snake_case")]
pub enum StageKind {
    /// The straight segment or an RRT* path between two consecutive waypoints (paper Sec. III-A).
    PlanSegment { from: WaypointId, to: WaypointId },
    /// Joins the segment paths into one path through every waypoint.
    JoinPath,
    /// TOPP-RA time parameterisation and sampling at the controller rate (paper Sec. III-B, eq. 5).
    TimeParameterize,
    /// Model-in-the-loop simulation of the planned trajectory (paper Sec. III-C1, eq. 6).
    Simulate,
    /// Null-space compensation of the end-effector pose, iterated with re-simulation (Sec. III-C2).
    Compensate,
    /// One iteration of the repair loop (`pipeline::repair`): where the compensated arm exceeds a joint
    /// limit, the path's accelerations lowered there, then timing, simulation and compensation again.
    Repair { iteration: u32 },
    /// Collision and task-space-constraint check of the final trajectory with the simulated attitude.
    Verify,
    /// The rosbag2 contents (bytes; the CLI writes them).
    Emit,
}

impl StageKind {
    /// A short snake_case name of the kind.
    pub fn as_str(&self) -> &'static str {
        match self {
            StageKind::PlanSegment { .. } => "plan_segment",
            StageKind::JoinPath => "join_path",
            StageKind::TimeParameterize => "time_parameterize",
            StageKind::Simulate => "simulate",
            StageKind::Compensate => "compensate",
            StageKind::Repair { .. } => "repair",
            StageKind::Verify => "verify",
            StageKind::Emit => "emit",
        }
    }
}

/// The type of artifact on an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArtifactKind {
    SegmentPath,
    Path,
    Trajectory,
    ExecutedTrajectory,
    CompensatedTrajectory,
    RepairedFlight,
    VerificationReport,
    Bag,
}

impl ArtifactKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ArtifactKind::SegmentPath => "segment path",
            ArtifactKind::Path => "path",
            ArtifactKind::Trajectory => "trajectory",
            ArtifactKind::ExecutedTrajectory => "executed trajectory",
            ArtifactKind::CompensatedTrajectory => "compensated trajectory",
            ArtifactKind::RepairedFlight => "repaired flight",
            ArtifactKind::VerificationReport => "verification report",
            ArtifactKind::Bag => "bag",
        }
    }
}

/// One stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageNode {
    pub id: StageId,
    #[serde(flatten)]
    pub kind: StageKind,
    /// Human-readable name, e.g. `plan start→approach`; unique in its graph.
    pub name: String,
    /// Stages whose artifacts this one consumes, in the order it consumes them.
    pub inputs: Vec<StageId>,
    pub output: ArtifactKind,
}

/// Why a list of nodes is not a plan graph.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GraphError {
    #[error("node {index} has id {id:?}; ids must equal positions")]
    IdMismatch { index: usize, id: StageId },
    #[error("stage `{name}` consumes stage {input:?}, which does not come before it")]
    InputNotBefore { name: String, input: StageId },
    #[error("two stages are named `{name}`")]
    DuplicateName { name: String },
}

/// A validated plan graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanGraph {
    nodes: Vec<StageNode>,
}

impl PlanGraph {
    /// Checks that ids equal positions, inputs precede consumers (so the order is topological) and names
    /// are unique.
    pub fn new(nodes: Vec<StageNode>) -> Result<PlanGraph, GraphError> {
        let mut names = std::collections::HashSet::new();
        for (index, node) in nodes.iter().enumerate() {
            if node.id != StageId(index) {
                return Err(GraphError::IdMismatch { index, id: node.id });
            }
            if let Some(input) = node.inputs.iter().find(|i| i.0 >= index) {
                return Err(GraphError::InputNotBefore { name: node.name.clone(), input: *input });
            }
            if !names.insert(node.name.as_str()) {
                return Err(GraphError::DuplicateName { name: node.name.clone() });
            }
        }
        Ok(PlanGraph { nodes })
    }

    /// The nodes in topological order.
    pub fn nodes(&self) -> &[StageNode] {
        &self.nodes
    }

    pub fn node(&self, id: StageId) -> Option<&StageNode> {
        self.nodes.get(id.0)
    }

    /// The first node of a kind, if any.
    pub fn find(&self, kind: &StageKind) -> Option<&StageNode> {
        self.nodes.iter().find(|n| &n.kind == kind)
    }

    /// Graphviz `dot` text: one box per stage, edges labelled with the artifact they carry.
    pub fn to_dot(&self) -> String {
        let mut out =
            String::from("digraph plan {\n  rankdir=LR;\n  node [shape=box, fontname=\"monospace\"];\n");
        for n in &self.nodes {
            let _ = writeln!(out, "  s{} [label=\"{}\\n({})\"];", n.id.0, escape(&n.name), n.kind.as_str());
        }
        for n in &self.nodes {
            for i in &n.inputs {
                let label = self.node(*i).map_or("", |src| src.output.as_str());
                let _ = writeln!(out, "  s{} -> s{} [label=\"{}\"];", i.0, n.id.0, label);
            }
        }
        out.push_str("}\n");
        out
    }
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(id: usize, kind: StageKind, name: &str, inputs: &[usize], output: ArtifactKind) -> StageNode {
        StageNode {
            id: StageId(id),
            kind,
            name: name.into(),
            inputs: inputs.iter().map(|i| StageId(*i)).collect(),
            output,
        }
    }

    #[test]
    fn graphs_must_be_topologically_ordered_with_unique_names() {
        let seg = StageKind::PlanSegment { from: WaypointId(0), to: WaypointId(1) };
        let ok = PlanGraph::new(vec![
            node(0, seg, "plan a→b", &[], ArtifactKind::SegmentPath),
            node(1, StageKind::JoinPath, "join", &[0], ArtifactKind::Path),
        ]);
        assert!(ok.is_ok());
        let backwards = PlanGraph::new(vec![
            node(0, StageKind::JoinPath, "join", &[1], ArtifactKind::Path),
            node(1, seg, "plan a→b", &[], ArtifactKind::SegmentPath),
        ]);
        assert!(matches!(backwards, Err(GraphError::InputNotBefore { .. })));
        let twice = PlanGraph::new(vec![
            node(0, seg, "x", &[], ArtifactKind::SegmentPath),
            node(1, StageKind::JoinPath, "x", &[0], ArtifactKind::Path),
        ]);
        assert!(matches!(twice, Err(GraphError::DuplicateName { .. })));
        let bad_id = PlanGraph::new(vec![node(3, seg, "x", &[], ArtifactKind::SegmentPath)]);
        assert!(matches!(bad_id, Err(GraphError::IdMismatch { .. })));
    }

    #[test]
    fn dot_has_a_box_per_stage_and_labelled_edges() {
        let seg = StageKind::PlanSegment { from: WaypointId(0), to: WaypointId(1) };
        let g = PlanGraph::new(vec![
            node(0, seg, "plan \"a\"→b", &[], ArtifactKind::SegmentPath),
            node(1, StageKind::JoinPath, "join", &[0], ArtifactKind::Path),
        ])
        .expect("graph");
        let dot = g.to_dot();
        assert!(dot.contains("s0 [label=\"plan \\\"a\\\"→b\\n(plan_segment)\"]"), "{dot}");
        assert!(dot.contains("s0 -> s1 [label=\"segment path\"]"), "{dot}");
    }
}
