//! `amc publish` seen by a DDS stack that is not amc's: a trajectory subscriber on Eclipse Cyclone DDS
//! (`tests/python/cyclone_subscriber.py`, the `cyclonedds` Python binding, pinned in
//! tests/python/requirements.txt) receives the trajectories when it was waiting (`--linger 0` included)
//! and when it joins later (transient local), and sees amc's writers and participant go away at once on
//! SIGTERM. amc runs as its own process (the `amc` binary beside this suite binary), so the signal is a
//! real one.
//!
//! Cyclone is configured for loopback only (`CYCLONEDDS_URI`): the `lo` interface, no multicast (the
//! namespace's `lo` has none) and unicast discovery to 127.0.0.1, where RustDDS also announces its
//! participants. Like tests/suite/ros2.rs, the tests run only in a loopback-only network namespace.

use std::io::{BufRead, BufReader};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::cli::amc_binary;
use crate::ros2::loopback_only_or_reexec;

/// Cyclone DDS on loopback alone: unicast SPDP to 127.0.0.1 (participant indices 0..20 of the domain's
/// discovery ports), no multicast.
const CYCLONE_LOOPBACK: &str = "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"lo\"/>\
     </Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto\
     </ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer \
     address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
/// How long any one expected event may take.
const EVENT_TIMEOUT: Duration = Duration::from_secs(60);
/// How soon after SIGTERM the subscriber must see amc's writers and participant gone. Without the
/// disposes, Cyclone notices only when the participant's lease (RustDDS: 20 s and more) runs out.
const GONE_WITHIN: Duration = Duration::from_secs(3);

/// A copy of the bundled peg-in-hole mission in a temporary directory, built once (its cache warm, so
/// `amc publish` starts publishing at once); returns the directory, the mission path and the sample count.
fn built_mission() -> (tempfile::TempDir, String, usize) {
    let dir = tempfile::tempdir().unwrap();
    let mission = dir.path().join("peg_in_hole.mission");
    std::fs::copy(amc_tests::workspace_root().join("missions/peg_in_hole.mission"), &mission).unwrap();
    let mission = mission.to_str().unwrap().to_string();
    let (status, report, stderr) = crate::cli::amc(&["build", &mission, "--report", "json", "--quiet"]);
    assert_eq!(status, 0, "{stderr}");
    let report: Value = serde_json::from_str(&report).unwrap();
    let samples = report["samples"].as_u64().unwrap() as usize;
    (dir, mission, samples)
}

/// `amc publish MISSION --domain-id D --localhost-only EXTRA...` as a child process.
fn spawn_amc(mission: &str, domain_id: u16, extra: &[&str]) -> Child {
    Command::new(amc_binary())
        .args(["publish", mission, "--domain-id", &domain_id.to_string(), "--localhost-only"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start amc")
}

/// The Cyclone subscriber's JSON events, each with the instant this process read it.
struct Cyclone {
    child: Child,
    events: Receiver<(Instant, Value)>,
    seen: Vec<Value>,
}

impl Cyclone {
    fn start(domain_id: u16) -> Cyclone {
        let script = amc_tests::workspace_root().join("tests/python/cyclone_subscriber.py");
        let mut child = Command::new(crate::bag::python())
            .arg(script)
            .args([&domain_id.to_string(), "/amc", "120"])
            .env("CYCLONEDDS_URI", CYCLONE_LOOPBACK)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start the Cyclone DDS subscriber");
        let stdout: ChildStdout = child.stdout.take().unwrap();
        let (send, events) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let event = serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line}"));
                if send.send((Instant::now(), event)).is_err() {
                    break;
                }
            }
        });
        let mut cyclone = Cyclone { child, events, seen: Vec::new() };
        cyclone.wait_for("ready", 1);
        cyclone
    }

    /// Waits until `count` events named `name` have been seen in all; returns the instant of the last.
    fn wait_for(&mut self, name: &str, count: usize) -> Instant {
        let deadline = Instant::now() + EVENT_TIMEOUT;
        let mut last = Instant::now();
        while self.count(name) < count {
            match self.events.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok((at, event)) => {
                    if event["event"] == name {
                        last = at;
                    }
                    self.seen.push(event);
                }
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {
                    panic!("no {count} `{name}` events from the Cyclone subscriber; saw {:?}", self.seen)
                }
            }
        }
        last
    }

    fn count(&self, name: &str) -> usize {
        self.seen.iter().filter(|e| e["event"] == name).count()
    }

    fn events(&self, name: &str) -> Vec<&Value> {
        self.seen.iter().filter(|e| e["event"] == name).collect()
    }
}

