//! Publishing a mission's trajectories to ROS 2 over DDS with `ros2-client` (RustDDS), no ROS
//! installation needed.
//!
//! [`TrajectoryPublisher`] joins a DDS domain as node `/amc/<node name>`, offers the UAV reference on
//! `PREFIX/uav/trajectory` (trajectory_msgs/MultiDOFJointTrajectory) and the compensated arm motion on
//! `PREFIX/arm/trajectory` (trajectory_msgs/JointTrajectory), both reliable and transient-local with
//! history depth 1: a controller that subscribes later (with transient-local durability, as ROS 2
//! trajectory consumers of latched topics do) still receives the last published trajectory, for as long as
//! the publisher lives. The node's spinner runs on its own thread so discovery and the graph keep
//! working; dropping the publisher stops it.
//!
//! The two trajectory writers are RustDDS `DataWriter`s created directly on the node's participant
//! (ros2-client's `Publisher` does not expose its writer), so that [`TrajectoryPublisher::wait_for_acknowledgments`]
//! can wait, before amc exits, until every matched reliable reader has acknowledged each trajectory:
//! a matched reader is not yet a reader that has the data (`--linger 0` used to exit about 2 ms after
//! the subscriber's first data request, before any data was sent). Their matched readers come from the
//! writers' own publication-matched events. Dropping the publisher deletes the writers (SEDP dispose),
//! the node (its entry leaves `ros_discovery_info`) and, with the last handle, the participant (SPDP
//! dispose), so the node leaves `ros2 node list` at once.
//!
//! Each writer announces its type's RIHS01 hash in its discovery USER_DATA (`typehash=RIHS01_…;`, as
//! Jazzy's rmw does, so `ros2 topic info -v` shows it). RustDDS 0.15.1 (the newest) has no USER_DATA
//! QoS policy and never serialised USER_DATA for its own endpoints; the workspace uses it with a small
//! patch that adds both (vendor/rustdds, vendor/README.md).
//!
//! The message structs are the runtime's (`amc_runtime::output::emit::msgs`), the same the bag stores, so the
//! wire bytes equal the bag's CDR payloads. Build them with `emit::uav_trajectory_message` and
//! `emit::arm_trajectory_message` with a zero header stamp, which ROS trajectory controllers read as
//! "start on receipt".
//!
//! Networking: by default RustDDS uses every interface (multicast discovery, as any ROS 2 node).
//! [`PublishOptions::localhost_only`] restricts multicast and the advertised locators to 127.0.0.1 (like
//! `ROS_LOCALHOST_ONLY=1`); same-host participants then discover each other through RustDDS's unicast
//! SPDP announcements to the well-known ports on 127.0.0.1, which also works where loopback has no
//! multicast (a network namespace with only `lo`).

use std::net::{IpAddr, Ipv4Addr};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use amc_compiler::codes::CodeInfo;
use amc_compiler::codes::emit as emit_codes;
use amc_runtime::output::emit::msgs::RosMessage;
use amc_runtime::output::emit::msgs::trajectory_msgs::{JointTrajectory, MultiDOFJointTrajectory};
use amc_runtime::output::emit::{TopicNames, type_hash_of};
use ros2_client::dds::rustdds::{self, DataWriterStatus, QosPolicies, StatusEvented};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile};

/// How long a reliable publish waits for send-buffer space.
const SEND_WINDOW_WAIT: Duration = Duration::from_secs(2);

/// Why publishing failed.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("invalid topic names: {0}")]
    Topics(#[from] amc_runtime::output::emit::EmitError),
    #[error("invalid ROS name `{name}`: {reason}")]
    Name { name: String, reason: String },
    #[error("cannot join DDS domain {domain_id}: {reason}")]
    Domain { domain_id: u16, reason: String },
    #[error("cannot create the ROS 2 node `{node}`: {reason}")]
    Node { node: String, reason: String },
    #[error("cannot offer topic `{topic}`: {reason}")]
    Topic { topic: String, reason: String },
    #[error("publishing on `{topic}` failed: {reason}")]
    Publish { topic: String, reason: String },
}

