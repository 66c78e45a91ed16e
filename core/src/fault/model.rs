//! What goes wrong with a faulty joint.

use serde::de::{self, Deserializer};
use serde::{Deserialize, Serialize, Serializer};

use super::tagged::{self, Params, Tagged};

/// How a faulty joint misbehaves while its fault is active.
///
/// In YAML: `locked`, `limp`, `{ stuck_at: 0.0 }`, `{ weak: 0.3 }` (the tag
/// forms `!stuck_at 0.0` are read too); unknown names are refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultModel {
    /// Frozen by its brake at the angle it had when the fault began; commands ignored.
    Locked,
    /// Driven to a fixed position (rad or m) whatever the command: the
    /// authors' fault, `stuck_at: 0.0`.
    StuckAt(f64),
    /// No torque at all (an unpowered joint: it sags under gravity).
    Limp,
    /// Effort limit scaled by this factor in [0, 1].
    Weak(f64),
}

impl FaultModel {
    /// The YAML names of the models.
    pub const NAMES: &'static [&'static str] = &["locked", "stuck_at", "limp", "weak"];
}

impl Tagged for FaultModel {
    const WHAT: &'static str = "a fault model";
    const NAMES: &'static [&'static str] = FaultModel::NAMES;

    fn from_parts<'de, P: Params<'de>>(name: &str, params: P) -> Result<Self, P::Error> {
        Ok(match name {
            "locked" => params.none().map(|()| FaultModel::Locked)?,
            "limp" => params.none().map(|()| FaultModel::Limp)?,
            "stuck_at" => FaultModel::StuckAt(params.read()?),
            "weak" => FaultModel::Weak(params.read()?),
            other => return Err(de::Error::unknown_variant(other, FaultModel::NAMES)),
        })
    }
}

impl<'de> Deserialize<'de> for FaultModel {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        tagged::deserialize(deserializer)
    }
}

impl Serialize for FaultModel {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            FaultModel::Locked => tagged::serialize::<_, ()>(s, "locked", None),
            FaultModel::Limp => tagged::serialize::<_, ()>(s, "limp", None),
            FaultModel::StuckAt(v) => tagged::serialize(s, "stuck_at", Some(v)),
            FaultModel::Weak(k) => tagged::serialize(s, "weak", Some(k)),
        }
    }
}

/// A fault that is active now, as a driver reports it for `/diagnostics`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveFault {
    /// The fault model.
    pub model: FaultModel,
    /// For `Locked` and `StuckAt`: the position held (rad or m); else NaN.
    pub held_position: f64,
    /// Simulated time the fault became active, in s.
    pub since: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(yaml: &str) -> Result<FaultModel, serde_yaml::Error> {
        serde_yaml::from_str(yaml)
    }

    #[test]
    fn yaml_forms_parse_and_round_trip() {
        assert_eq!(parse("locked").unwrap(), FaultModel::Locked);
        assert_eq!(parse("limp").unwrap(), FaultModel::Limp);
        assert_eq!(parse("{ limp: ~ }").unwrap(), FaultModel::Limp);
        assert_eq!(
            parse("{ stuck_at: 0.0 }").unwrap(),
            FaultModel::StuckAt(0.0)
        );
        assert_eq!(parse("weak: 0.3").unwrap(), FaultModel::Weak(0.3));
        assert_eq!(parse("!stuck_at -1.5").unwrap(), FaultModel::StuckAt(-1.5));
        for m in [
            FaultModel::Locked,
            FaultModel::Limp,
            FaultModel::StuckAt(0.25),
            FaultModel::Weak(0.5),
        ] {
            let text = serde_yaml::to_string(&m).unwrap();
            assert!(!text.contains('!'), "{text}");
            assert_eq!(parse(&text).unwrap(), m);
        }
    }

    #[test]
    fn yaml_refuses_unknown_models_and_missing_parameters() {
        let e = parse("{ frozen: 1.0 }").unwrap_err().to_string();
        assert!(e.contains("frozen") && e.contains("stuck_at"), "{e}");
        let e = parse("weak").unwrap_err().to_string();
        assert!(e.contains("needs parameters"), "{e}");
        let e = parse("{ weak: 0.3, limp: ~ }").unwrap_err().to_string();
        assert!(e.contains("exactly one key"), "{e}");
        assert!(parse("{ locked: 1.0 }").is_err());
    }
}
