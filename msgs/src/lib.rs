//! ROS 2 message and service types of ftc, as plain serde structs.
//!
//! Each struct is laid out for CDR, the wire format of ROS 2 over DDS: CDR is
//! positional, so **fields are declared in the order of the `.msg` file**, and
//! each ROS type maps to one Rust type:
//!
//! | ROS | Rust |
//! |---|---|
//! | `bool` | `bool` |
//! | `byte`, `char`, `uint8` | `u8` |
//! | `int8` … `int64`, `uint16` … `uint64` | `i8` … `i64`, `u16` … `u64` |
//! | `float32`, `float64` | `f32`, `f64` |
//! | `string` | `String` |
//! | `T[]`, `T[<=N]` | `Vec<T>` |
//! | `T[N]` | `[T; N]` |
//! | `pkg/Type` | the struct |
//!
//! A message with no fields (e.g. the request of `std_srvs/Trigger`) has one
//! dummy `u8` on the wire, as rosidl generates it.
//!
//! Every message implements [`RosMessage`] (its ROS package and name) and
//! every service a marker type implementing [`RosService`]. With the `ros2`
//! feature, each also implements `ros2_client::Message`, so ros2-client can
//! publish, subscribe and serve them.
//!
//! The standard types are those ftc uses from `builtin_interfaces`,
//! `std_msgs`, `sensor_msgs`, `diagnostic_msgs`, `rosgraph_msgs` and
//! `std_srvs`, and `type_description_interfaces` for every node's
//! `~/get_type_description`. The project's own types are in [`ftc_interfaces`]; their ROS
//! definitions are the `.msg` / `.srv` files of the ROS package in
//! `msgs/ftc_interfaces/`, and a test checks that both agree field by field.
#![warn(missing_docs)]

pub mod builtin_interfaces;
pub mod definition;
pub mod diagnostic_msgs;
pub mod ftc_interfaces;
pub mod geometry_msgs;
pub mod rosgraph_msgs;
pub mod schema;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod std_srvs;
pub mod tf2_msgs;
pub mod type_description;
pub mod type_description_interfaces;
pub mod type_hash;

/// The name of a ROS interface type: its package and its name, e.g.
/// `sensor_msgs` / `JointState`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TypeName {
    /// ROS package, e.g. `"sensor_msgs"`.
    pub package: &'static str,
    /// Type name inside the package, e.g. `"JointState"`.
    pub name: &'static str,
}

impl TypeName {
    /// A type name from its package and name.
    pub const fn new(package: &'static str, name: &'static str) -> Self {
        Self { package, name }
    }
}

impl std::fmt::Display for TypeName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.package, self.name)
    }
}

/// A ROS message type (also the request and response halves of a service).
pub trait RosMessage: serde::Serialize + serde::de::DeserializeOwned + Clone + Default {
    /// Package and name, e.g. `sensor_msgs` / `JointState`.
    const TYPE_NAME: TypeName;

    /// The full ROS name as `ros2 topic list -t` shows it, e.g.
    /// `sensor_msgs/msg/JointState`.
    fn ros_name() -> String {
        format!("{}/msg/{}", Self::TYPE_NAME.package, Self::TYPE_NAME.name)
    }

    /// Its REP-2011 type hash (`RIHS01_…`, [`type_hash`]).
    fn type_hash() -> Option<&'static str> {
        type_hash::message_type_hash(Self::TYPE_NAME)
    }
}

/// A ROS service type: a marker tying request and response together.
pub trait RosService {
    /// The request message.
    type Request: RosMessage;
    /// The response message.
    type Response: RosMessage;
    /// Package and name, e.g. `std_srvs` / `Trigger`.
    const TYPE_NAME: TypeName;

    /// The full ROS name as `ros2 service list -t` shows it, e.g.
    /// `std_srvs/srv/Trigger`.
    fn ros_name() -> String {
        format!("{}/srv/{}", Self::TYPE_NAME.package, Self::TYPE_NAME.name)
    }

    /// Its REP-2011 type hash (`RIHS01_…`, [`type_hash`]).
    fn type_hash() -> Option<&'static str> {
        type_hash::service_type_hash(Self::TYPE_NAME)
    }
}

/// Implements [`RosMessage`] (and, with the `ros2` feature,
/// `ros2_client::Message`) for a struct.
macro_rules! ros_message {
    ($ty:ty, $package:literal, $name:literal) => {
        impl $crate::RosMessage for $ty {
            const TYPE_NAME: $crate::TypeName = $crate::TypeName::new($package, $name);
        }
        #[cfg(feature = "ros2")]
        impl ros2_client::Message for $ty {}
    };
}

/// Declares the marker type of a service and implements [`RosService`] for it;
/// the request and response get [`RosMessage`] with the names rosidl gives
/// them (`Type_Request`, `Type_Response`).
macro_rules! ros_service {
    ($(#[$meta:meta])* $marker:ident, $req:ty, $resp:ty, $package:literal, $name:literal) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct $marker;
        impl $crate::RosService for $marker {
            type Request = $req;
            type Response = $resp;
            const TYPE_NAME: $crate::TypeName = $crate::TypeName::new($package, $name);
        }
        impl $crate::RosMessage for $req {
            const TYPE_NAME: $crate::TypeName =
                $crate::TypeName::new($package, concat!($name, "_Request"));
        }
        impl $crate::RosMessage for $resp {
            const TYPE_NAME: $crate::TypeName =
                $crate::TypeName::new($package, concat!($name, "_Response"));
        }
        #[cfg(feature = "ros2")]
        impl ros2_client::Message for $req {}
        #[cfg(feature = "ros2")]
        impl ros2_client::Message for $resp {}
    };
}

pub(crate) use ros_message;
pub(crate) use ros_service;

pub use builtin_interfaces::{Duration, Time};