impl Ros2Error {
    /// The diagnostic code of this error (registered in `amc_compiler::codes::emit`).
    pub fn code(&self) -> &'static CodeInfo {
        match self {
            Ros2Error::Topics(e) => emit_codes::for_emit_error(e),
            Ros2Error::Domain { .. } => &emit_codes::DDS_DOMAIN,
            Ros2Error::Name { .. } | Ros2Error::Node { .. } | Ros2Error::Topic { .. } => {
                &emit_codes::ROS2_ENTITY
            }
            Ros2Error::Publish { .. } => &emit_codes::ROS2_PUBLISH,
        }
    }
}

/// Options of [`TrajectoryPublisher::new`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PublishOptions {
    /// Prefix of the topics (default `/amc`), as for the bag.
    pub topic_prefix: String,
    /// DDS domain id (`ROS_DOMAIN_ID`), 0–232.
    pub domain_id: u16,
    /// Use only 127.0.0.1 (no LAN discovery or traffic).
    pub localhost_only: bool,
    /// Node name in namespace `/amc` (default `publisher`).
    pub node_name: String,
    /// Whether the robot has an arm: only then is the arm trajectory offered (default true).
    pub arm: bool,
}

impl Default for PublishOptions {
    fn default() -> Self {
        PublishOptions {
            topic_prefix: amc_runtime::output::emit::content::DEFAULT_TOPIC_PREFIX.into(),
            domain_id: 0,
            localhost_only: false,
            node_name: "publisher".into(),
            arm: true,
        }
    }
}

/// The highest DDS domain id whose RTPS ports (7400 + 250 · id + offsets) fit in 16 bits.
pub const MAX_DOMAIN_ID: u16 = 232;

/// Splits a fully qualified topic name into a ros2-client [`Name`] (namespace + base name).
pub fn ros_name(topic: &str) -> Result<Name, Ros2Error> {
    let bad = |reason: &str| Ros2Error::Name { name: topic.into(), reason: reason.into() };
    let (namespace, base) = topic.rsplit_once('/').ok_or_else(|| bad("not a fully qualified name"))?;
    let namespace = if namespace.is_empty() { "/" } else { namespace };
    Name::new(namespace, base).map_err(|e| bad(&format!("{e:?}")))
}

/// The ros2-client type name of message `M` (`pkg/msg/Type` → `pkg`, `Type`).
/// The USER_DATA of an endpoint's discovery data that carries its type's RIHS01 hash, as ROS 2 Jazzy's
/// rmw writes it (rmw_dds_common's `encode_type_hash_for_user_data_qos`): `typehash=RIHS01_<hex>;`.
/// `ros2 topic info -v` reads the hash from there. (RustDDS announces a writer's USER_DATA with the
/// patch in vendor/rustdds.)
pub fn type_hash_user_data(type_hash: &str) -> Vec<u8> {
    format!("typehash={type_hash};").into_bytes()
}

fn message_type_name<M: RosMessage>() -> MessageTypeName {
    let mut parts = M::TYPE_NAME.split('/');
    let package = parts.next().unwrap_or_default();
    let name = parts.next_back().unwrap_or_default();
    MessageTypeName::new(package, name)
}

/// Reliable, transient-local, keep-last-1: what a late-joining trajectory consumer needs.
pub fn latched_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(SEND_WINDOW_WAIT))
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// Creates a ros2-client [`Context`] on `domain_id`, restricted to 127.0.0.1 when `localhost_only`.
pub fn context(domain_id: u16, localhost_only: bool) -> Result<Context, Ros2Error> {
    let domain_error = |reason: String| Ros2Error::Domain { domain_id, reason };
    if domain_id > MAX_DOMAIN_ID {
        return Err(domain_error(format!("domain ids go from 0 to {MAX_DOMAIN_ID}")));
    }
    let mut builder =
        ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain_id).same_host_loopback(true);
    if localhost_only {
        builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let participant = builder.build().map_err(|e| domain_error(e.to_string()))?;
    Context::from_domain_participant(participant).map_err(|e| domain_error(e.to_string()))
}

