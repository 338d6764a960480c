//! A rosbag2 writer for the MCAP storage: returns the bag's `metadata.yaml` and its one `.mcap` file as
//! bytes, laid out as `ros2 bag record -s mcap` (ROS 2 Jazzy, rosbag2 0.26) writes them.
//!
//! What rosbag2 writes, and so what this writes (from `rosbag2_storage_mcap/src/mcap_storage.cpp`,
//! `rosbag2_cpp/src/rosbag2_cpp/writers/sequential_writer.cpp` and `rosbag2_storage/yaml.hpp`):
//! - The directory `NAME/` holds `metadata.yaml` and `NAME_0.mcap`.
//! - MCAP header profile `ros2`; chunked, uncompressed records (the `none` storage preset).
//! - One schema per message type: name `pkg/msg/Type`, encoding `ros2msg`, data the full concatenated
//!   message definition.
//! - One channel per topic: message encoding `cdr`, metadata `offered_qos_profiles` and
//!   `topic_type_hash` (the RIHS01 hash of the type). `offered_qos_profiles` is the QoS the topic's
//!   publisher offered, as a recorder saw it ([`OfferedQos`]), in metadata version 8's encoding: the
//!   YAML text of a sequence of one `rmw_qos_profile_t` mapping with integer enums and `sec`/`nsec`
//!   durations (rosbag2_storage `qos.cpp`, `convert<rclcpp::QoS>::encode` for `version < 9`, dumped by
//!   yaml-cpp). The same text is the topic's `offered_qos_profiles` string in `metadata.yaml`, as
//!   Humble's and Iron's MCAP plugin store it; `ros2 bag play` offers it again, so a transient-local
//!   subscriber (tf2's static listener, RViz's robot model) receives the latched topics on replay.
//! - Messages with `sequence` 0 and `publish_time` = `log_time` (the receive and send stamps of a
//!   recording, identical here), written in log-time order.
//! - A metadata record named `rosbag2` whose `serialized_metadata` is the bag metadata as YAML, which
//!   `ros2 bag info FILE.mcap` reads when `metadata.yaml` is absent.
//! - `metadata.yaml`: `rosbag2_bagfile_information` with version, storage identifier `mcap`, duration,
//!   starting time, counts per topic and per file, compression fields, `custom_data` and `ros_distro`
//!   (`jazzy`, the distribution the schemas come from), in yaml-cpp's block layout. `custom_data` holds
//!   one entry, `generator: "amc VERSION"` ([`GENERATOR`]): the marker by which the CLI recognises a
//!   directory as amc's own earlier output, the only kind it replaces ([`generator_of`]).
//!
//! Two deliberate differences: the metadata `version` is 8, not Jazzy's 9, because version 9 stores
//! `offered_qos_profiles` as a YAML list that Humble's reader rejects, while 8 stores it as a string
//! that Humble, Iron, Jazzy and later all read (the two versions have the same fields otherwise); and
//! chunk CRCs are computed (rosbag2 skips them for speed), so readers can check the data.
//!
//! Output is a pure function of the input: no wall clock, no host name, no randomness, topics in the
//! order they were added.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Cursor;
use std::marker::PhantomData;

use super::cdr;
use super::error::EmitError;
use super::msgs::RosMessage;

/// The metadata version written (see the module documentation for why 8).
pub const METADATA_VERSION: u32 = 8;
/// The distribution recorded in the metadata: the one the message definitions are from.
pub const ROS_DISTRO: &str = "jazzy";
/// The key of the `custom_data` entry naming the program that wrote the bag.
pub const GENERATOR_KEY: &str = "generator";
/// The value of that entry in the bags amc writes: amc's name and version.
pub const GENERATOR: &str = concat!("amc ", env!("CARGO_PKG_VERSION"));

