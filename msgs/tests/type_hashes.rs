//! Every interface type the crate declares has its REP-2011 hash: rmw
//! announces one per endpoint, and a type without it shows `INVALID` in
//! `ros2 topic info -v` (what every ftc topic showed before).

use ftc_msgs::definition::KNOWN_TYPES;
use ftc_msgs::ftc_interfaces::{InjectFault, LoadScenario, ResetEpisode, SwapPolicy};
use ftc_msgs::std_srvs::{SetBool, Trigger};
use ftc_msgs::type_hash::{message_type_hash, service_type_hash};
use ftc_msgs::{RosMessage, RosService, TypeName};

/// `RIHS01_` and 64 lowercase hex digits (the crate's own check).
fn well_formed(h: &str) -> bool {
    ftc_msgs::type_description::is_type_hash(h)
}

#[test]
fn every_declared_message_has_a_well_formed_type_hash() {
    for t in KNOWN_TYPES {
        let h = message_type_hash(*t).unwrap_or_else(|| panic!("{t}: no type hash"));
        assert!(well_formed(h), "{t}: {h}");
    }
}

fn service_hashes<S: RosService>() -> [&'static str; 3] {
    [
        S::type_hash().expect("service hash"),
        S::Request::type_hash().expect("request hash"),
        S::Response::type_hash().expect("response hash"),
    ]
}

#[test]
fn every_declared_service_and_its_halves_have_distinct_type_hashes() {
    for hashes in [
        service_hashes::<Trigger>(),
        service_hashes::<SetBool>(),
        service_hashes::<InjectFault>(),
        service_hashes::<ResetEpisode>(),
        service_hashes::<LoadScenario>(),
        service_hashes::<SwapPolicy>(),
    ] {
        assert!(hashes.iter().all(|h| well_formed(h)), "{hashes:?}");
        assert!(
            hashes[0] != hashes[1] && hashes[1] != hashes[2],
            "{hashes:?}"
        );
    }
}

#[test]
fn a_known_jazzy_hash_is_the_one_rosidl_gives() {
    // sensor_msgs/msg/JointState in ROS 2 Jazzy (its rosidl JSON).
    assert_eq!(
        message_type_hash(TypeName::new("sensor_msgs", "JointState")),
        Some("RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e")
    );
    assert_eq!(message_type_hash(TypeName::new("nope", "Nope")), None);
    assert_eq!(service_type_hash(TypeName::new("std_srvs", "Nope")), None);
}
