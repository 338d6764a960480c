//! The whole pipeline on a hand-built aerial-manipulator labyrinth: plan graph, executor, cache,
//! determinism, and the bag read back by the independent readers.

use crate::scenes;

use std::collections::HashMap;
use std::sync::Mutex;

use amc_runtime::pipeline::executor::{self, ArtifactCache, CacheKey, ExecOptions, Execution, Silent};
use amc_runtime::pipeline::{self, Artifact, Metrics, Pipeline, PipelineOptions, report};
use amc_runtime::stages::planning::PlanOptions;

#[derive(Default)]
struct MemCache(Mutex<HashMap<CacheKey, Vec<u8>>>);

impl ArtifactCache for MemCache {
    fn load(&self, key: &CacheKey) -> Option<Vec<u8>> {
        self.0.lock().ok()?.get(key).cloned()
    }
    fn store(&self, key: &CacheKey, bytes: &[u8]) {
        if let Ok(mut m) = self.0.lock() {
            m.insert(*key, bytes.to_vec());
        }
    }
    fn remove(&self, key: &CacheKey) {
        if let Ok(mut m) = self.0.lock() {
            m.remove(key);
        }
    }
}

fn build(
    mission: &amc_runtime::base::model::Mission,
    cache: Option<&MemCache>,
) -> Execution<Artifact, Metrics> {
    let graph = pipeline::standard_graph(mission).expect("graph");
    let runner =
        Pipeline::new(mission, PipelineOptions { bag_name: "lab".into(), plan: PlanOptions::default() });
    let options =
        ExecOptions { cache: cache.map(|c| c as &dyn ArtifactCache), progress: &Silent, salt: b"test" };
    match executor::execute(&graph, &runner, &options) {
        Ok(e) => e,
        Err(executor::ExecError::Stage { name, error, .. }) => panic!("stage {name} failed: {error}"),
        Err(e) => panic!("build failed: {e}"),
    }
}

/// The pipeline without streaming: every stage after its inputs, as [`Pipeline`] would run without
/// [`executor::StageRunner::streams`].
struct OneAfterTheOther<'m>(Pipeline<'m>);

impl executor::StageRunner for OneAfterTheOther<'_> {
    type Artifact = Artifact;
    type Metrics = Metrics;
    type Error = pipeline::PipelineError;
    fn fingerprint(&self, node: &amc_runtime::pipeline::graph::StageNode) -> Result<Vec<u8>, Self::Error> {
        self.0.fingerprint(node)
    }
    fn run(
        &self,
        node: &amc_runtime::pipeline::graph::StageNode,
        inputs: &[&Artifact],
        progress: &(dyn Fn(f64) + Sync),
    ) -> Result<(Artifact, Metrics), Self::Error> {
        self.0.run(node, inputs, progress)
    }
}

#[test]
fn streaming_the_compensation_from_the_simulation_changes_no_artifact() {
    use executor::StageRunner as _;
    let mission = deterministic(scenes::manipulator_labyrinth());
    let graph = pipeline::standard_graph(&mission).expect("graph");
    let options = || PipelineOptions { bag_name: "lab".into(), plan: PlanOptions::default() };
    let nodes = graph.nodes();
    let kind =
        |k: amc_runtime::pipeline::graph::StageKind| nodes.iter().find(|n| n.kind == k).expect("stage");
    let streaming = Pipeline::new(&mission, options());
    let (simulate, compensate) = (
        kind(amc_runtime::pipeline::graph::StageKind::Simulate),
        kind(amc_runtime::pipeline::graph::StageKind::Compensate),
    );
    assert!(streaming.streams(simulate, compensate));
    let exec = ExecOptions { cache: None, progress: &Silent, salt: b"test" };
    let streamed = executor::execute(&graph, &streaming, &exec).map_err(|e| e.to_string()).expect("build");
    let plain = OneAfterTheOther(Pipeline::new(&mission, options()));
    let sequential = executor::execute(&graph, &plain, &exec).map_err(|e| e.to_string()).expect("build");
    assert_eq!(streamed.artifacts.len(), sequential.artifacts.len());
    for (node, (a, b)) in nodes.iter().zip(streamed.artifacts.iter().zip(&sequential.artifacts)) {
        assert!(a == b, "stage {} differs", node.name);
    }
}