/// The `generator` of a rosbag2 `metadata.yaml` text when amc wrote it: the value of
/// `custom_data: {generator: "amc …"}` (any amc version), or `None` for metadata of another recorder
/// (rosbag2's `custom_data` is a map of strings that recorders and users fill as they like; amc's
/// marker is an `amc ` value under this key). Reads the layout [`Rosbag2Writer`] writes: the key on
/// the line after `custom_data:`, indented deeper.
pub fn generator_of(metadata_yaml: &str) -> Option<&str> {
    if !metadata_yaml.starts_with("rosbag2_bagfile_information:") {
        return None;
    }
    let mut lines = metadata_yaml.lines();
    let header = lines.find(|l| l.trim_start().starts_with("custom_data:"))?;
    let depth = header.len() - header.trim_start().len();
    let entry = lines.next()?;
    if entry.len() - entry.trim_start().len() <= depth {
        return None;
    }
    let value = entry.trim().strip_prefix(GENERATOR_KEY)?.strip_prefix(':')?.trim();
    let value = value.strip_prefix('"').and_then(|v| v.strip_suffix('"')).unwrap_or(value);
    value.starts_with("amc ").then_some(value)
}

/// The MCAP chunk size of the MCAP C++ writer that rosbag2 uses (bytes, uncompressed).
const CHUNK_SIZE: u64 = 768 * 1024;

/// A finished bag: the directory name and the two files it holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rosbag2 {
    /// The bag directory's name (`NAME`).
    pub directory_name: String,
    /// The text of `NAME/metadata.yaml`.
    pub metadata_yaml: String,
    /// The file name of the MCAP file inside the directory (`NAME_0.mcap`).
    pub mcap_file_name: String,
    /// The MCAP file's bytes.
    pub mcap: Vec<u8>,
}

impl Rosbag2 {
    /// The files of the bag directory, as (file name, contents), `metadata.yaml` first.
    pub fn files(&self) -> [(&str, &[u8]); 2] {
        [
            ("metadata.yaml", self.metadata_yaml.as_bytes()),
            (self.mcap_file_name.as_str(), self.mcap.as_slice()),
        ]
    }
}

/// A topic of a [`Rosbag2Writer`], typed by its message so that only that message type can be written to
/// it.
#[derive(Debug)]
pub struct TopicId<M> {
    index: usize,
    message: PhantomData<fn(&M)>,
}

impl<M> Clone for TopicId<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for TopicId<M> {}

/// Reliability of an offered QoS profile (`rmw_qos_reliability_policy_t`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}

/// Durability of an offered QoS profile (`rmw_qos_durability_policy_t`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Late joiners receive the last `depth` messages ("latched").
    TransientLocal,
    Volatile,
}

/// The QoS a topic's publisher offered, as a recorder sees it on the graph: history keep-last `depth`,
/// a reliability and a durability; deadline, lifespan and liveliness lease infinite
/// (`RMW_DURATION_INFINITE`, which is how Jazzy's rmw reports "not set"), liveliness automatic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OfferedQos {
    pub reliability: Reliability,
    pub durability: Durability,
    /// Keep-last history depth (messages).
    pub depth: u32,
}

/// `RMW_DURATION_INFINITE` (rmw `time.h`): `{9223372036 s, 854775807 ns}`, i.e. `i64::MAX` ns.
pub const RMW_DURATION_INFINITE: (u64, u64) = (9_223_372_036, 854_775_807);

impl OfferedQos {
    /// Reliable, transient local, keep last 1: a message published once for late joiners
    /// (`/tf_static` as tf2's `StaticTransformBroadcaster` offers it, `/robot_description` as
    /// `robot_state_publisher` does).
    pub const LATCHED: OfferedQos =
        OfferedQos { reliability: Reliability::Reliable, durability: Durability::TransientLocal, depth: 1 };

    /// Reliable, volatile, keep last `depth`: a stream of samples.
    pub const fn stream(depth: u32) -> OfferedQos {
        OfferedQos { reliability: Reliability::Reliable, durability: Durability::Volatile, depth }
    }

