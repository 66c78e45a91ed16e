//! The CDR bytes of a message, as they travel over DDS and sit in a bag.

use serde::Serialize;

/// The encapsulation header of little-endian plain CDR (`CDR_LE`), the
/// representation ROS 2 uses; it precedes the payload in every serialized
/// message.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Writes `msg` as CDR (header and little-endian payload) into `out`,
/// replacing its content.
pub fn serialize_into<M: Serialize>(msg: &M, out: &mut Vec<u8>) -> Result<(), cdr_encoding::Error> {
    out.clear();
    out.extend_from_slice(&CDR_LE_HEADER);
    let mut ser = cdr_encoding::CdrSerializer::<_, byteorder::LittleEndian>::new(&mut *out);
    msg.serialize(&mut ser)
}

#[cfg(test)]
mod tests {
    use ftc_msgs::{builtin_interfaces::Time, sensor_msgs::JointState};

    use super::*;

    #[test]
    fn the_payload_is_what_rustdds_encodes_and_decodes() {
        let mut js = JointState::with_names(&["a", "b"]);
        js.header.stamp = Time { sec: 1, nanosec: 2 };
        js.position = vec![0.5, -0.25];
        let mut out = Vec::new();
        serialize_into(&js, &mut out).unwrap();
        assert_eq!(out[..4], CDR_LE_HEADER);
        let plain = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&js).unwrap();
        assert_eq!(&out[4..], plain.as_slice());
        let (back, _) =
            cdr_encoding::from_bytes::<JointState, byteorder::LittleEndian>(&out[4..]).unwrap();
        assert_eq!(back, js);
    }
}
