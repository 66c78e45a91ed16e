//! A rosbag2 bag on disk: a directory with one MCAP file and `metadata.yaml`.

use std::{
    collections::BTreeMap,
    fs::File,
    io::BufWriter,
    path::{Path, PathBuf},
};

use ftc_msgs::{definition, TypeName};

use crate::OfferedQos;

/// The rosbag2 metadata version written (ROS 2 Jazzy's).
pub const METADATA_VERSION: u32 = 8;

/// Why a bag could not be written.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The bag directory exists already (a bag is never overwritten, as with
    /// `ros2 bag record`).
    #[error("{0}: exists already; a bag is never overwritten")]
    Exists(PathBuf),
    /// A file system error.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// The MCAP file.
        path: PathBuf,
        /// The error.
        source: mcap::McapError,
    },
    /// The type's definition is not compiled in.
    #[error(transparent)]
    UnknownType(#[from] definition::UnknownType),
    /// A topic was added twice.
    #[error("topic {0} added twice")]
    DuplicateTopic(String),
    /// A message for a topic the bag does not have.
    #[error("no topic with id {0:?} in this bag")]
    UnknownTopic(TopicId),
}

/// A topic of a [`BagWriter`], from [`BagWriter::add_topic`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TopicId(usize);

struct Topic {
    name: String,
    type_name: TypeName,
    qos: OfferedQos,
    channel: u16,
    count: u64,
}

/// What a finished bag holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BagSummary {
    /// The bag directory.
    pub dir: PathBuf,
    /// Messages per topic, in the order the topics were added.
    pub topics: Vec<(String, u64)>,
    /// All messages.
    pub message_count: u64,
    /// First and last receive time, in ns since the Unix epoch (0, 0 when empty).
    pub time_range_ns: (u64, u64),
}

/// Writes one bag. Topics are added first (or as they appear); messages are
/// CDR bytes with their receive time; [`finish`](Self::finish) closes the
/// MCAP file and writes `metadata.yaml`. Dropped without `finish`, the MCAP
/// file is still closed (the mcap writer finishes it on drop) but the bag
/// has no metadata.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    mcap: mcap::Writer<BufWriter<File>>,
    topics: Vec<Topic>,
    sequence: u32,
    range: Option<(u64, u64)>,
}

