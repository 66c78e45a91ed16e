//! `type_description_interfaces`: REP-2016 type descriptions, and the
//! `GetTypeDescription` service every ROS 2 Jazzy node offers at
//! `~/get_type_description`.
//!
//! The same structs read the `type_description_msg` of rosidl's
//! `share/<package>/<kind>/<Type>.json` files (serde names are the ROS field
//! names), so [`crate::type_description`] builds its answers from them.

use serde::{Deserialize, Serialize};

use crate::{ros_message, ros_service};

/// `type_description_interfaces/FieldType`: the type of one field.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FieldType {
    /// One of the `FIELD_TYPE_*` ids (e.g. 1 nested, 17 string, 11 double;
    /// +48 an array, +96 a bounded sequence, +144 a sequence).
    pub type_id: u8,
    /// Length of an array, bound of a bounded sequence, else 0.
    pub capacity: u64,
    /// Bound of a bounded string, else 0.
    pub string_capacity: u64,
    /// `package/msg/Type` of a nested type, else empty.
    pub nested_type_name: String,
}
ros_message!(FieldType, "type_description_interfaces", "FieldType");

/// `type_description_interfaces/Field`: one field of a type.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Field {
    /// The field's name.
    pub name: String,
    /// Its type (`type` in ROS, a Rust keyword).
    #[serde(rename = "type")]
    pub field_type: FieldType,
    /// Its default value as written in the interface file, or empty.
    pub default_value: String,
}
ros_message!(Field, "type_description_interfaces", "Field");

/// `type_description_interfaces/IndividualTypeDescription`: one type's name
/// and fields, nested types by name only.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IndividualTypeDescription {
    /// `package/msg/Type` (at most 255 bytes).
    pub type_name: String,
    /// Its fields in order.
    pub fields: Vec<Field>,
}
ros_message!(
    IndividualTypeDescription,
    "type_description_interfaces",
    "IndividualTypeDescription"
);

/// `type_description_interfaces/TypeDescription`: a type and every type it
/// uses, recursively, sorted by name.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TypeDescription {
    /// The type itself.
    pub type_description: IndividualTypeDescription,
    /// Every type it refers to, directly or not.
    pub referenced_type_descriptions: Vec<IndividualTypeDescription>,
}
ros_message!(
    TypeDescription,
    "type_description_interfaces",
    "TypeDescription"
);

/// `type_description_interfaces/TypeSource`: the source text of one type.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TypeSource {
    /// `package/msg/Type`.
    pub type_name: String,
    /// `msg`, `srv`, `idl`, or `implicit` (a service's request, response and
    /// event, which have no file of their own; then the contents are empty).
    pub encoding: String,
    /// The file as written, comments included.
    pub raw_file_contents: String,
}
ros_message!(TypeSource, "type_description_interfaces", "TypeSource");

/// `type_description_interfaces/KeyValue`: extra information.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Name of the entry.
    pub key: String,
    /// Its value.
    pub value: String,
}
ros_message!(KeyValue, "type_description_interfaces", "KeyValue");

/// Request of `type_description_interfaces/GetTypeDescription`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetTypeDescriptionRequest {
    /// `package/msg/Type` (informative: the type is found by its hash, as rcl does).
    pub type_name: String,
    /// Its REP-2011 hash, `RIHS01_` and 64 lowercase hex digits.
    pub type_hash: String,
    /// Whether to send the source files too (default true, as in ROS).
    pub include_type_sources: bool,
}
impl Default for GetTypeDescriptionRequest {
    fn default() -> Self {
        Self {
            type_name: String::new(),
            type_hash: String::new(),
            include_type_sources: true,
        }
    }
}

/// Response of `type_description_interfaces/GetTypeDescription`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetTypeDescriptionResponse {
    /// Whether the type is known; if not, only `failure_reason` holds.
    pub successful: bool,
    /// Why not (rcl's words: `Failed to parse type hash`, `Type not currently
    /// in use by this node`).
    pub failure_reason: String,
    /// The type and what it uses.
    pub type_description: TypeDescription,
    /// The sources of the type and of every referenced type, if asked for.
    pub type_sources: Vec<TypeSource>,
    /// Extra information (none).
    pub extra_information: Vec<KeyValue>,
}

ros_service!(
    /// `type_description_interfaces/GetTypeDescription`: the description of
    /// a type a node uses, by its hash.
    GetTypeDescription,
    GetTypeDescriptionRequest,
    GetTypeDescriptionResponse,
    "type_description_interfaces",
    "GetTypeDescription"
);
