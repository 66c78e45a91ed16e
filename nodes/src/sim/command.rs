//! The joint command `/panda_sim` takes, decoded without allocating.
//!
//! On the wire it is a `std_msgs/Float64MultiArray`, as ros2_control's
//! forward command controllers take it. [`JointCommand`] reads the same
//! bytes into a fixed array of [`NUM_JOINTS`] values and only counts values
//! beyond that, so a command of any length decodes without a heap
//! allocation (and an oversized one cannot make the node allocate either);
//! [`JointCommand::targets`] then checks length and finiteness.

use std::fmt;

use ftc_core::physics::NUM_JOINTS;
use ftc_msgs::{std_msgs::MultiArrayLayout, RosMessage, TypeName};
use serde::{
    de::{SeqAccess, Visitor},
    ser::SerializeSeq,
    Deserialize, Deserializer, Serialize, Serializer,
};

/// `std_msgs/Float64MultiArray` holding up to [`NUM_JOINTS`] values inline.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointCommand {
    /// Layout of `data`; ignored, as ros2_control's forward command
    /// controllers ignore it (empty in practice, so it does not allocate).
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: InlineValues,
}

impl RosMessage for JointCommand {
    const TYPE_NAME: TypeName = TypeName::new("std_msgs", "Float64MultiArray");
}

impl ros2_client::Message for JointCommand {}

impl JointCommand {
    /// A command holding `values` (the first [`NUM_JOINTS`] kept, the rest counted).
    pub fn from_slice(values: &[f64]) -> Self {
        let mut data = InlineValues::default();
        for &v in values {
            data.push(v);
        }
        Self {
            layout: MultiArrayLayout::default(),
            data,
        }
    }

    /// The nine joint targets, if the command has exactly nine finite values.
    pub fn targets(&self) -> Result<[f64; NUM_JOINTS], CommandError> {
        let got = self.data.len();
        if got != NUM_JOINTS {
            return Err(CommandError::Length { got });
        }
        let targets = self.data.values;
        if let Some((index, &value)) = targets.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(CommandError::NonFinite { index, value });
        }
        Ok(targets)
    }
}

/// Why a command was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// Not one value per joint.
    #[error("expected {NUM_JOINTS} values (one per joint, in /joint_states order), got {got}")]
    Length {
        /// Values received.
        got: usize,
    },
    /// A NaN or infinite value.
    #[error("value {index} is not finite ({value})")]
    NonFinite {
        /// Index of the first bad value.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// Up to [`NUM_JOINTS`] values stored inline; longer sequences are counted,
/// not stored. Serialized as a CDR sequence of `float64` like `Vec<f64>`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InlineValues {
    values: [f64; NUM_JOINTS],
    len: usize,
}

impl InlineValues {
    /// Number of values in the message (also beyond those stored).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the message held no value.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The values stored (at most [`NUM_JOINTS`]).
    pub fn stored(&self) -> &[f64] {
        &self.values[..self.len.min(NUM_JOINTS)]
    }

    fn push(&mut self, v: f64) {
        if let Some(slot) = self.values.get_mut(self.len) {
            *slot = v;
        }
        self.len = self.len.saturating_add(1);
    }
}

impl Serialize for InlineValues {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let stored = self.stored();
        let mut seq = serializer.serialize_seq(Some(stored.len()))?;
        for v in stored {
            seq.serialize_element(v)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for InlineValues {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = InlineValues;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a sequence of float64")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<InlineValues, A::Error> {
                let mut out = InlineValues::default();
                while let Some(v) = seq.next_element::<f64>()? {
                    out.push(v);
                }
                Ok(out)
            }
        }
        deserializer.deserialize_seq(V)
    }
}

/// The seeded mutator of the fuzz replay tests (std only).
#[cfg(test)]
#[path = "../../../fuzz/mutate.rs"]
mod fuzz_mutate;

#[cfg(test)]
mod tests {
    use super::*;
    use ftc_msgs::std_msgs::Float64MultiArray;

    /// CDR round trip through the same (de)serializer RustDDS uses.
    fn via_cdr<T: Serialize, U: for<'de> Deserialize<'de>>(msg: &T) -> U {
        let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(msg).unwrap();
        let (value, _) = cdr_encoding::from_bytes::<U, byteorder::LittleEndian>(&bytes).unwrap();
        value
    }