impl BagWriter {
    /// Creates the bag directory `dir` (which must not exist) and its MCAP
    /// file `<dir name>_0.mcap`.
    pub fn create(dir: impl AsRef<Path>) -> Result<Self, BagError> {
        let dir = dir.as_ref().to_path_buf();
        if dir.exists() {
            return Err(BagError::Exists(dir));
        }
        std::fs::create_dir_all(&dir).map_err(|source| BagError::Io {
            path: dir.clone(),
            source,
        })?;
        let stem = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".to_owned());
        let file_name = format!("{stem}_0.mcap");
        let path = dir.join(&file_name);
        let file = File::create(&path).map_err(|source| BagError::Io {
            path: path.clone(),
            source,
        })?;
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("ftc-record ", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .create(BufWriter::new(file))
            .map_err(|source| BagError::Mcap { path, source })?;
        Ok(Self {
            dir,
            file_name,
            mcap,
            topics: Vec::new(),
            sequence: 0,
            range: None,
        })
    }

    fn mcap_path(&self) -> PathBuf {
        self.dir.join(&self.file_name)
    }

    /// Adds topic `name` of type `type_name` whose publisher offers `qos`.
    pub fn add_topic(
        &mut self,
        name: &str,
        type_name: TypeName,
        qos: OfferedQos,
    ) -> Result<TopicId, BagError> {
        if self.topics.iter().any(|t| t.name == name) {
            return Err(BagError::DuplicateTopic(name.to_owned()));
        }
        let schema_name = format!("{}/msg/{}", type_name.package, type_name.name);
        let text = definition::full_definition(type_name)?;
        let path = self.mcap_path();
        let schema = self
            .mcap
            .add_schema(&schema_name, "ros2msg", text.as_bytes())
            .map_err(|source| BagError::Mcap {
                path: path.clone(),
                source,
            })?;
        let mut metadata = BTreeMap::from([("offered_qos_profiles".to_owned(), qos.to_yaml())]);
        // rosbag2 (Jazzy) keeps the type's REP-2011 hash per channel.
        if let Some(h) = ftc_msgs::type_hash::message_type_hash(type_name) {
            metadata.insert("topic_type_hash".to_owned(), h.to_owned());
        }
        let channel = self
            .mcap
            .add_channel(schema, name, "cdr", &metadata)
            .map_err(|source| BagError::Mcap { path, source })?;
        self.topics.push(Topic {
            name: name.to_owned(),
            type_name,
            qos,
            channel,
            count: 0,
        });
        Ok(TopicId(self.topics.len() - 1))
    }

    /// Writes one message: its CDR bytes (with the encapsulation header),
    /// received at `log_time_ns` and published at `publish_time_ns` (ns
    /// since the Unix epoch).
    pub fn write(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), BagError> {
        let path = self.mcap_path();
        let t = self
            .topics
            .get_mut(topic.0)
            .ok_or(BagError::UnknownTopic(topic))?;
        let header = mcap::records::MessageHeader {
            channel_id: t.channel,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.mcap
            .write_to_known_channel(&header, cdr)
            .map_err(|source| BagError::Mcap { path, source })?;
        t.count += 1;
        self.sequence = self.sequence.wrapping_add(1);
        self.range = Some(match self.range {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        Ok(())
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.topics.iter().map(|t| t.count).sum()
    }

    /// Closes the MCAP file and writes `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        let path = self.mcap_path();
        self.mcap.finish().map_err(|source| BagError::Mcap {
            path: path.clone(),
            source,
        })?;
        let (start, end) = self.range.unwrap_or((0, 0));
        let yaml = self.metadata_yaml(start, end);
        let meta = self.dir.join("metadata.yaml");
        std::fs::write(&meta, yaml).map_err(|source| BagError::Io { path: meta, source })?;
        Ok(BagSummary {
            dir: self.dir.clone(),
            topics: self
                .topics
                .iter()
                .map(|t| (t.name.clone(), t.count))
                .collect(),
            message_count: self.message_count(),
            time_range_ns: (start, end),
        })
    }

    /// `metadata.yaml`, as rosbag2 (version [`METADATA_VERSION`]) writes it.
    fn metadata_yaml(&self, start: u64, end: u64) -> String {
        use std::fmt::Write as _;
        let count = self.message_count();
        let duration = end - start;
        let mut s = String::from("rosbag2_bagfile_information:\n");
        let _ = writeln!(s, "  version: {METADATA_VERSION}");
        s.push_str("  storage_identifier: mcap\n");
        let _ = writeln!(s, "  duration:\n    nanoseconds: {duration}");
        let _ = writeln!(s, "  starting_time:\n    nanoseconds_since_epoch: {start}");
        let _ = writeln!(s, "  message_count: {count}");
        s.push_str("  topics_with_message_count:\n");
        for t in &self.topics {
            // The QoS list is a YAML string inside the YAML, as rosbag2 keeps it.
            let qos = t.qos.to_yaml().replace('\n', "\\n");
            let _ = write!(
                s,
                "    - topic_metadata:\n        name: {}\n        type: {}/msg/{}\n        serialization_format: cdr\n        offered_qos_profiles: \"{qos}\"\n        type_description_hash: \"{}\"\n      message_count: {}\n",
                t.name,
                t.type_name.package,
                t.type_name.name,
                ftc_msgs::type_hash::message_type_hash(t.type_name).unwrap_or_default(),
                t.count
            );
        }
        s.push_str("  compression_format: \"\"\n  compression_mode: \"\"\n");
        let _ = writeln!(s, "  relative_file_paths:\n    - {}", self.file_name);
        let _ = writeln!(
            s,
            "  files:\n    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      duration:\n        nanoseconds: {duration}\n      message_count: {count}",
            self.file_name
        );
        s.push_str("  custom_data: ~\n  ros_distro: jazzy\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use ftc_msgs::{sensor_msgs::JointState, std_msgs::Float64MultiArray, RosMessage};

    use super::*;
    use crate::cdr;

    #[test]
    fn a_bag_is_never_overwritten() {
        let tmp = tempfile::tempdir().unwrap();
        let err = BagWriter::create(tmp.path()).err().unwrap();
        assert!(matches!(err, BagError::Exists(_)), "{err}");
    }

    #[test]
    fn a_written_bag_has_its_topics_counts_and_time_range() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run1");
        let mut bag = BagWriter::create(&dir).unwrap();
        let js = bag
            .add_topic("/joint_states", JointState::TYPE_NAME, OfferedQos::DEFAULT)
            .unwrap();
        let cmd = bag
            .add_topic(
                "/panda_sim/commands",
                Float64MultiArray::TYPE_NAME,
                OfferedQos::DEFAULT,
            )
            .unwrap();
        assert!(matches!(
            bag.add_topic("/joint_states", JointState::TYPE_NAME, OfferedQos::DEFAULT),
            Err(BagError::DuplicateTopic(_))
        ));
        let mut buf = Vec::new();
        cdr::serialize_into(&JointState::with_names(&["a"]), &mut buf).unwrap();
        bag.write(js, 2_000, 1_900, &buf).unwrap();
        bag.write(js, 3_000, 2_900, &buf).unwrap();
        cdr::serialize_into(&Float64MultiArray::default(), &mut buf).unwrap();
        bag.write(cmd, 2_500, 2_400, &buf).unwrap();
        let summary = bag.finish().unwrap();
        assert_eq!(summary.message_count, 3);
        assert_eq!(summary.time_range_ns, (2_000, 3_000));
        assert_eq!(
            summary.topics,
            [
                ("/joint_states".to_owned(), 2),
                ("/panda_sim/commands".to_owned(), 1)
            ]
        );
        let meta: serde_yaml::Value =
            serde_yaml::from_str(&std::fs::read_to_string(dir.join("metadata.yaml")).unwrap())
                .unwrap();
        let info = &meta["rosbag2_bagfile_information"];
        assert_eq!(info["version"], METADATA_VERSION);
        assert_eq!(info["message_count"], 3);
        assert_eq!(info["duration"]["nanoseconds"], 1_000);
        assert_eq!(info["relative_file_paths"][0], "run1_0.mcap");
        let topic = &info["topics_with_message_count"][0];
        assert_eq!(
            topic["topic_metadata"]["type"],
            "sensor_msgs/msg/JointState"
        );
        let qos: serde_yaml::Value = serde_yaml::from_str(
            topic["topic_metadata"]["offered_qos_profiles"]
                .as_str()
                .unwrap(),
        )
        .unwrap();
        assert_eq!(qos[0]["depth"], 10);
        // The type's hash, as rosbag2 records it (it was always "").
        let joint_state_hash = JointState::type_hash().unwrap();
        assert_eq!(
            topic["topic_metadata"]["type_description_hash"],
            joint_state_hash
        );
        let bytes = std::fs::read(dir.join("run1_0.mcap")).unwrap();
        assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let channel = summary
            .channels
            .values()
            .find(|c| c.topic == "/joint_states")
            .unwrap();
        assert_eq!(
            channel.metadata.get("topic_type_hash").map(String::as_str),
            Some(joint_state_hash)
        );
    }
}
