//! REP-2016 type descriptions of the interface types ftc speaks, as a
//! `~/get_type_description` service answers them.
//!
//! The data is rosidl's, compiled in: `msgs/definitions/type_descriptions.json`,
//! written by `scripts/type_hashes.py` from the `type_description_msg` of each
//! type's `share/<package>/<kind>/<Type>.json` and its interface file (checked
//! against the installed packages by `tests/test_type_hashes.py`). It covers
//! every type this crate declares and the client library's own endpoints
//! (`rcl_interfaces`: `/rosout`, `/parameter_events`, the parameter services).
//!
//! [`describe`] assembles a [`TypeDescription`] and its [`TypeSource`]s the
//! way rcl does: the type, then the types it refers to, sorted by name.

use std::{collections::BTreeMap, sync::OnceLock};

use serde::Deserialize;

use crate::type_description_interfaces::{
    Field, IndividualTypeDescription, TypeDescription, TypeSource,
};

const CATALOGUE_JSON: &str = include_str!("../definitions/type_descriptions.json");

#[derive(Deserialize)]
struct Catalogue {
    hashes: BTreeMap<String, HashEntry>,
    types: BTreeMap<String, TypeEntry>,
}

#[derive(Deserialize)]
struct HashEntry {
    type_name: String,
    referenced: Vec<String>,
}

#[derive(Deserialize)]
struct TypeEntry {
    fields: Vec<Field>,
    encoding: String,
    raw_file_contents: String,
}

fn catalogue() -> &'static Catalogue {
    static CATALOGUE: OnceLock<Catalogue> = OnceLock::new();
    CATALOGUE.get_or_init(|| {
        // The file is generated and checked in CI; a parse failure is a build defect.
        serde_json::from_str(CATALOGUE_JSON).expect("msgs/definitions/type_descriptions.json")
    })
}

/// A type's description and, if asked, its sources.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Described {
    /// The type and every type it uses.
    pub description: TypeDescription,
    /// The type's source, then each referenced type's (empty unless asked for).
    pub sources: Vec<TypeSource>,
}

/// Whether `hash` is a well-formed REP-2011 hash: `RIHS01_` and 64 lowercase
/// hex digits (what rcl's `rosidl_parse_type_hash_string` accepts).
pub fn is_type_hash(hash: &str) -> bool {
    hash.len() == 71
        && hash.starts_with("RIHS01_")
        && hash[7..]
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// The `package/kind/Type` name of the type with `hash`, if it is in the
/// catalogue.
pub fn type_name_of(hash: &str) -> Option<&'static str> {
    catalogue().hashes.get(hash).map(|h| h.type_name.as_str())
}

/// The description of the type with `hash` (and its sources if
/// `with_sources`), if it is in the catalogue.
pub fn describe(hash: &str, with_sources: bool) -> Option<Described> {
    let catalogue = catalogue();
    let entry = catalogue.hashes.get(hash)?;
    let individual = |name: &str| {
        let t = catalogue.types.get(name)?;
        Some(IndividualTypeDescription {
            type_name: name.to_owned(),
            fields: t.fields.clone(),
        })
    };
    let description = TypeDescription {
        type_description: individual(&entry.type_name)?,
        referenced_type_descriptions: entry
            .referenced
            .iter()
            .map(|n| individual(n))
            .collect::<Option<_>>()?,
    };
    let sources = if with_sources {
        std::iter::once(&entry.type_name)
            .chain(&entry.referenced)
            .map(|name| {
                let t = catalogue.types.get(name)?;
                Some(TypeSource {
                    type_name: name.clone(),
                    encoding: t.encoding.clone(),
                    raw_file_contents: t.raw_file_contents.clone(),
                })
            })
            .collect::<Option<_>>()?
    } else {
        Vec::new()
    };
    Some(Described {
        description,
        sources,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        sensor_msgs::JointState, std_srvs::Trigger, type_description_interfaces::FieldType,
        RosMessage, RosService,
    };

    #[test]
    fn every_declared_hash_is_described_with_all_its_references() {
        for (hash, entry) in &catalogue().hashes {
            assert!(is_type_hash(hash), "{hash}");
            let d = describe(hash, true).unwrap_or_else(|| panic!("{}", entry.type_name));
            assert_eq!(d.description.type_description.type_name, entry.type_name);
            assert_eq!(d.sources.len(), 1 + entry.referenced.len());
        }
    }

    #[test]
    fn joint_state_is_described_as_rosidl_gives_it() {
        let d = describe(JointState::type_hash().unwrap(), true).unwrap();
        let own = &d.description.type_description;
        assert_eq!(own.type_name, "sensor_msgs/msg/JointState");
        let names: Vec<_> = own.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["header", "name", "position", "velocity", "effort"]);
        assert_eq!(
            own.fields[0].field_type,
            FieldType {
                type_id: 1,
                nested_type_name: "std_msgs/msg/Header".into(),
                ..FieldType::default()
            }
        );
        // float64[]: a double (11) sequence (+144).
        assert_eq!(own.fields[2].field_type.type_id, 11 + 144);
        let refs: Vec<_> = d
            .description
            .referenced_type_descriptions
            .iter()
            .map(|r| r.type_name.as_str())
            .collect();
        assert_eq!(refs, ["builtin_interfaces/msg/Time", "std_msgs/msg/Header"]);
        assert_eq!(d.sources[0].encoding, "msg");
        assert!(d.sources[0]
            .raw_file_contents
            .contains("float64[] position"));
    }

    #[test]
    fn a_services_halves_are_implicit_sources() {
        let d = describe(Trigger::type_hash().unwrap(), true).unwrap();
        assert_eq!(d.sources[0].type_name, "std_srvs/srv/Trigger");
        assert_eq!(d.sources[0].encoding, "srv");
        let implicit: Vec<_> = d
            .sources
            .iter()
            .filter(|s| s.encoding == "implicit")
            .map(|s| (s.type_name.as_str(), s.raw_file_contents.as_str()))
            .collect();
        assert_eq!(
            implicit,
            [
                ("std_srvs/srv/Trigger_Event", ""),
                ("std_srvs/srv/Trigger_Request", ""),
                ("std_srvs/srv/Trigger_Response", ""),
            ]
        );
        assert!(describe(Trigger::type_hash().unwrap(), false)
            .unwrap()
            .sources
            .is_empty());
    }

    #[test]
    fn malformed_and_unknown_hashes() {
        assert!(!is_type_hash("junk"));
        assert!(!is_type_hash(&format!("RIHS01_{}", "A".repeat(64))));
        let unknown = format!("RIHS01_{}", "0".repeat(64));
        assert!(is_type_hash(&unknown));
        assert!(describe(&unknown, true).is_none());
        assert_eq!(
            type_name_of(Trigger::type_hash().unwrap()),
            Some("std_srvs/srv/Trigger")
        );
    }
}
