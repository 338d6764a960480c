//! The stages' cache keys hold exactly what the stages read: every field of a bundled mission (and of
//! the pipeline's options), enumerated by serialising them, is changed in turn, and each stage's key
//! must change where the stage reads the field and stay where it does not (issue 24, item 3).

use amc_runtime::base::model::Mission;
use amc_runtime::pipeline::executor::StageRunner as _;
use amc_runtime::pipeline::graph::{StageKind, StageNode};
use amc_runtime::pipeline::{self, Pipeline, PipelineOptions};
use amc_runtime::stages::planning::{self, PlanOptions};
use serde_json::Value;

/// What a change of a field must do to a stage's key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Expect {
    Changes,
    Stays,
    /// The field decides whether a straight segment is valid (the robot, the world, the constraints),
    /// or what the pair's metric weights are: the key changes exactly when that outcome does.
    Decides,
}

/// The fields each stage reads, as path patterns (`*` matches one component, a pattern matches the
/// fields below it). The paths are those of `{"mission": …, "bag_name": …, "plan": …}`.
fn reads(node: &StageNode, straight: &[bool]) -> Vec<(String, Expect)> {
    use Expect::{Changes, Decides};
    let all = |patterns: &[&str]| patterns.iter().map(|p| (p.to_string(), Changes)).collect::<Vec<_>>();
    match node.kind {
        StageKind::PlanSegment { from, to } => {
            let ends = [
                format!("mission.waypoints.{}.config", from.0),
                format!("mission.waypoints.{}.config", to.0),
            ];
            let mut reads: Vec<(String, Expect)> = ends.into_iter().map(|p| (p, Changes)).collect();
            if straight[from.0] {
                // Its two waypoints, the seed; what decides that the segment is straight is read anew
                // on every run, never cached.
                reads.push(("mission.planner.seed".into(), Changes));
                for decides in [
                    "mission.robot",
                    "mission.world",
                    "mission.constraints",
                    "mission.planner.singularity_margin",
                    "mission.planner.clearance_margin",
                    "mission.compensation.enabled",
                    "plan.tolerance",
                ] {
                    reads.push((decides.into(), Decides));
                }
            } else {
                reads.extend(all(&[
                    "mission.robot",
                    "mission.world",
                    "mission.constraints",
                    "mission.planner",
                    "mission.compensation.enabled",
                    "plan",
                ]));
            }
            reads
        }
        StageKind::JoinPath => Vec::new(),
        StageKind::TimeParameterize => all(&[
            "mission.limits",
            "mission.trajectory",
            "mission.robot.uav.mass",
            "mission.robot.uav.rotors.config",
            "mission.robot.uav.rotors.max_thrust",
            "mission.robot.arm.links.*.mass",
            "mission.robot.arm.joints.*.position",
        ]),
        StageKind::Simulate => all(&["mission.robot", "mission.simulation", "mission.limits.max_tilt"]),
        StageKind::Compensate => {
            all(&["mission.robot", "mission.simulation", "mission.compensation", "mission.limits.max_tilt"])
        }
        // The timing, the simulation and the compensation again, and the loop's length.
        StageKind::Repair { .. } => all(&[
            "mission.limits",
            "mission.trajectory",
            "mission.robot",
            "mission.simulation",
            "mission.compensation",
        ]),
        StageKind::Verify => all(&["mission.robot", "mission.world", "mission.constraints"]),
        StageKind::Emit => all(&[
            "mission.robot",
            "mission.world.bounds",
            "mission.world.obstacles",
            "mission.constraints",
            "mission.emit.topic_prefix",
            "bag_name",
        ]),
    }
}

fn matches(pattern: &str, path: &[String]) -> bool {
    let pattern: Vec<&str> = pattern.split('.').collect();
    pattern.len() <= path.len() && pattern.iter().zip(path).all(|(p, c)| *p == "*" || p == c)
}

/// Every leaf of `value` (numbers, booleans, strings), with its path.
fn leaves(value: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                path.push(k.clone());
                leaves(v, path, out);
                path.pop();
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                path.push(i.to_string());
                leaves(v, path, out);
                path.pop();
            }
        }
        Value::Null => {}
        _ => out.push(path.clone()),
    }
}

fn at<'v>(value: &'v mut Value, path: &[String]) -> &'v mut Value {
    path.iter().fold(value, |v, c| match v {
        Value::Array(items) => &mut items[c.parse::<usize>().expect("index")],
        other => &mut other[c.as_str()],
    })
}

/// The stage inputs as `{"mission", "bag_name", "plan"}`.
struct Setup {
    mission: Mission,
    bag_name: String,
    plan: PlanOptions,
}

impl Setup {
    fn to_value(&self) -> Value {
        serde_json::json!({ "mission": self.mission, "bag_name": self.bag_name, "plan": self.plan })
    }

    fn from_value(value: Value) -> Result<Setup, serde_json::Error> {
        Ok(Setup {
            mission: serde_json::from_value(value["mission"].clone())?,
            bag_name: serde_json::from_value(value["bag_name"].clone())?,
            plan: serde_json::from_value(value["plan"].clone())?,
        })
    }

    fn keys(&self, nodes: &[StageNode]) -> Vec<Result<Vec<u8>, String>> {
        let options = PipelineOptions { bag_name: self.bag_name.clone(), plan: self.plan.clone() };
        let runner = Pipeline::new(&self.mission, options);
        nodes.iter().map(|n| runner.fingerprint(n).map_err(|e| e.to_string())).collect()
    }
}

