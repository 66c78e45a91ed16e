//! Wire mirrors of the messages a controller node reads: the fields the
//! controller needs, decoded from CDR without allocating (names checked,
//! not stored; strings skipped; the episode status's faults reduced to one
//! flag per arm joint).

use std::{fmt, marker::PhantomData};

use ftc_core::physics::NUM_JOINTS;
use serde::{
    de::{DeserializeSeed, SeqAccess, Visitor},
    Deserialize, Deserializer,
};

use crate::{msgs::builtin_interfaces::Time, sim::InlineValues};

/// The arm's joints, in `/joint_states` and command order.
pub const JOINTS: [&str; NUM_JOINTS] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
    "panda_finger_joint1",
    "panda_finger_joint2",
];
/// The drawer's joint on `/panda_sim/drawer_state`.
pub const DRAWER_JOINT: [&str; 1] = ["drawer_top_joint"];

/// A list of expected joint names.
pub trait JointSet: 'static {
    /// The names, in message order.
    const NAMES: &'static [&'static str];
}

/// The 9 Panda joints.
pub struct Arm;
impl JointSet for Arm {
    const NAMES: &'static [&'static str] = &JOINTS;
}

/// The drawer's joint.
pub struct Drawer;
impl JointSet for Drawer {
    const NAMES: &'static [&'static str] = &DRAWER_JOINT;
}

/// A string field, checked for being a string and dropped.
struct Skip;

impl<'de> Deserialize<'de> for Skip {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Skip;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a string")
            }
            fn visit_str<E>(self, _: &str) -> Result<Skip, E> {
                Ok(Skip)
            }
        }
        d.deserialize_str(V)
    }
}

/// `std_msgs/Header` with the frame id skipped.
#[derive(Deserialize)]
pub struct HeaderIn {
    /// The message's stamp.
    pub stamp: Time,
    #[allow(dead_code)] // read to advance over it
    frame_id: Skip,
}

/// `name` of a `JointState`: whether it is exactly `S::NAMES`, in order.
struct NamesIn<S> {
    matches: bool,
    _set: PhantomData<S>,
}

impl<'de, S: JointSet> Deserialize<'de> for NamesIn<S> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Expect(Option<&'static str>);
        impl<'de> DeserializeSeed<'de> for Expect {
            type Value = bool;
            fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<bool, D::Error> {
                d.deserialize_str(self)
            }
        }
        impl Visitor<'_> for Expect {
            type Value = bool;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a joint name")
            }
            fn visit_str<E>(self, s: &str) -> Result<bool, E> {
                Ok(self.0 == Some(s))
            }
        }
        struct V<S>(PhantomData<S>);
        impl<'de, S: JointSet> Visitor<'de> for V<S> {
            type Value = NamesIn<S>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a sequence of joint names")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<NamesIn<S>, A::Error> {
                let mut i = 0;
                let mut matches = true;
                while let Some(ok) = seq.next_element_seed(Expect(S::NAMES.get(i).copied()))? {
                    matches &= ok;
                    i += 1;
                }
                Ok(NamesIn {
                    matches: matches && i == S::NAMES.len(),
                    _set: PhantomData,
                })
            }
        }
        d.deserialize_seq(V(PhantomData))
    }
}

/// `sensor_msgs/JointState` of a known joint set.
#[derive(Deserialize)]
#[serde(bound = "")]
pub struct JointStateIn<S: JointSet> {
    /// Its header (the stamp).
    pub header: HeaderIn,
    name: NamesIn<S>,
    position: InlineValues,
    velocity: InlineValues,
    #[allow(dead_code)] // read to advance over it
    effort: InlineValues,
}

/// Why a joint state is refused where it enters.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum StateError {
    /// The names differ from the expected ones, or their order does.
    #[error("joint names are not {expected:?} in this order")]
    Names {
        /// The names expected.
        expected: &'static [&'static str],
    },
    /// A field has the wrong number of values.
    #[error("{field} has {got} values for {want} joints")]
    Length {
        /// `position` or `velocity`.
        field: &'static str,
        /// Values in the message.
        got: usize,
        /// Joints expected.
        want: usize,
    },
    /// A value is NaN or infinite.
    #[error("{field}[{index}] is not finite ({value})")]
    NonFinite {
        /// `position` or `velocity`.
        field: &'static str,
        /// Index of the first non-finite value.
        index: usize,
        /// The value.
        value: f64,
    },
}