/// An iteration-bounded planner (reproducible) and the gentle limits of a manipulation task.
fn deterministic(mut mission: amc_runtime::base::model::Mission) -> amc_runtime::base::model::Mission {
    mission.planner.max_iterations = 3000;
    mission.planner.budget = 60.0;
    let dim = mission.robot.control_dim();
    mission.limits.velocity = vec![0.5; dim];
    mission.limits.acceleration = vec![0.4; dim];
    mission
}

#[test]
fn the_labyrinth_builds_and_reports() {
    let mission = deterministic(scenes::manipulator_labyrinth());
    let graph = pipeline::standard_graph(&mission).expect("graph");
    let execution = build(&mission, None);
    let summary = report::summarize(&mission, &graph, &execution);
    eprintln!("{}", serde_json::to_string_pretty(&serde_json::json!({
        "duration": summary.duration_s, "samples": summary.samples,
        "stages": summary.stages.iter().map(|s| (s.name.clone(), s.ms)).collect::<Vec<_>>(),
        "ee": summary.ee_error_m.map(|e| (e.uncompensated_max, e.compensated_max)),
        "tilt": summary.max_tilt_rad, "clearance": summary.min_clearance_m, "iterations": summary.iterations,
    })).expect("json"));
    assert!(summary.duration_s > 0.0);
    let Some(Artifact::Bag(bag)) = execution.artifacts.last() else { panic!("no bag") };
    assert!(!bag.mcap.is_empty());
}

/// The verification's minimum clearance is no larger than the exact clearance of any sample (measured
/// here pose by pose, with nothing skipped), and no smaller than the robot's motion between samples
/// allows: skipping exact queries where the bounding boxes are far loses no nearer pose.
#[test]
fn the_verified_clearance_is_the_smallest_over_the_flown_samples() {
    let mission = deterministic(scenes::manipulator_labyrinth());
    let execution = build(&mission, None);
    let artifacts = &execution.artifacts;
    // The flight verified: the repair loop's last where it changed the flight.
    let repaired = artifacts.iter().rev().find_map(|a| match a {
        Artifact::Repaired(r) => r.flight.as_ref().map(|f| &f.compensated),
        _ => None,
    });
    let outcome = repaired.or_else(|| {
        artifacts.iter().find_map(|a| if let Artifact::Compensated(c) = a { Some(c.as_ref()) } else { None })
    });
    let verified =
        artifacts.iter().find_map(|a| if let Artifact::Verification(v) = a { Some(v) } else { None });
    let (outcome, verified) = (outcome.expect("compensation"), verified.expect("verification"));
    let scene = amc_runtime::collision::CollisionScene::new(&mission.robot, &mission.world).expect("scene");
    let (executed, arm_q) = (&outcome.executed, &outcome.compensated.arm.q);
    assert_eq!(executed.t.len(), arm_q.len());
    let mut nearest = (f64::INFINITY, 0);
    for (k, q) in arm_q.iter().enumerate() {
        let body = executed.body_pose(k).expect("pose");
        let d = scene.clearance_pose(&body, q).expect("clearance").distance;
        if d < nearest.0 {
            nearest = (d, k);
        }
    }
    let reported = verified.min_clearance.expect("clearance");
    eprintln!(
        "min clearance {:.3} mm at t = {:?} s; every sample measured: {:.3} mm at t = {:.2} s ({} poses checked)",
        reported * 1e3,
        verified.min_clearance_at,
        nearest.0 * 1e3,
        executed.t[nearest.1],
        verified.poses_checked
    );
    assert!(nearest.0.is_finite() && nearest.0 > 0.0);
    // (The same pose's clearance may differ in the last bits between the two computations.)
    assert!(reported <= nearest.0 + 1e-12, "verified {reported} m, a sample is at {} m", nearest.0);
    // Between two samples (10 ms) no robot point moves more than a few millimetres here.
    assert!(reported >= nearest.0 - 0.01, "verified {reported} m, samples no nearer than {} m", nearest.0);
}

