//! The error type of the ROS adapters.

/// What went wrong while setting up or using ROS entities.
///
/// Each variant names the offending value, so a binary can report it as is.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// `ROS_DOMAIN_ID` is not a number in the range ROS allows here.
    #[error("ROS_DOMAIN_ID={value:?} is invalid: {reason}")]
    InvalidDomainId {
        /// The variable's value as found.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// A node name or namespace breaks the ROS naming rules.
    #[error("invalid node name {namespace:?} / {name:?}: {reason}")]
    InvalidNodeName {
        /// The namespace given.
        namespace: String,
        /// The node's base name given.
        name: String,
        /// Which rule it breaks.
        reason: String,
    },
    /// A topic or service name breaks the ROS naming rules.
    #[error("invalid topic or service name {name:?}: {reason}")]
    InvalidName {
        /// The name given.
        name: String,
        /// Which rule it breaks.
        reason: String,
    },
    /// A `--ros-args` argument that is malformed or not supported.
    #[error("bad --ros-args argument {arg:?}: {reason}")]
    BadRosArg {
        /// The argument.
        arg: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A parameter value refused at start-up (a default or a `-p` override).
    #[error("parameter {name:?}: {reason}")]
    BadParameter {
        /// Parameter name.
        name: String,
        /// Why the value is refused.
        reason: String,
    },
    /// The DDS layer failed to create something.
    #[error("could not create {what}: {reason}")]
    Create {
        /// What was being created (e.g. "publisher on /joint_states").
        what: String,
        /// The DDS layer's error.
        reason: String,
    },
    /// Publishing failed.
    #[error("could not publish on {topic}: {reason}")]
    Publish {
        /// Topic name.
        topic: String,
        /// The DDS layer's error.
        reason: String,
    },
}