/// A node with its spinner running on a background thread; stops and joins it when dropped.
pub struct SpinningNode {
    node: Node,
    spinner: Option<JoinHandle<()>>,
}

impl SpinningNode {
    /// Creates node `/amc/<name>` in `context` (no rosout, no parameter services) and starts its spinner.
    pub fn new(context: &Context, name: &str) -> Result<SpinningNode, Ros2Error> {
        let node_error = |reason: String| Ros2Error::Node { node: format!("/amc/{name}"), reason };
        let node_name = NodeName::new("/amc", name).map_err(|e| node_error(format!("{e:?}")))?;
        let options = NodeOptions::new().enable_rosout(false).start_parameter_services(false);
        let mut node = context.new_node(node_name, options).map_err(|e| node_error(format!("{e:?}")))?;
        let spinner = node.spinner().map_err(|e| node_error(e.to_string()))?;
        let handle = std::thread::Builder::new()
            .name(format!("amc-ros2-spin-{name}"))
            .spawn(move || {
                // The spinner returns when the node signals it to stop (on drop).
                let _ = futures::executor::block_on(spinner.spin());
            })
            .map_err(|e| node_error(e.to_string()))?;
        Ok(SpinningNode { node, spinner: Some(handle) })
    }

    pub fn node(&self) -> &Node {
        &self.node
    }

    pub fn node_mut(&mut self) -> &mut Node {
        &mut self.node
    }
}

impl Drop for SpinningNode {
    fn drop(&mut self) {
        self.node.stop_spinner();
        if let Some(handle) = self.spinner.take() {
            let _ = handle.join();
        }
    }
}

/// One trajectory topic's RustDDS writer and the readers it has matched.
struct TrajectoryWriter<M: RosMessage> {
    topic: String,
    writer: rustdds::no_key::DataWriterCdr<M>,
    /// Readers currently matched, from the writer's publication-matched events.
    matched: Mutex<usize>,
}

impl<M: RosMessage> TrajectoryWriter<M> {
    fn new(
        node: &SpinningNode,
        publisher: &rustdds::Publisher,
        topic: &str,
        type_name: MessageTypeName,
        qos: &QosProfile,
    ) -> Result<TrajectoryWriter<M>, Ros2Error> {
        let topic_error = |reason: String| Ros2Error::Topic { topic: topic.into(), reason };
        let dds_topic = node
            .node()
            .create_topic(&ros_name(topic)?, type_name, qos)
            .map_err(|e| topic_error(e.to_string()))?;
        let qos_policies = QosPolicies::from(qos).with_user_data(type_hash_user_data(&type_hash_of::<M>()?));
        let writer = publisher
            .create_datawriter_no_key_cdr::<M>(&dds_topic, Some(qos_policies))
            .map_err(|e| topic_error(e.to_string()))?;
        Ok(TrajectoryWriter { topic: topic.into(), writer, matched: Mutex::new(0) })
    }

    fn publish(&self, message: &M) -> Result<(), Ros2Error>
    where
        M: Clone,
    {
        self.writer
            .write(message.clone(), None)
            .map_err(|e| Ros2Error::Publish { topic: self.topic.clone(), reason: e.to_string() })
    }

    /// Readers matched now (drains the writer's status events).
    fn matched_readers(&self) -> usize {
        let mut matched = self.matched.lock().unwrap_or_else(|e| e.into_inner());
        while let Some(status) = self.writer.try_recv_status() {
            if let DataWriterStatus::PublicationMatched { current, .. } = status {
                *matched = usize::try_from(current.count()).unwrap_or(0);
            }
        }
        *matched
    }