    #[test]
    fn a_standard_float64_multi_array_decodes_into_the_inline_command() {
        let values: Vec<f64> = (0..9).map(|i| i as f64 * 0.1).collect();
        let cmd: JointCommand = via_cdr(&Float64MultiArray::from_slice(&values));
        assert_eq!(cmd.targets().unwrap().to_vec(), values);
        let back: Float64MultiArray = via_cdr(&cmd);
        assert_eq!(back.data, values);
    }

    #[test]
    fn wrong_lengths_are_counted_and_refused_without_storing_the_excess() {
        for n in [0, 3, 8, 10, 1000] {
            let cmd: JointCommand = via_cdr(&Float64MultiArray::from_slice(&vec![0.5; n]));
            assert_eq!(cmd.data.len(), n);
            assert_eq!(cmd.targets(), Err(CommandError::Length { got: n }));
            let msg = cmd.targets().unwrap_err().to_string();
            assert!(msg.contains(&format!("got {n}")), "{msg}");
        }
    }

    /// The committed fuzz seeds (`fuzz/seeds/joint_command/`, written by
    /// hand as `std_msgs/Float64MultiArray` CDR) decode as they say, and
    /// 3,000 seeded mutations of them decode or fail without a panic; what
    /// decodes is refused exactly when it is not nine finite values. The
    /// stable-Rust counterpart of `cargo fuzz run joint_command`.
    #[test]
    fn fuzz_seeds_and_their_mutants_decode_or_fail_cleanly() {
        use super::fuzz_mutate as mutate;
        use byteorder::{BigEndian, LittleEndian};

        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/seeds/joint_command");
        let seed = |name: &str| std::fs::read(dir.join(name)).unwrap();
        let decode =
            |b: &[u8]| cdr_encoding::from_bytes::<JointCommand, LittleEndian>(b).map(|(c, _)| c);
        assert_eq!(
            decode(&seed("nine_targets.cdr"))
                .unwrap()
                .targets()
                .unwrap()[3],
            -2.356
        );
        assert_eq!(
            decode(&seed("empty.cdr")).unwrap().targets(),
            Err(CommandError::Length { got: 0 })
        );
        assert_eq!(
            decode(&seed("ten_values_with_layout.cdr"))
                .unwrap()
                .targets(),
            Err(CommandError::Length { got: 10 })
        );
        let huge = decode(&seed("huge_values.cdr")).unwrap();
        assert!(
            huge.targets().is_ok(),
            "huge but finite targets decode (the drivers clamp them)"
        );

        let failures = std::env::temp_dir().join(format!(
            "ftc-replay-failures-command-{}",
            std::process::id()
        ));
        let (mut accepted, mut refused, mut undecodable) = (0, 0, 0);
        mutate::replay(&dir, 3000, 0xc0de, &failures, |data| {
            let decoded = [
                cdr_encoding::from_bytes::<JointCommand, LittleEndian>(data).map(|(c, _)| c),
                cdr_encoding::from_bytes::<JointCommand, BigEndian>(data).map(|(c, _)| c),
            ];
            for cmd in decoded {
                match cmd {
                    Ok(cmd) => {
                        let well_formed = cmd.data.len() == NUM_JOINTS
                            && cmd.data.stored().iter().all(|v| v.is_finite());
                        match cmd.targets() {
                            Ok(t) => {
                                assert!(well_formed && t.iter().all(|v| v.is_finite()));
                                accepted += 1;
                            }
                            Err(e) => {
                                assert!(!well_formed && !e.to_string().is_empty());
                                refused += 1;
                            }
                        }
                    }
                    Err(e) => {
                        assert!(!e.to_string().is_empty());
                        undecodable += 1;
                    }
                }
            }
        });
        assert!(
            accepted > 50 && refused > 50 && undecodable > 50,
            "{accepted} accepted, {refused} refused, {undecodable} undecodable"
        );
    }

    #[test]
    fn non_finite_values_are_refused_with_their_index() {
        let mut values = [0.0; 9];
        values[4] = f64::NAN;
        let err = JointCommand::from_slice(&values).targets().unwrap_err();
        assert!(matches!(err, CommandError::NonFinite { index: 4, .. }));
        assert!(err.to_string().contains("NaN"), "{err}");
        values[4] = 0.0;
        values[8] = f64::NEG_INFINITY;
        let err = JointCommand::from_slice(&values).targets().unwrap_err();
        assert!(err.to_string().contains("value 8") && err.to_string().contains("inf"));
    }
}
