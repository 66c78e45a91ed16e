//! Recording ftc's topics as rosbag2 bags.
//!
//! A bag is what `ros2 bag record -s mcap` writes: a directory holding one
//! MCAP file and `metadata.yaml`. In the MCAP file (rosbag2's `ros2`
//! profile) every topic is a channel with message encoding `cdr`, the
//! `offered_qos_profiles` of its publisher as metadata, and a schema of
//! encoding `ros2msg` holding the type's full `.msg` definition
//! ([`ftc_msgs::definition`]); each message is the CDR bytes as they went
//! over DDS. `ros2 bag info/play`, Foxglove and the `rosbags` Python package
//! read it.
//!
//! - [`BagWriter`]: the bag on disk (no ROS, no DDS);
//! - [`cdr`]: a message's CDR bytes, as RustDDS puts them on the wire;
//! - [`OfferedQos`]: the QoS line rosbag2 keeps per topic;
//! - the `ftc_recorder` node (`src/bin`) subscribes to the graph's topics
//!   and writes them with a [`BagWriter`].
#![warn(missing_docs)]

pub mod bag;
pub mod cdr;
pub mod qos;

pub use bag::{BagError, BagSummary, BagWriter, TopicId};
pub use qos::OfferedQos;