/// The plan stage's cache key follows the planner's own checker, singularity margin included. With the
/// labyrinth's arm on a 60 cm boom below the body (so it swings freely), a pair whose straight segment
/// swings the arm through two singular poses at once (elbow and shoulder: the position Jacobian's
/// determinant keeps its sign, so the branches do not differ) is searched with the margin, so its key reads the world (moving a wall makes a new key), while without the margin the
/// planner keeps the straight segment and the key ignores the wall. A pair whose elbow flips side
/// (opposite branches) keeps its straight segment with the margin on, and says why.
#[test]
fn the_plan_cache_key_knows_when_the_singularity_margin_makes_a_straight_pair_a_search() {
    use amc_runtime::base::model::Mission;
    use amc_runtime::pipeline::executor::StageRunner as _;
    use amc_runtime::pipeline::graph::StageKind;
    use amc_runtime::stages::planning::MarginDrop;
    let root = amc_tests::workspace_root();
    let labyrinth = crate::sim_missions::check_file(&root.join("missions/labyrinth.mission")).mission;
    let pair = |from_deg: [f64; 3], to_deg: [f64; 3]| {
        let mut mission = labyrinth.clone();
        mission.constraints.clear();
        if let Some(arm) = mission.robot.arm.as_mut() {
            arm.mount.translation.vector.z -= 0.6;
        }
        mission.waypoints.truncate(2);
        mission.waypoints[1] = mission.waypoints[0].clone();
        mission.waypoints[1].name = "other_arm".into();
        for (k, (a, b)) in from_deg.iter().zip(&to_deg).enumerate() {
            mission.waypoints[0].config[4 + k] = a.to_radians();
            mission.waypoints[1].config[4 + k] = b.to_radians();
        }
        mission
    };
    let key = |mission: &Mission| {
        let graph = pipeline::standard_graph(mission).expect("graph");
        let options = PipelineOptions { bag_name: "k".into(), plan: PlanOptions::default() };
        let runner = Pipeline::new(mission, options);
        let node =
            graph.nodes().iter().find(|n| matches!(n.kind, StageKind::PlanSegment { .. })).expect("pair");
        runner.fingerprint(node).expect("fingerprint")
    };
    let planned = |mission: &Mission| {
        let path = amc_runtime::stages::planning::plan(mission, &PlanOptions::default()).expect("plan");
        (path.pairs[0].straight, path.pairs[0].margin_dropped)
    };
    let moved_wall = |mission: &Mission| {
        let mut moved = mission.clone();
        moved.world.obstacles[1].pose.translation.vector.x += 0.01;
        moved
    };
    let unguarded = |mission: &Mission| {
        let mut off = mission.clone();
        off.planner.singularity_margin = 0.0;
        off
    };

    let twice_singular = pair([-53.3, -44.1, -84.2], [-66.2, -12.3, 71.7]);
    let (straight, _) = planned(&twice_singular);
    assert!(!straight, "the margin makes the pair a search");
    assert_ne!(key(&twice_singular), key(&moved_wall(&twice_singular)));
    let off = unguarded(&twice_singular);
    assert_eq!(planned(&off), (true, None));
    assert_eq!(key(&off), key(&moved_wall(&off)));

    let elbow_flip = pair([-90.0, -30.0, -60.0], [-90.0, -30.0, 30.0]);
    assert_eq!(planned(&elbow_flip), (true, Some(MarginDrop::OppositeBranches)));
    assert_eq!(key(&elbow_flip), key(&moved_wall(&elbow_flip)));
}