/// Enum values whose other variants carry fields (a unit variant's string cannot become them), with
/// such a variant.
fn other_variant(path: &[String]) -> Option<Value> {
    match path.join(".").as_str() {
        "mission.compensation.task" => {
            Some(serde_json::json!({ "Pose": { "position_weight": 1.0, "orientation_weight": 0.2 } }))
        }
        "mission.simulation.attitude_source" => Some(
            serde_json::json!({ "Recorded": { "t": [0.0, 1.0], "roll": [0.0, 0.0], "pitch": [0.0, 0.0] } }),
        ),
        _ => None,
    }
}

/// The setup with the leaf at `path` changed: a number moved (an integer by one), a boolean flipped, a
/// string extended or, when it names an enum variant, another variant (from the error naming them, or
/// [`other_variant`]).
fn perturbed(base: &Value, path: &[String]) -> Option<Setup> {
    let mut value = base.clone();
    let leaf = at(&mut value, path);
    match leaf.clone() {
        Value::Bool(b) => *leaf = Value::Bool(!b),
        Value::Number(n) => {
            *leaf = match (n.as_u64(), n.as_i64(), n.as_f64()) {
                (Some(u), _, _) => Value::from(u + 1),
                (_, Some(i), _) => Value::from(i + 1),
                (_, _, Some(x)) => Value::from(x + 0.1 * x.abs() + 0.01),
                _ => return None,
            }
        }
        Value::String(s) => *leaf = Value::String(format!("{s}x")),
        _ => return None,
    }
    match Setup::from_value(value.clone()) {
        Ok(setup) => Some(setup),
        Err(e) => {
            // "unknown variant `Quadx`, expected one of `Quad`, `Hexa`, `Octo`"
            if let Some(other) = other_variant(path) {
                *at(&mut value, path) = other;
                return Setup::from_value(value).ok();
            }
            let message = e.to_string();
            let original = at(&mut base.clone(), path).as_str()?.to_string();
            let expected = message.split("expected").nth(1)?;
            let other = expected.split('`').skip(1).step_by(2).find(|v| *v != original)?;
            *at(&mut value, path) = Value::String(other.to_string());
            Setup::from_value(value).ok()
        }
    }
}

/// Runs the table over one mission; returns (straight pairs, searched pairs).
fn check_mission(name: &str) -> (usize, usize) {
    let root = amc_tests::workspace_root();
    let checked = crate::sim_missions::check_file(&root.join(format!("missions/{name}.mission")));
    let setup = Setup { mission: checked.mission, bag_name: "bag".into(), plan: PlanOptions::default() };
    let base_value = setup.to_value();
    let base = Setup::from_value(base_value.clone()).expect("round trip");
    assert_eq!(base.mission, setup.mission, "{name}: the mission survives its JSON round trip");
    let graph = pipeline::standard_graph(&base.mission).expect("graph");
    let nodes = graph.nodes();
    let straight: Vec<bool> =
        planning::plan(&base.mission, &base.plan).expect("plan").pairs.iter().map(|p| p.straight).collect();
    let base_keys = base.keys(nodes);
    assert!(base_keys.iter().all(Result::is_ok), "{name}: {base_keys:?}");

    let mut fields = Vec::new();
    leaves(&base_value, &mut Vec::new(), &mut fields);
    let mut mismatches = Vec::new();
    let mut untried = Vec::new();
    // (stage, field) pairs seen with each outcome, to show the table is exercised both ways.
    let (mut changed, mut stayed) = (0, 0);
    for field in &fields {
        let Some(changed_setup) = perturbed(&base_value, field) else {
            untried.push(field.join("."));
            continue;
        };
        let keys = changed_setup.keys(nodes);
        for ((node, before), after) in nodes.iter().zip(&base_keys).zip(&keys) {
            let expect = reads(node, &straight)
                .iter()
                .filter(|(pattern, _)| matches(pattern, field))
                .map(|(_, e)| *e)
                .next()
                .unwrap_or(Expect::Stays);
            let differs = before != after;
            if differs {
                changed += 1;
            } else {
                stayed += 1;
            }
            let ok = match expect {
                Expect::Changes => differs,
                Expect::Stays => !differs,
                Expect::Decides => true,
            };
            if !ok {
                mismatches.push(format!("{}: `{}` should {expect:?}", node.name, field.join(".")));
            }
        }
    }
    eprintln!(
        "{name}: {} fields, {} changed in turn ({} could not be: {untried:?}); keys changed {changed}, \
         stayed {stayed}; pairs straight: {straight:?}",
        fields.len(),
        fields.len() - untried.len(),
        untried.len()
    );
    assert!(untried.is_empty() && fields.len() > 200, "{name}: fields not tried: {untried:?}");
    assert!(changed > 300 && stayed > 300, "{name}: changed {changed}, stayed {stayed}");
    assert!(mismatches.is_empty(), "{name}: {} mismatches:\n{}", mismatches.len(), mismatches.join("\n"));
    let searched = straight.iter().filter(|s| !**s).count();
    (straight.len() - searched, searched)
}

#[test]
fn every_field_a_stage_reads_is_in_its_key_and_no_other() {
    let (mut straight, mut searched) = (0, 0);
    for name in ["peg_in_hole", "labyrinth"] {
        let (s, r) = check_mission(name);
        (straight, searched) = (straight + s, searched + r);
    }
    assert!(straight > 0 && searched > 0, "straight pairs {straight}, searched {searched}");
}