    /// The profile as one `rmw_qos_profile_t` mapping in rosbag2's metadata version 8 encoding, as
    /// yaml-cpp dumps the sequence of it (block style, no final line break): field order and names of
    /// `convert<rclcpp::QoS>::encode`, enums as their `rmw/types.h` integers (history keep-last 1;
    /// reliability reliable 1, best effort 2; durability transient local 1, volatile 2; liveliness
    /// automatic 1), durations as `sec`/`nsec` mappings.
    pub fn to_yaml_v8(&self) -> String {
        let reliability = match self.reliability {
            Reliability::Reliable => 1,
            Reliability::BestEffort => 2,
        };
        let durability = match self.durability {
            Durability::TransientLocal => 1,
            Durability::Volatile => 2,
        };
        let (sec, nsec) = RMW_DURATION_INFINITE;
        let infinite = format!("\n    sec: {sec}\n    nsec: {nsec}");
        format!(
            "- history: 1\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  \
             deadline:{infinite}\n  lifespan:{infinite}\n  liveliness: 1\n  liveliness_lease_duration:{infinite}\n  \
             avoid_ros_namespace_conventions: false",
            depth = self.depth
        )
    }
}

struct TopicEntry {
    name: String,
    qos: OfferedQos,
    type_name: &'static str,
    schema: &'static str,
    type_hash: String,
    message_count: u64,
}

struct Record {
    topic: usize,
    log_time_ns: u64,
    data: Vec<u8>,
}

/// Collects topics and messages, then produces the bag with [`Rosbag2Writer::finish`].
pub struct Rosbag2Writer {
    directory_name: String,
    topics: Vec<TopicEntry>,
    records: Vec<Record>,
}