    /// Waits until every matched reliable reader has acknowledged everything written, `deadline`
    /// passes or `stop` is set; returns whether they have.
    fn wait_acknowledged(&self, deadline: Instant, stop: &AtomicBool) -> Result<bool, Ros2Error> {
        loop {
            let now = Instant::now();
            let slice = deadline.saturating_duration_since(now).min(POLL);
            let acked = self
                .writer
                .wait_for_acknowledgments(slice)
                .map_err(|e| Ros2Error::Publish { topic: self.topic.clone(), reason: e.to_string() })?;
            if acked {
                return Ok(true);
            }
            if Instant::now() >= deadline || stop.load(Ordering::Relaxed) {
                return Ok(false);
            }
        }
    }
}

/// How often the waits look at the stop flag.
const POLL: Duration = Duration::from_millis(20);

/// Whether every matched reader acknowledged the trajectories ([`TrajectoryPublisher::wait_for_acknowledgments`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Acknowledgement {
    /// Every matched reliable reader of every offered topic acknowledged (also when none matched).
    Complete { matched: (usize, usize) },
    /// The wait ran out (or was interrupted) with these topics unacknowledged.
    Incomplete { topics: Vec<String> },
}

/// Publishes the UAV and arm trajectories (see the module documentation).
pub struct TrajectoryPublisher {
    // Field order is drop order: the writers, their DDS publisher, the node, the context (and with it
    // the participant).
    uav: TrajectoryWriter<MultiDOFJointTrajectory>,
    /// `None` for a robot without an arm ([`PublishOptions::arm`]).
    arm: Option<TrajectoryWriter<JointTrajectory>>,
    _dds_publisher: rustdds::Publisher,
    node: SpinningNode,
    topics: TopicNames,
    _context: Context,
}

impl TrajectoryPublisher {
    /// Joins the domain and offers the UAV trajectory, and the arm trajectory for a robot with an arm.
    pub fn new(options: &PublishOptions) -> Result<TrajectoryPublisher, Ros2Error> {
        TrajectoryPublisher::with_context(context(options.domain_id, options.localhost_only)?, options)
    }

    /// Offers the topics in an existing `context` (e.g. a DDS participant configured by the caller);
    /// `options.domain_id` and `options.localhost_only` are then not used.
    pub fn with_context(
        context: Context,
        options: &PublishOptions,
    ) -> Result<TrajectoryPublisher, Ros2Error> {
        let topics = TopicNames::new(&options.topic_prefix)?;
        let node = SpinningNode::new(&context, &options.node_name)?;
        let qos = latched_qos();
        let dds_publisher = context
            .domain_participant()
            .create_publisher(&QosPolicies::from(&qos))
            .map_err(|e| Ros2Error::Topic { topic: topics.uav_trajectory.clone(), reason: e.to_string() })?;
        let uav = TrajectoryWriter::new(
            &node,
            &dds_publisher,
            &topics.uav_trajectory,
            message_type_name::<MultiDOFJointTrajectory>(),
            &qos,
        )?;
        let arm = if options.arm {
            Some(TrajectoryWriter::new(
                &node,
                &dds_publisher,
                &topics.arm_trajectory,
                message_type_name::<JointTrajectory>(),
                &qos,
            )?)
        } else {
            None
        };
        Ok(TrajectoryPublisher { uav, arm, _dds_publisher: dds_publisher, node, topics, _context: context })
    }

    /// The topic names in use.
    pub fn topics(&self) -> &TopicNames {
        &self.topics
    }

    /// Publishes the UAV trajectory and, for a robot with an arm, the arm trajectory. Late subscribers
    /// receive the last ones published while this publisher lives.
    pub fn publish(
        &self,
        uav: &MultiDOFJointTrajectory,
        arm: Option<&JointTrajectory>,
    ) -> Result<(), Ros2Error> {
        self.uav.publish(uav)?;
        if let (Some(arm), Some(writer)) = (arm, &self.arm) {
            writer.publish(arm)?;
        }
        Ok(())
    }