impl<S: JointSet> JointStateIn<S> {
    /// Positions and velocities, checked: names, lengths, finiteness.
    pub fn checked<const N: usize>(&self) -> Result<([f64; N], [f64; N]), StateError> {
        debug_assert_eq!(N, S::NAMES.len());
        if !self.name.matches {
            return Err(StateError::Names { expected: S::NAMES });
        }
        let take = |field: &'static str, v: &InlineValues| -> Result<[f64; N], StateError> {
            if v.len() != N {
                return Err(StateError::Length {
                    field,
                    got: v.len(),
                    want: N,
                });
            }
            let mut out = [0.0; N];
            out.copy_from_slice(v.stored());
            if let Some((index, &value)) = out.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(StateError::NonFinite {
                    field,
                    index,
                    value,
                });
            }
            Ok(out)
        };
        Ok((
            take("position", &self.position)?,
            take("velocity", &self.velocity)?,
        ))
    }
}

/// A joint name: its index among the 7 arm joints, if it is one.
struct ArmJointIndex(Option<usize>);

impl<'de> Deserialize<'de> for ArmJointIndex {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = ArmJointIndex;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a joint name")
            }
            fn visit_str<E>(self, s: &str) -> Result<ArmJointIndex, E> {
                Ok(ArmJointIndex(JOINTS[..7].iter().position(|j| *j == s)))
            }
        }
        d.deserialize_str(V)
    }
}

/// `ftc_interfaces/FaultStatus`: which joint, and whether the fault acts now.
#[derive(Deserialize)]
#[allow(dead_code)] // read to advance over them
struct FaultIn {
    joint: ArmJointIndex,
    model: Skip,
    value: f64,
    schedule: Skip,
    start_step: u32,
    end_step: u32,
    active: bool,
}

/// The `faults` of an episode status, as one flag per arm joint: whether a
/// fault acts on it at this step (the drivers' health, as the in-process
/// oracle sees it).
struct FaultsIn([bool; 7]);

impl<'de> Deserialize<'de> for FaultsIn {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = FaultsIn;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a sequence of FaultStatus")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<FaultsIn, A::Error> {
                let mut active = [false; 7];
                while let Some(f) = seq.next_element::<FaultIn>()? {
                    if let Some(i) = f.joint.0 {
                        active[i] |= f.active;
                    }
                }
                Ok(FaultsIn(active))
            }
        }
        d.deserialize_seq(V)
    }
}

/// `ftc_interfaces/EpisodeStatus`: the episode's counter, step and time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StatusSample {
    /// The stamp shared by the step's joint state and drawer state.
    pub stamp: Time,
    /// Episode counter of the simulator.
    pub episode: u32,
    /// Control step in the episode.
    pub step: u32,
    /// Simulated time since the episode start, s.
    pub time_s: f64,
    /// Arm joints with an active fault (for the oracle only).
    pub faults_active: [bool; 7],
}

/// Wire layout of `ftc_interfaces/EpisodeStatus` (fields in `.msg` order).
#[derive(Deserialize)]
#[allow(dead_code)] // read to advance over them
pub struct StatusIn {
    header: HeaderIn,
    episode: u32,
    step: u32,
    time_s: f64,
    drawer_opening_m: f64,
    drawer_velocity_mps: f64,
    success: bool,
    completion_time_s: f64,
    scenario: Skip,
    seed: u64,
    stepping_mode: Skip,
    held_by_watchdog: bool,
    faults: FaultsIn,
}