/// Checks a ROS 2 fully qualified topic name: `/` followed by tokens of `[A-Za-z0-9_]` separated by
/// single `/`, no token starting with a digit, no trailing `/` (rmw's `validate_full_topic_name`).
pub fn validate_topic_name(name: &str) -> Result<(), EmitError> {
    let invalid = |reason| EmitError::InvalidTopicName { name: name.into(), reason };
    let Some(rest) = name.strip_prefix('/') else {
        return Err(invalid("a topic name starts with `/`"));
    };
    if rest.is_empty() {
        return Err(invalid("a topic name needs at least one token after `/`"));
    }
    for token in rest.split('/') {
        if token.is_empty() {
            return Err(invalid("empty token (`//` or a trailing `/`)"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(invalid("a token must not start with a digit"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(invalid("only letters, digits, `_` and `/` are allowed"));
        }
    }
    Ok(())
}

impl Rosbag2Writer {
    /// A writer for the bag directory `directory_name` (its base name, e.g. `peg_in_hole_bag`).
    pub fn new(directory_name: &str) -> Result<Self, EmitError> {
        let invalid = |reason| EmitError::InvalidBagName { name: directory_name.into(), reason };
        if directory_name.is_empty() || directory_name == "." || directory_name == ".." {
            return Err(invalid("the bag directory needs a name"));
        }
        if directory_name.contains(['/', '\\', '\0']) {
            return Err(invalid("the bag name is a directory's base name, without `/`, `\\` or NUL"));
        }
        Ok(Rosbag2Writer { directory_name: directory_name.into(), topics: Vec::new(), records: Vec::new() })
    }

    /// Adds a topic with message type `M`, recorded as offered with `qos`. Topics appear in the bag in
    /// the order they are added.
    pub fn add_topic<M: RosMessage>(&mut self, name: &str, qos: OfferedQos) -> Result<TopicId<M>, EmitError> {
        validate_topic_name(name)?;
        if self.topics.iter().any(|t| t.name == name) {
            return Err(EmitError::DuplicateTopic(name.into()));
        }
        let type_hash = super::type_hash_of::<M>()?;
        self.topics.push(TopicEntry {
            name: name.into(),
            qos,
            type_name: M::TYPE_NAME,
            schema: M::SCHEMA,
            type_hash,
            message_count: 0,
        });
        Ok(TopicId { index: self.topics.len() - 1, message: PhantomData })
    }

    /// Records `message` on `topic` at `log_time_ns` (nanoseconds since the Unix epoch).
    pub fn write<M: RosMessage>(
        &mut self,
        topic: TopicId<M>,
        log_time_ns: u64,
        message: &M,
    ) -> Result<(), EmitError> {
        let entry = self.topics.get_mut(topic.index).ok_or_else(|| {
            EmitError::Mcap(format!("topic id {} does not belong to this writer", topic.index))
        })?;
        let data = cdr::encode(message)
            .map_err(|source| EmitError::Serialize { topic: entry.name.clone(), source })?;
        entry.message_count += 1;
        self.records.push(Record { topic: topic.index, log_time_ns, data });
        Ok(())
    }

    /// The bag: `metadata.yaml` and the MCAP file.
    pub fn finish(mut self) -> Result<Rosbag2, EmitError> {
        // Log-time order; messages with equal times keep the order they were written in.
        self.records.sort_by_key(|r| r.log_time_ns);
        let summary = BagSummary {
            start_ns: self.records.first().map_or(0, |r| r.log_time_ns),
            end_ns: self.records.last().map_or(0, |r| r.log_time_ns),
            message_count: self.records.len() as u64,
        };
        let mcap_file_name = format!("{}_0.mcap", self.directory_name);
        let serialized_metadata = metadata_yaml_body(&self.topics, &summary, &mcap_file_name, 0);
        let mcap = self.write_mcap(&serialized_metadata)?;
        let metadata_yaml = format!(
            "rosbag2_bagfile_information:\n{}",
            metadata_yaml_body(&self.topics, &summary, &mcap_file_name, 2)
        );
        Ok(Rosbag2 { directory_name: self.directory_name, metadata_yaml, mcap_file_name, mcap })
    }

    fn write_mcap(&self, serialized_metadata: &str) -> Result<Vec<u8>, EmitError> {
        let mcap_error = |e: mcap::McapError| EmitError::Mcap(e.to_string());
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .chunk_size(Some(CHUNK_SIZE))
            .use_chunks(true);
        // Room for the messages, their record headers and indexes, and the schemas, so the buffer
        // rarely grows.
        let payload: usize = self.records.iter().map(|r| r.data.len() + 64).sum();
        let schemas: usize = self.topics.iter().map(|t| t.schema.len() + 256).sum();
        let buffer = Vec::with_capacity(payload + schemas + 4096);
        let mut writer = options.create(Cursor::new(buffer)).map_err(mcap_error)?;
        let mut channel_ids = Vec::with_capacity(self.topics.len());
        for topic in &self.topics {
            let schema_id =
                writer.add_schema(topic.type_name, "ros2msg", topic.schema.as_bytes()).map_err(mcap_error)?;
            let metadata = BTreeMap::from([
                ("offered_qos_profiles".to_string(), topic.qos.to_yaml_v8()),
                ("topic_type_hash".to_string(), topic.type_hash.clone()),
            ]);
            channel_ids
                .push(writer.add_channel(schema_id, &topic.name, "cdr", &metadata).map_err(mcap_error)?);
        }
        for record in &self.records {
            let channel_id = channel_ids
                .get(record.topic)
                .copied()
                .ok_or_else(|| EmitError::Mcap(format!("no channel for topic index {}", record.topic)))?;
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: 0,
                log_time: record.log_time_ns,
                publish_time: record.log_time_ns,
            };
            writer.write_to_known_channel(&header, &record.data).map_err(mcap_error)?;
        }
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "rosbag2".into(),
                metadata: BTreeMap::from([(
                    "serialized_metadata".to_string(),
                    serialized_metadata.to_string(),
                )]),
            })
            .map_err(mcap_error)?;
        writer.finish().map_err(mcap_error)?;
        Ok(writer.into_inner().into_inner())
    }
}

struct BagSummary {
    start_ns: u64,
    end_ns: u64,
    message_count: u64,
}

/// A YAML scalar as yaml-cpp would print a string: plain when that reads back as the same string,
/// double-quoted otherwise.
fn yaml_string(s: &str) -> String {
    let plain_chars = s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '.' | '-'));
    let starts_like_text = s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '/' || c == '_');
    let keyword = matches!(
        s.to_ascii_lowercase().as_str(),
        "true" | "false" | "yes" | "no" | "on" | "off" | "null" | "y" | "n" | ".inf" | ".nan"
    );
    if !s.is_empty() && plain_chars && starts_like_text && !keyword {
        return s.to_string();
    }
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                let _ = write!(out, "\\x{:02x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The `BagMetadata` mapping in yaml-cpp's block layout, every line indented by `indent` spaces.
fn metadata_yaml_body(topics: &[TopicEntry], summary: &BagSummary, file_name: &str, indent: usize) -> String {
    let pad = " ".repeat(indent);
    let duration = summary.end_ns - summary.start_ns;
    let mut y = String::new();
    let mut line = |depth: usize, text: &str| {
        y.push_str(&pad);
        y.push_str(&" ".repeat(depth));
        y.push_str(text);
        y.push('\n');
    };
    line(0, &format!("version: {METADATA_VERSION}"));
    line(0, "storage_identifier: mcap");
    line(0, "duration:");
    line(2, &format!("nanoseconds: {duration}"));
    line(0, "starting_time:");
    line(2, &format!("nanoseconds_since_epoch: {}", summary.start_ns));
    line(0, &format!("message_count: {}", summary.message_count));
    if topics.is_empty() {
        line(0, "topics_with_message_count: []");
    } else {
        line(0, "topics_with_message_count:");
        for topic in topics {
            line(2, "- topic_metadata:");
            line(6, &format!("name: {}", yaml_string(&topic.name)));
            line(6, &format!("type: {}", yaml_string(topic.type_name)));
            line(6, "serialization_format: cdr");
            line(6, &format!("offered_qos_profiles: {}", yaml_string(&topic.qos.to_yaml_v8())));
            line(6, &format!("type_description_hash: {}", yaml_string(&topic.type_hash)));
            line(4, &format!("message_count: {}", topic.message_count));
        }
    }
    line(0, "compression_format: \"\"");
    line(0, "compression_mode: \"\"");
    line(0, "relative_file_paths:");
    line(2, &format!("- {}", yaml_string(file_name)));
    line(0, "files:");
    line(2, &format!("- path: {}", yaml_string(file_name)));
    line(4, "starting_time:");
    line(6, &format!("nanoseconds_since_epoch: {}", summary.start_ns));
    line(4, "duration:");
    line(6, &format!("nanoseconds: {duration}"));
    line(4, &format!("message_count: {}", summary.message_count));
    line(0, "custom_data:");
    line(2, &format!("{GENERATOR_KEY}: {}", yaml_string(GENERATOR)));
    line(0, &format!("ros_distro: {ROS_DISTRO}"));
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::emit::msgs::{geometry_msgs::PoseStamped, std_msgs};

    #[test]
    fn topic_names_follow_ros2_rules() {
        for good in ["/tf", "/amc/uav/trajectory", "/a_b/c1"] {
            assert!(validate_topic_name(good).is_ok(), "{good}");
        }
        for bad in ["tf", "/", "/a//b", "/a/", "/1a", "/a-b", "/a b"] {
            assert!(matches!(validate_topic_name(bad), Err(EmitError::InvalidTopicName { .. })), "{bad}");
        }
    }

    #[test]
    fn bag_names_are_base_names() {
        assert!(Rosbag2Writer::new("mission.bag").is_ok());
        for bad in ["", ".", "..", "a/b", "a\\b"] {
            assert!(matches!(Rosbag2Writer::new(bad), Err(EmitError::InvalidBagName { .. })), "{bad:?}");
        }
    }

    #[test]
    fn yaml_strings_are_quoted_only_when_needed() {
        assert_eq!(yaml_string("/amc/ee/planned"), "/amc/ee/planned");
        assert_eq!(yaml_string("x.bag_0.mcap"), "x.bag_0.mcap");
        assert_eq!(yaml_string(""), "\"\"");
        assert_eq!(yaml_string("true"), "\"true\"");
        assert_eq!(yaml_string("12_0.mcap"), "\"12_0.mcap\"");
        assert_eq!(yaml_string("a: b"), "\"a: b\"");
        assert_eq!(yaml_string("q\"\n"), "\"q\\\"\\n\"");
    }

    /// amc's marker is recognised in amc's layout only: another recorder's `custom_data` (empty,
    /// another generator, a `generator` that is not amc) or a document that is not rosbag2's is not.
    #[test]
    fn only_amcs_generator_marks_a_bag_as_amcs() {
        let with = |custom: &str| {
            format!("rosbag2_bagfile_information:\n  version: 5\n{custom}  ros_distro: jazzy\n")
        };
        assert_eq!(generator_of(&with("  custom_data:\n    generator: \"amc 0.0.9\"\n")), Some("amc 0.0.9"));
        for other in [
            "  custom_data: ~\n",
            "  custom_data: {}\n",
            "  custom_data:\n    generator: \"ros2bag 0.26\"\n",
            "  custom_data:\n    note: \"amc 0.1.0\"\n",
            "",
        ] {
            assert_eq!(generator_of(&with(other)), None, "{other}");
        }
        assert_eq!(generator_of("custom_data:\n  generator: \"amc 0.1.0\"\n"), None, "not rosbag2 metadata");
    }

    #[test]
    fn duplicate_topics_are_rejected() {
        let mut w = Rosbag2Writer::new("b").unwrap();
        w.add_topic::<std_msgs::String>("/x", OfferedQos::LATCHED).unwrap();
        let again = w.add_topic::<PoseStamped>("/x", OfferedQos::stream(10));
        assert!(matches!(again, Err(EmitError::DuplicateTopic(_))));
    }

    #[test]
    fn metadata_counts_and_times_come_from_the_messages() {
        let mut w = Rosbag2Writer::new("b").unwrap();
        let s = w.add_topic::<std_msgs::String>("/s", OfferedQos::LATCHED).unwrap();
        let p = w.add_topic::<PoseStamped>("/p", OfferedQos::stream(10)).unwrap();
        w.write(p, 3_000, &PoseStamped::default()).unwrap();
        w.write(s, 1_000, &std_msgs::String { data: "hi".into() }).unwrap();
        w.write(p, 2_500, &PoseStamped::default()).unwrap();
        let bag = w.finish().unwrap();
        assert_eq!(bag.mcap_file_name, "b_0.mcap");
        let y = &bag.metadata_yaml;
        assert!(
            y.starts_with("rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n"),
            "{y}"
        );
        assert!(y.contains("  duration:\n    nanoseconds: 2000\n"), "{y}");
        assert!(y.contains("  starting_time:\n    nanoseconds_since_epoch: 1000\n"), "{y}");
        assert!(y.contains("  message_count: 3\n"), "{y}");
        assert!(y.contains("        name: /p\n        type: geometry_msgs/msg/PoseStamped\n"), "{y}");
        assert!(y.contains("        type_description_hash: RIHS01_"), "{y}");
        assert!(y.contains("      message_count: 2\n"), "{y}");
        assert!(y.contains("  relative_file_paths:\n    - b_0.mcap\n"), "{y}");
        assert!(
            y.contains(&format!("  custom_data:\n    generator: \"amc {}\"\n", env!("CARGO_PKG_VERSION")))
        );
        assert_eq!(generator_of(y), Some(GENERATOR));
        assert!(bag.mcap.starts_with(b"\x89MCAP0\r\n"));
        assert!(bag.mcap.ends_with(b"\x89MCAP0\r\n"));
    }
}