    /// Whether the arm trajectory is offered.
    pub fn offers_arm(&self) -> bool {
        self.arm.is_some()
    }

    /// The node's graph (ros2-client's view of the domain).
    pub fn node(&self) -> &Node {
        self.node.node()
    }

    /// Readers matched by the writers of (UAV trajectory, arm trajectory); the arm's count is 0 when it
    /// is not offered.
    pub fn subscription_counts(&self) -> (usize, usize) {
        let arm = self.arm.as_ref().map_or(0, TrajectoryWriter::matched_readers);
        (self.uav.matched_readers(), arm)
    }

    /// Waits until every offered topic has at least one matched subscription, or `timeout` passes;
    /// returns whether they have.
    pub fn wait_for_subscriptions(&self, timeout: Duration) -> bool {
        self.wait_for_subscriptions_or_stop(timeout, &AtomicBool::new(false))
    }

    /// [`Self::wait_for_subscriptions`], returning early (false) once `stop` is set.
    pub fn wait_for_subscriptions_or_stop(&self, timeout: Duration, stop: &AtomicBool) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            let (uav, arm) = self.subscription_counts();
            if uav > 0 && (arm > 0 || self.arm.is_none()) {
                return true;
            }
            if Instant::now() >= deadline || stop.load(Ordering::Relaxed) {
                return false;
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits until every reliable reader matched by each writer has acknowledged everything published
    /// (RustDDS's `DataWriter::wait_for_acknowledgments`), for at most `timeout` in all or until `stop`
    /// is set.
    pub fn wait_for_acknowledgments(
        &self,
        timeout: Duration,
        stop: &AtomicBool,
    ) -> Result<Acknowledgement, Ros2Error> {
        let deadline = Instant::now() + timeout;
        let mut unacknowledged = Vec::new();
        if !self.uav.wait_acknowledged(deadline, stop)? {
            unacknowledged.push(self.uav.topic.clone());
        }
        if let Some(arm) = &self.arm
            && !arm.wait_acknowledged(deadline, stop)?
        {
            unacknowledged.push(arm.topic.clone());
        }
        Ok(if unacknowledged.is_empty() {
            Acknowledgement::Complete { matched: self.subscription_counts() }
        } else {
            Acknowledgement::Incomplete { topics: unacknowledged }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_names_split_into_namespace_and_base() {
        assert!(ros_name("/amc/uav/trajectory").is_ok());
        assert!(ros_name("/trajectory").is_ok());
        assert!(ros_name("trajectory").is_err());
    }

    #[test]
    fn type_names_are_split_for_dds() {
        let name = message_type_name::<MultiDOFJointTrajectory>();
        assert_eq!(name.dds_msg_type(), "trajectory_msgs::msg::dds_::MultiDOFJointTrajectory_");
    }

    #[test]
    fn errors_map_to_their_codes() {
        let prefix =
            amc_runtime::output::emit::EmitError::InvalidTopicPrefix { prefix: "amc".into(), reason: "x" };
        assert_eq!(Ros2Error::Topics(prefix).code().code, "AMC0902");
        assert_eq!(Ros2Error::Domain { domain_id: 300, reason: "x".into() }.code().code, "AMC0907");
        let entity = Ros2Error::Node { node: "/amc/publisher".into(), reason: "x".into() };
        assert_eq!(entity.code().code, "AMC0908");
        assert_eq!(Ros2Error::Publish { topic: "/t".into(), reason: "x".into() }.code().code, "AMC0909");
    }

    #[test]
    fn domain_ids_beyond_the_port_range_are_refused() {
        assert!(matches!(context(MAX_DOMAIN_ID + 1, true), Err(Ros2Error::Domain { .. })));
    }
}
