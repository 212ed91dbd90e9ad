use core::fmt::Debug;
use core::mem::{align_of, size_of};

use iceoryx2::prelude::ZeroCopySend;

use crate::{
    ActuatorCommand, ControllerStatus, Disturbance, Header, Heartbeat, MotionCommand, Plan,
    PlanRequest, SensorSample, StateEstimate,
};

/// Version of the wire layout. Bump it on any change to a field, its type or its order in any
/// sample of this crate (it enters [`layout_hash()`]).
pub const LAYOUT_VERSION: u32 = 4;

/// Implemented by every top-level sample type; lets generic code (the transport) reach the
/// [`Header`] and print/compare layouts.
pub trait WireMessage: Copy + Default + Debug + ZeroCopySend + Send + 'static {
    /// The iceoryx2 type name, identical to the `#[type_name(..)]` attribute.
    const TYPE_NAME: &'static str;
    /// `size_of::<Self>()`, bytes.
    const SIZE: usize = size_of::<Self>();
    /// `align_of::<Self>()`, bytes.
    const ALIGN: usize = align_of::<Self>();

    /// The common header.
    fn header(&self) -> &Header;
    /// The common header, mutable.
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! impl_wire_message {
    ($($t:ty => $name:literal),* $(,)?) => {
        $(
            impl WireMessage for $t {
                const TYPE_NAME: &'static str = $name;
                fn header(&self) -> &Header {
                    &self.header
                }
                fn header_mut(&mut self) -> &mut Header {
                    &mut self.header
                }
            }
        )*
    };
}

impl_wire_message! {
    SensorSample => "aerobot::SensorSample",
    StateEstimate => "aerobot::StateEstimate",
    ActuatorCommand => "aerobot::ActuatorCommand",
    Disturbance => "aerobot::Disturbance",
    ControllerStatus => "aerobot::ControllerStatus",
    Heartbeat => "aerobot::Heartbeat",
    MotionCommand => "aerobot::MotionCommand",
    PlanRequest => "aerobot::PlanRequest",
    Plan => "aerobot::Plan",
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

const fn fnv_bytes(mut h: u64, bytes: &[u8]) -> u64 {
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(FNV_PRIME);
        i += 1;
    }
    h
}

const fn fnv_u64(h: u64, v: u64) -> u64 {
    fnv_bytes(h, &v.to_le_bytes())
}

const fn fnv_type<T: WireMessage>(h: u64) -> u64 {
    let h = fnv_bytes(h, T::TYPE_NAME.as_bytes());
    let h = fnv_u64(h, size_of::<T>() as u64);
    fnv_u64(h, align_of::<T>() as u64)
}

/// 64-bit FNV-1a hash over [`LAYOUT_VERSION`] and the type name, size and alignment of every
/// sample type. Two binaries that agree on this number agree on the wire layout (as far as
/// version discipline is kept). Services print it at start-up; the transport stores it as a
/// service attribute and refuses to open a service created with a different hash.
pub const fn layout_hash() -> u64 {
    let mut h = fnv_u64(FNV_OFFSET, LAYOUT_VERSION as u64);
    h = fnv_type::<SensorSample>(h);
    h = fnv_type::<StateEstimate>(h);
    h = fnv_type::<ActuatorCommand>(h);
    h = fnv_type::<Disturbance>(h);
    h = fnv_type::<ControllerStatus>(h);
    h = fnv_type::<Heartbeat>(h);
    h = fnv_type::<MotionCommand>(h);
    h = fnv_type::<PlanRequest>(h);
    fnv_type::<Plan>(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_reference_vectors() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(fnv_bytes(FNV_OFFSET, b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv_bytes(FNV_OFFSET, b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv_bytes(FNV_OFFSET, b"foobar"), 0x8594_4171_f739_67e8);
    }
}