impl Drop for Cyclone {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Both trajectories arrived whole: one point per sample, the arm's three joints.
fn check_data(cyclone: &Cyclone, samples: usize) {
    let data = cyclone.events("data");
    let uav = data.iter().find(|e| e["topic"] == "/amc/uav/trajectory").expect("UAV trajectory");
    let arm = data.iter().find(|e| e["topic"] == "/amc/arm/trajectory").expect("arm trajectory");
    assert_eq!(uav["points"].as_u64(), Some(samples as u64), "{uav}");
    assert_eq!(arm["points"].as_u64(), Some(samples as u64), "{arm}");
    assert_eq!(arm["joint_names"], serde_json::json!(["q1", "q2", "q3"]));
    assert_eq!(uav["joint_names"], serde_json::json!(["base_link"]));
    let first = &uav["first_position"];
    assert!(first[0].as_f64().unwrap().abs() < 1e-9 && (first[2].as_f64().unwrap() - 1.23).abs() < 1e-9);
}

/// Sends SIGTERM to amc and returns how long the subscriber took to see both writers and amc's
/// participant gone; amc exits 0.
fn terminate_and_time_departure(amc: &mut Child, cyclone: &mut Cyclone) -> Duration {
    let pid = amc.id().to_string();
    let sent = Instant::now();
    let status = Command::new("kill").args(["-TERM", &pid]).status().expect("kill");
    assert!(status.success());
    let writers_gone = cyclone.wait_for("publication_gone", 2);
    let participant_gone = cyclone.wait_for("participant_gone", 1);
    let exit = amc.wait().unwrap();
    let stderr = std::io::read_to_string(amc.stderr.take().unwrap()).unwrap();
    assert!(exit.success(), "amc after SIGTERM: {exit}\n{stderr}");
    for gone in cyclone.events("publication_gone").iter().chain(&cyclone.events("participant_gone")) {
        assert_eq!(gone["state"], "disposed", "deleted, not timed out: {gone}");
    }
    writers_gone.max(participant_gone) - sent
}

/// A subscriber waiting before amc starts gets both trajectories with `--linger 0`: amc exits by itself
/// only after every matched reader has acknowledged them. Cyclone discovers amc's writers with their
/// ROS 2 type names.
#[test]
fn linger_0_delivers_to_a_cyclone_subscriber_that_was_waiting() {
    if !loopback_only_or_reexec("ros2_cyclone::linger_0_delivers_to_a_cyclone_subscriber_that_was_waiting") {
        return;
    }
    let domain_id = 81;
    let (_dir, mission, samples) = built_mission();
    let mut cyclone = Cyclone::start(domain_id);
    let mut amc = spawn_amc(&mission, domain_id, &["--wait", "30", "--linger", "0"]);
    cyclone.wait_for("data", 2);
    let exit = amc.wait().unwrap();
    let stderr = std::io::read_to_string(amc.stderr.take().unwrap()).unwrap();
    assert!(exit.success(), "{exit}\n{stderr}");
    eprintln!("amc publish --linger 0: {stderr}");
    assert!(stderr.contains("acknowledged by every matched reader (1 + 1)"), "{stderr}");
    assert!(!stderr.contains("AMC0913"), "{stderr}");
    check_data(&cyclone, samples);
    let types: Vec<&str> = cyclone.events("publication").iter().filter_map(|e| e["type"].as_str()).collect();
    assert!(types.contains(&"trajectory_msgs::msg::dds_::MultiDOFJointTrajectory_"), "{types:?}");
    assert!(types.contains(&"trajectory_msgs::msg::dds_::JointTrajectory_"), "{types:?}");
    // Each writer announces its type's RIHS01 hash in its USER_DATA, as Jazzy's rmw does; the hash is
    // the one rosbags computes for ROS 2 Jazzy's definition of the type.
    for (topic, type_name) in [
        ("/amc/uav/trajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory"),
        ("/amc/arm/trajectory", "trajectory_msgs/msg/JointTrajectory"),
    ] {
        let publication = cyclone.events("publication").into_iter().find(|e| e["topic"] == topic);
        let publication =
            publication.unwrap_or_else(|| panic!("no publication on {topic}: {:?}", cyclone.seen));
        let expected = format!("typehash={};", rosbags_rihs01(type_name));
        assert_eq!(publication["user_data"].as_str(), Some(expected.as_str()), "{publication}");
    }
}

/// The RIHS01 hash of a ROS 2 Jazzy message type as rosbags computes it (its Jazzy type store).
fn rosbags_rihs01(type_name: &str) -> String {
    let script = format!(
        "from rosbags.typesys import Stores, get_typestore\n\
         print(get_typestore(Stores.ROS2_JAZZY).hash_rihs01({type_name:?}))"
    );
    let out = Command::new(crate::bag::python()).args(["-c", &script]).output().expect("run python");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let hash = String::from_utf8(out.stdout).unwrap().trim().to_string();
    assert!(hash.starts_with("RIHS01_") && hash.len() == 7 + 64, "{hash}");
    hash
}

/// A subscriber started after amc published still receives both trajectories (transient local), and on
/// SIGTERM amc deletes its writers and participant: the subscriber sees them disposed at once.
#[test]
fn a_late_cyclone_subscriber_receives_and_sees_amc_leave_on_sigterm() {
    if !loopback_only_or_reexec(
        "ros2_cyclone::a_late_cyclone_subscriber_receives_and_sees_amc_leave_on_sigterm",
    ) {
        return;
    }
    let domain_id = 82;
    let (_dir, mission, samples) = built_mission();
    // No `--linger`: amc publishes until interrupted.
    let mut amc = spawn_amc(&mission, domain_id, &["--wait", "0"]);
    std::thread::sleep(Duration::from_millis(1500));
    assert!(amc.try_wait().unwrap().is_none(), "amc exited before the signal");
    let mut cyclone = Cyclone::start(domain_id);
    cyclone.wait_for("data", 2);
    check_data(&cyclone, samples);
    let departure = terminate_and_time_departure(&mut amc, &mut cyclone);
    eprintln!("SIGTERM to writers and participant disposed at the subscriber: {departure:?}");
    assert!(departure < GONE_WITHIN, "{departure:?}");
}