impl StatusIn {
    /// The sample the control loop keeps.
    pub fn sample(&self) -> StatusSample {
        StatusSample {
            stamp: self.header.stamp,
            episode: self.episode,
            step: self.step,
            time_s: self.time_s,
            faults_active: self.faults.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::msgs::{
        ftc_interfaces::{EpisodeStatus, FaultStatus},
        sensor_msgs::JointState,
    };

    use super::*;

    /// CDR round trip through the codec RustDDS uses.
    fn via_cdr<T: serde::Serialize, U: for<'de> Deserialize<'de>>(msg: &T) -> U {
        let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(msg).unwrap();
        let (value, _) = cdr_encoding::from_bytes::<U, byteorder::LittleEndian>(&bytes).unwrap();
        value
    }

    fn arm_state() -> JointState {
        let mut js = JointState::with_names(&JOINTS);
        js.header.stamp = Time {
            sec: 3,
            nanosec: 500,
        };
        js.header.frame_id = "world".into();
        for i in 0..NUM_JOINTS {
            js.position[i] = 0.1 * i as f64;
            js.velocity[i] = -0.01 * i as f64;
            js.effort[i] = 1.0;
        }
        js
    }

    #[test]
    fn a_standard_joint_state_decodes_into_the_fixed_mirror() {
        let js = arm_state();
        let m: JointStateIn<Arm> = via_cdr(&js);
        assert_eq!(m.header.stamp, js.header.stamp);
        let (q, v) = m.checked::<NUM_JOINTS>().unwrap();
        assert_eq!(q.to_vec(), js.position);
        assert_eq!(v.to_vec(), js.velocity);

        let mut drawer = JointState::with_names(&DRAWER_JOINT);
        drawer.position[0] = 0.2;
        drawer.effort.clear();
        let d: JointStateIn<Drawer> = via_cdr(&drawer);
        assert_eq!(d.checked::<1>().unwrap().0, [0.2]);
    }

    #[test]
    fn joint_states_with_other_names_lengths_or_nan_are_refused() {
        let mut js = arm_state();
        js.name.swap(0, 1);
        let m: JointStateIn<Arm> = via_cdr(&js);
        assert!(matches!(
            m.checked::<NUM_JOINTS>(),
            Err(StateError::Names { .. })
        ));

        let mut js = arm_state();
        js.name.pop();
        js.position.pop();
        let m: JointStateIn<Arm> = via_cdr(&js);
        assert!(m.checked::<NUM_JOINTS>().is_err());

        let mut js = arm_state();
        js.velocity.clear();
        let m: JointStateIn<Arm> = via_cdr(&js);
        let err = m.checked::<NUM_JOINTS>().unwrap_err();
        assert_eq!(
            err,
            StateError::Length {
                field: "velocity",
                got: 0,
                want: 9
            }
        );

        let mut js = arm_state();
        js.position[4] = f64::NAN;
        let m: JointStateIn<Arm> = via_cdr(&js);
        let err = m.checked::<NUM_JOINTS>().unwrap_err().to_string();
        assert!(err.contains("position[4]") && err.contains("NaN"), "{err}");
    }

    #[test]
    fn an_episode_status_decodes_with_its_faults_as_flags() {
        let status = EpisodeStatus {
            header: crate::msgs::std_msgs::Header {
                stamp: Time { sec: 7, nanosec: 9 },
                frame_id: String::new(),
            },
            episode: 4,
            step: 123,
            time_s: 2.05,
            drawer_opening_m: 0.1,
            success: true,
            completion_time_s: 2.0,
            scenario: "permanent".into(),
            seed: 42,
            stepping_mode: "lockstep".into(),
            faults: vec![
                FaultStatus {
                    joint: "panda_joint3".into(),
                    model: "stuck_at".into(),
                    schedule: "always".into(),
                    active: true,
                    ..FaultStatus::default()
                },
                FaultStatus {
                    joint: "panda_joint5".into(),
                    model: "limp".into(),
                    schedule: "second_half".into(),
                    active: false,
                    ..FaultStatus::default()
                },
                FaultStatus {
                    joint: "panda_finger_joint1".into(),
                    model: "locked".into(),
                    schedule: "always".into(),
                    active: true,
                    ..FaultStatus::default()
                },
            ],
            ..EpisodeStatus::default()
        };
        let m: StatusIn = via_cdr(&status);
        assert_eq!(
            m.sample(),
            StatusSample {
                stamp: Time { sec: 7, nanosec: 9 },
                episode: 4,
                step: 123,
                time_s: 2.05,
                faults_active: [false, false, true, false, false, false, false],
            }
        );
        assert_eq!(m.seed, 42);
        assert!(m.success && !m.held_by_watchdog);
    }
}
