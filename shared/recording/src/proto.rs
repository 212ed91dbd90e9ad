//! The binary encoding of the stack's samples: protobuf, with the schema generated from the
//! record types by the Foxglove SDK's derive (`foxglove::Encode`), and the reader's way back.
//!
//! Each wire sample gets a record struct in [`records`] that lists its fields once (the
//! header flattened to `seq`, `sim_time_ns`, `source_seq`, `wall_ns`; padding left out). The
//! derive numbers the fields 1, 2, … in declaration order and writes every field, arrays as
//! one tagged element each. [`record!`] generates from the same list the conversion of a wire
//! sample into its record and the decoder back into the wire sample ([`ProtoDecode`]), so the
//! encoder and the decoder cannot disagree on a field number.

use foxglove::bytes::BufMut;
use foxglove::prost_types::field_descriptor_proto::Type as FieldType;
use foxglove::protobuf::{ProtobufField, encode_varint, encoded_len_varint};

/// A field value as it sits on the wire.
#[derive(Debug, Clone, Copy)]
pub enum Wire<'a> {
    /// Wire type 0.
    Varint(u64),
    /// Wire type 1 (a `double`'s bits).
    Fixed64(u64),
    /// Wire type 2 (strings, bytes, packed arrays).
    Bytes(&'a [u8]),
    /// Wire type 5.
    Fixed32(u32),
}

impl Wire<'_> {
    fn kind(&self) -> &'static str {
        match self {
            Wire::Varint(_) => "varint",
            Wire::Fixed64(_) => "64-bit",
            Wire::Bytes(_) => "length-delimited",
            Wire::Fixed32(_) => "32-bit",
        }
    }
}

/// A message body that is not the record it claims to be.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProtoError {
    /// The body ends inside a field.
    #[error("truncated protobuf message")]
    Truncated,
    /// A wire type this encoding never writes (groups, or a reserved number).
    #[error("unsupported protobuf wire type {0}")]
    WireType(u64),
    /// A field has another wire type than its record says.
    #[error("field {field}: expected {expected}, found a {found} value")]
    Mismatch {
        /// The record field.
        field: &'static str,
        /// What the record's type is written as.
        expected: &'static str,
        /// What the message holds.
        found: &'static str,
    },
    /// A fixed-size array field has more elements than its length.
    #[error("field {field}: more than {len} elements")]
    TooMany {
        /// The record field.
        field: &'static str,
        /// The array length.
        len: usize,
    },
    /// An integer does not fit the field's type.
    #[error("field {field}: {value} does not fit")]
    Range {
        /// The record field.
        field: &'static str,
        /// The value read.
        value: u64,
    },
}

fn read_varint(buf: &mut &[u8]) -> Result<u64, ProtoError> {
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let (&b, rest) = buf.split_first().ok_or(ProtoError::Truncated)?;
        *buf = rest;
        value |= u64::from(b & 0x7f) << shift;
        if b & 0x80 == 0 {
            return Ok(value);
        }
    }
    Err(ProtoError::Truncated)
}

fn take<'a>(buf: &mut &'a [u8], n: usize) -> Result<&'a [u8], ProtoError> {
    if buf.len() < n {
        return Err(ProtoError::Truncated);
    }
    let (head, rest) = buf.split_at(n);
    *buf = rest;
    Ok(head)
}

/// Appends `value` as a protobuf varint.
#[inline]
pub fn put_varint(buf: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        buf.push(value as u8 | 0x80);
        value >>= 7;
    }
    buf.push(value as u8);
}

/// Appends the key of field `number` with wire type `wire` (0 varint, 1 fixed64, 2 bytes).
#[inline]
pub fn put_key(buf: &mut Vec<u8>, number: u32, wire: u32) {
    put_varint(buf, u64::from(number << 3 | wire));
}

/// Appends field `number` as a fixed64 `double`.
#[inline]
pub fn put_f64(buf: &mut Vec<u8>, number: u32, value: f64) {
    put_key(buf, number, 1);
    buf.extend_from_slice(&value.to_le_bytes());
}

/// Appends field `number` as a packed `repeated double`.
#[inline]
pub fn put_packed_f64<'a>(
    buf: &mut Vec<u8>,
    number: u32,
    values: impl ExactSizeIterator<Item = &'a f64>,
) {
    put_key(buf, number, 2);
    put_varint(buf, 8 * values.len() as u64);
    for v in values {
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// Appends field `number` as length-delimited bytes (a `string` or an embedded message).
#[inline]
pub fn put_bytes(buf: &mut Vec<u8>, number: u32, bytes: &[u8]) {
    put_key(buf, number, 2);
    put_varint(buf, bytes.len() as u64);
    buf.extend_from_slice(bytes);
}

/// Reads the next `(field number, value)` of a message body; `None` at its end.
pub fn next_field<'a>(buf: &mut &'a [u8]) -> Result<Option<(u32, Wire<'a>)>, ProtoError> {
    if buf.is_empty() {
        return Ok(None);
    }
    let key = read_varint(buf)?;
    let number = u32::try_from(key >> 3).map_err(|_| ProtoError::WireType(key))?;
    let wire = match key & 7 {
        0 => Wire::Varint(read_varint(buf)?),
        1 => {
            let b = take(buf, 8)?;
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            Wire::Fixed64(u64::from_le_bytes(a))
        }
        2 => {
            let n = usize::try_from(read_varint(buf)?).map_err(|_| ProtoError::Truncated)?;
            Wire::Bytes(take(buf, n)?)
        }
        5 => {
            let b = take(buf, 4)?;
            let mut a = [0u8; 4];
            a.copy_from_slice(b);
            Wire::Fixed32(u32::from_le_bytes(a))
        }
        other => return Err(ProtoError::WireType(other)),
    };
    Ok(Some((number, wire)))
}

/// A record field type: its schema (`Self`, a [`ProtobufField`]), how a wire field `Src` is
/// written ([`ProtoField::encode`]) and read back ([`ProtoField::put`], called once per
/// occurrence with `count` = elements stored before it).
pub trait ProtoField<Src>: ProtobufField + Sized {
    /// The record value of the wire field.
    fn from_src(src: &Src) -> Self;
    /// Appends the wire field as field `number`.
    fn encode(src: &Src, number: u32, buf: &mut Vec<u8>);
    /// Stores one occurrence of the field into the wire sample's field; returns the number of
    /// elements it held (a packed array: all of them).
    fn put(
        dst: &mut Src,
        count: usize,
        wire: Wire<'_>,
        field: &'static str,
    ) -> Result<usize, ProtoError>;
}

fn mismatch(field: &'static str, expected: &'static str, wire: Wire<'_>) -> ProtoError {
    ProtoError::Mismatch {
        field,
        expected,
        found: wire.kind(),
    }
}

impl ProtoField<u64> for u64 {
    fn from_src(src: &u64) -> Self {
        *src
    }
    fn encode(src: &u64, number: u32, buf: &mut Vec<u8>) {
        put_key(buf, number, 0);
        put_varint(buf, *src);
    }
    fn put(
        dst: &mut u64,
        _: usize,
        wire: Wire<'_>,
        field: &'static str,
    ) -> Result<usize, ProtoError> {
        match wire {
            Wire::Varint(v) => {
                *dst = v;
                Ok(1)
            }
            w => Err(mismatch(field, "varint", w)),
        }
    }
}

impl ProtoField<u32> for u32 {
    fn from_src(src: &u32) -> Self {
        *src
    }
    fn encode(src: &u32, number: u32, buf: &mut Vec<u8>) {
        put_key(buf, number, 0);
        put_varint(buf, u64::from(*src));
    }
    fn put(
        dst: &mut u32,
        _: usize,
        wire: Wire<'_>,
        field: &'static str,
    ) -> Result<usize, ProtoError> {
        match wire {
            Wire::Varint(v) => {
                *dst = u32::try_from(v).map_err(|_| ProtoError::Range { field, value: v })?;
                Ok(1)
            }
            w => Err(mismatch(field, "varint", w)),
        }
    }
}

impl ProtoField<f64> for f64 {
    fn from_src(src: &f64) -> Self {
        *src
    }
    fn encode(src: &f64, number: u32, buf: &mut Vec<u8>) {
        put_f64(buf, number, *src);
    }
    fn put(
        dst: &mut f64,
        _: usize,
        wire: Wire<'_>,
        field: &'static str,
    ) -> Result<usize, ProtoError> {
        match wire {
            Wire::Fixed64(bits) => {
                *dst = f64::from_bits(bits);
                Ok(1)
            }
            w => Err(mismatch(field, "double", w)),
        }
    }
}

/// Stores the doubles of one occurrence of a repeated `double` field (one element, or a packed
/// run of them) into `dst[count..]`; returns how many.
fn put_doubles(
    dst: &mut [f64],
    count: usize,
    wire: Wire<'_>,
    field: &'static str,
) -> Result<usize, ProtoError> {
    let too_many = ProtoError::TooMany {
        field,
        len: dst.len(),
    };
    match wire {
        Wire::Bytes(b) => {
            if b.len() % 8 != 0 {
                return Err(ProtoError::Truncated);
            }
            let n = b.len() / 8;
            let slots = dst.get_mut(count..count + n).ok_or(too_many)?;
            for (slot, bytes) in slots.iter_mut().zip(b.chunks_exact(8)) {
                let mut a = [0u8; 8];
                a.copy_from_slice(bytes);
                *slot = f64::from_le_bytes(a);
            }
            Ok(n)
        }
        w => f64::put(dst.get_mut(count).ok_or(too_many)?, 0, w, field),
    }
}

impl<const N: usize> ProtoField<[f64; N]> for [f64; N] {
    fn from_src(src: &[f64; N]) -> Self {
        *src
    }
    fn encode(src: &[f64; N], number: u32, buf: &mut Vec<u8>) {
        put_packed_f64(buf, number, src.iter());
    }
    fn put(
        dst: &mut [f64; N],
        count: usize,
        wire: Wire<'_>,
        field: &'static str,
    ) -> Result<usize, ProtoError> {
        put_doubles(dst, count, wire, field)
    }
}

/// A fixed-size, NUL-padded UTF-8 name (`Disturbance::link`, `Plan::message`), written as a
/// protobuf `string` without its trailing NULs (so any bytes before them round-trip).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Text<const N: usize>(pub [u8; N]);

impl<const N: usize> Text<N> {
    fn bytes(&self) -> &[u8] {
        let end = self.0.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
        &self.0[..end]
    }
}

impl<const N: usize> ProtobufField for Text<N> {
    fn field_type() -> FieldType {
        FieldType::String
    }
    fn wire_type() -> u32 {
        2
    }
    fn write(&self, buf: &mut impl BufMut) {
        let b = self.bytes();
        encode_varint(b.len() as u64, buf);
        buf.put_slice(b);
    }
    fn encoded_len(&self) -> usize {
        let n = self.bytes().len();
        encoded_len_varint(n as u64) + n
    }
}

impl<const N: usize> ProtoField<[u8; N]> for Text<N> {
    fn from_src(src: &[u8; N]) -> Self {
        Text(*src)
    }
    fn encode(src: &[u8; N], number: u32, buf: &mut Vec<u8>) {
        put_bytes(buf, number, Text(*src).bytes());
    }
    fn put(
        dst: &mut [u8; N],
        _: usize,
        wire: Wire<'_>,
        field: &'static str,
    ) -> Result<usize, ProtoError> {
        match wire {
            Wire::Bytes(b) if b.len() <= N => {
                *dst = [0; N];
                dst[..b.len()].copy_from_slice(b);
                Ok(1)
            }
            Wire::Bytes(_) => Err(ProtoError::TooMany { field, len: N }),
            w => Err(mismatch(field, "string", w)),
        }
    }
}

/// A `[[f64; C]; R]` matrix (`Plan::coeffs`), written as one repeated `double` in row-major
/// order (protobuf has no nested repeated fields).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowMajor<const R: usize, const C: usize>(pub [[f64; C]; R]);

impl<const R: usize, const C: usize> ProtobufField for RowMajor<R, C> {
    fn field_type() -> FieldType {
        FieldType::Double
    }
    fn wire_type() -> u32 {
        1
    }
    fn write_tagged(&self, field_number: u32, buf: &mut impl BufMut) {
        for v in self.0.iter().flatten() {
            v.write_tagged(field_number, buf);
        }
    }
    fn write(&self, buf: &mut impl BufMut) {
        // Only reached through `write_tagged`'s elements; kept total for the trait.
        for v in self.0.iter().flatten() {
            buf.put_f64_le(*v);
        }
    }
    fn repeating() -> bool {
        true
    }
    fn encoded_len(&self) -> usize {
        8 * R * C
    }
    fn encoded_len_tagged(&self, field_number: u32) -> usize {
        R * C * (encoded_len_varint(u64::from(field_number << 3 | 1)) + 8)
    }
}

impl<const R: usize, const C: usize> ProtoField<[[f64; C]; R]> for RowMajor<R, C> {
    fn from_src(src: &[[f64; C]; R]) -> Self {
        RowMajor(*src)
    }
    fn encode(src: &[[f64; C]; R], number: u32, buf: &mut Vec<u8>) {
        put_packed_f64(buf, number, src.as_flattened().iter());
    }
    fn put(
        dst: &mut [[f64; C]; R],
        count: usize,
        wire: Wire<'_>,
        field: &'static str,
    ) -> Result<usize, ProtoError> {
        put_doubles(dst.as_flattened_mut(), count, wire, field)
    }
}

/// A wire sample that can be read back from its record's protobuf body.
pub trait ProtoDecode: Sized {
    /// Decodes a body written by the record's `foxglove::Encode` (unknown field numbers are
    /// skipped, so a newer writer's added fields do not break an older reader).
    fn decode_proto(body: &[u8]) -> Result<Self, ProtoError>;
}

/// A wire sample written as its record's protobuf message (see the module documentation).
pub trait ProtoEncode {
    /// Appends the message body to `buf`.
    fn encode_proto(&self, buf: &mut Vec<u8>);
}

/// A record of a wire sample: its `foxglove::Encode` body is the recorded message.
pub trait Record<Src>: foxglove::Encode + for<'a> From<&'a Src> {}

/// Defines a record struct (derived `foxglove::Encode`), `From<&Wire>` and the wire type's
/// [`ProtoDecode`] from one field list `name: RecordType = path.in.wire.sample`.
macro_rules! record {
    ($(#[$m:meta])* $rec:ident for $src:path {
        $($(#[$fm:meta])* $field:ident : $fty:ty = $($p:ident).+),* $(,)?
    }) => {
        $(#[$m])*
        #[derive(Debug, Clone, PartialEq, foxglove::Encode)]
        pub struct $rec {
            $($(#[$fm])* pub $field: $fty,)*
        }

        impl From<&$src> for $rec {
            fn from(s: &$src) -> Self {
                $rec {
                    $($field: <$fty as $crate::proto::ProtoField<_>>::from_src(&s.$($p).+),)*
                }
            }
        }

        impl $crate::proto::Record<$src> for $rec {}

        impl $crate::proto::ProtoEncode for $src {
            #[allow(unused_assignments)]
            fn encode_proto(&self, buf: &mut Vec<u8>) {
                let mut n = 0u32;
                $(
                    n += 1;
                    <$fty as $crate::proto::ProtoField<_>>::encode(&self.$($p).+, n, buf);
                )*
            }
        }

        impl $crate::proto::ProtoDecode for $src {
            #[allow(unused_assignments)]
            fn decode_proto(mut body: &[u8]) -> Result<Self, $crate::proto::ProtoError> {
                let mut out = <$src>::default();
                let mut counts = [0usize; [$(stringify!($field)),*].len()];
                while let Some((number, wire)) = $crate::proto::next_field(&mut body)? {
                    let mut n = 0u32;
                    $(
                        n += 1;
                        if number == n {
                            let c = &mut counts[(n - 1) as usize];
                            *c += <$fty as $crate::proto::ProtoField<_>>::put(
                                &mut out.$($p).+, *c, wire, stringify!($field))?;
                            continue;
                        }
                    )*
                }
                Ok(out)
            }
        }
    };
}

/// The record of every recorded sample type (schema names `sensorsample.SensorSample`, …).
pub mod records {
    use super::{RowMajor, Text};
    use aerobot_msgs::{LINK_NAME_LEN, NC, NQ, NU, NV, PLAN_COEFFS, PLAN_JOINTS};
    use aerobot_msgs::{PLAN_MAX_SEGMENTS, PLAN_MESSAGE_LEN};

    record! {
        /// `aerobot::SensorSample`: physics, every tick.
        SensorSample for aerobot_msgs::SensorSample {
            /// Sequence number (1 = first sample of the run).
            seq: u64 = header.seq,
            /// Simulation time, ns since the start of the run.
            sim_time_ns: u64 = header.sim_time_ns,
            /// seq of the command applied during this tick.
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// Generalised positions [base_x, base_z, base_pitch, wheel, stabiliser, thigh,
            /// torso, left_shoulder, right_shoulder], m / rad.
            q: [f64; NQ] = q,
            /// Generalised velocities, m/s / rad/s.
            v: [f64; NV] = v,
            /// Torques applied after saturation [wheel, stabiliser, thigh, torso, shoulders], N m.
            tau_applied: [f64; NU] = tau_applied,
            /// Contact forces [wheel f_z, wheel f_x, castor f_z], N.
            contact_force: [f64; NC] = contact_force,
            /// Bits: 1 wheel in contact, 2 castor in contact, 4 wheel slipping.
            contact_flags: u32 = contact_flags,
            /// Applied push [f_x, f_z], N.
            disturbance_force: [f64; 2] = disturbance.force,
            /// Push application point [x, z] in the world, m.
            disturbance_point: [f64; 2] = disturbance.point,
            /// 1 while a push is applied.
            disturbance_active: u32 = disturbance.active,
            /// id of the Disturbance being applied (0 = none).
            disturbance_id: u32 = disturbance.id,
            /// Bits: 1 safe mode, 2 command missing, 4 command rejected.
            status_flags: u32 = status_flags,
            /// Ticks since start without a fresh command.
            missed_commands: u64 = missed_commands,
            /// Commands rejected since start.
            rejected_commands: u64 = rejected_commands,
            /// Ground truth: the simulated robot's q (what `q` measures), m / rad.
            q_true: [f64; NQ] = q_true,
            /// Ground truth: the simulated robot's v, m/s / rad/s.
            v_true: [f64; NV] = v_true,
            /// Ground truth: the simulated robot's COM [x, z], m.
            com_true: [f64; 2] = com_true,
            /// Ground truth: the centre of pressure of the contact forces (x), m.
            zmp_true: f64 = zmp_true,
        }
    }

    record! {
        /// `aerobot::StateEstimate`: estimator, one per sensor sample.
        StateEstimate for aerobot_msgs::StateEstimate {
            /// Sequence number.
            seq: u64 = header.seq,
            /// Simulation time, ns.
            sim_time_ns: u64 = header.sim_time_ns,
            /// seq of the SensorSample it was computed from.
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// Estimated generalised positions, m / rad.
            q: [f64; NQ] = q,
            /// Estimated generalised velocities.
            v: [f64; NV] = v,
            /// Estimated generalised accelerations.
            a: [f64; NV] = a,
            /// Centre of mass [x, z], m.
            com: [f64; 2] = com,
            /// COM velocity [x, z], m/s.
            com_vel: [f64; 2] = com_vel,
            /// COM acceleration [x, z], m/s^2.
            com_acc: [f64; 2] = com_acc,
            /// Zero-moment point, world x, m.
            zmp_x: f64 = zmp_x,
            /// Support interval [castor x, wheel x], m.
            support: [f64; 2] = support,
            /// Estimated contact forces [wheel f_z, wheel f_x, castor f_z], N.
            contact_force: [f64; NC] = contact_force,
            /// Bits: 1 wheel in contact, 2 castor in contact, 4 wheel slipping.
            contact_flags: u32 = contact_flags,
            /// Bits: 1 valid, 2 ZMP inside support, 4 extrapolated, 8 observer valid.
            flags: u32 = flags,
            /// Observer's external generalized force [NV], N / N m.
            external_force: [f64; NV] = external_force,
            /// Observer's estimate as a force at the hip [f_x, f_z], N.
            push_estimate: [f64; 2] = push_estimate,
        }
    }

    record! {
        /// `aerobot::ActuatorCommand`: controller → physics.
        ActuatorCommand for aerobot_msgs::ActuatorCommand {
            /// Sequence number.
            seq: u64 = header.seq,
            /// Simulation time, ns.
            sim_time_ns: u64 = header.sim_time_ns,
            /// seq of the sensor sample answered.
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// Desired torques [wheel, stabiliser, thigh, torso, shoulders], N m.
            tau: [f64; NU] = tau,
            /// ControlMode: 0 hold, 1 track-to, 2 track-com, 3 fallback.
            mode: u32 = mode,
            /// Reserved.
            flags: u32 = flags,
        }
    }

    record! {
        /// `aerobot::Disturbance`: push requests.
        Disturbance for aerobot_msgs::Disturbance {
            /// Sequence number.
            seq: u64 = header.seq,
            /// Simulation time, ns.
            sim_time_ns: u64 = header.sim_time_ns,
            /// Answered seq (0).
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// Request id.
            id: u32 = id,
            /// DisturbanceProfile: 0 step, 1 ramp, 2 sine, 3 impulse.
            profile: u32 = profile,
            /// URDF link the force acts on.
            link: Text<LINK_NAME_LEN> = link,
            /// Point in the link frame [x, z], m.
            point: [f64; 2] = point,
            /// Peak force in the world [f_x, f_z], N.
            force: [f64; 2] = force,
            /// StartMode: 0 absolute, 1 after receipt.
            start: u32 = start,
            /// Start time or delay, ns.
            start_ns: u64 = start_ns,
            /// Duration, ns.
            duration_ns: u64 = duration_ns,
            /// Sine frequency, Hz.
            frequency_hz: f64 = frequency_hz,
        }
    }

    record! {
        /// `aerobot::ControllerStatus`: one per controller tick.
        ControllerStatus for aerobot_msgs::ControllerStatus {
            /// Sequence number.
            seq: u64 = header.seq,
            /// Simulation time, ns.
            sim_time_ns: u64 = header.sim_time_ns,
            /// seq of the estimate answered.
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// ControlMode: 0 hold, 1 track-to, 2 track-com, 3 fallback.
            mode: u32 = mode,
            /// QP status (0 = solved).
            qp_status: u32 = qp_status,
            /// QP solve time, ns.
            solve_time_ns: u64 = solve_time_ns,
            /// QP iterations.
            iterations: u32 = iterations,
            /// Active inequality constraints.
            active_set_size: u32 = active_set_size,
            /// Desired COM [x, z], m (TSID's reference, or the COM of q_desired).
            com_desired: [f64; 2] = com_desired,
            /// Desired COM velocity [x, z], m/s.
            com_velocity_desired: [f64; 2] = com_velocity_desired,
            /// TSID's COM error [x, z], m (0 off track-com).
            com_error: [f64; 2] = com_error,
            /// TSID's torso-angle error, rad.
            torso_error: f64 = torso_error,
            /// TSID's largest posture error, rad.
            posture_error: f64 = posture_error,
            /// TSID's wheel-angle error, rad.
            wheel_error: f64 = wheel_error,
            /// Motion progress in [0, 1].
            progress: f64 = progress,
            /// Desired configuration (idx layout).
            q_desired: [f64; NQ] = q_desired,
            /// q_desired - q of stabiliser, thigh, torso, rad.
            joint_error: [f64; 3] = joint_error,
            /// Bitmask of active constraints.
            active_constraints: u64 = active_constraints,
            /// Bits: 1 fallback, 2 non-finite rejected, 4 overrun, 8 re-planned.
            flags: u32 = flags,
            /// Push response: 0 nominal, 1 pushed, 2 braking.
            disturbance: u32 = disturbance,
            /// Pushes detected since start.
            pushes: u32 = pushes,
            /// Distance pushes rolled the robot, m.
            shift_x: f64 = shift_x,
        }
    }

    record! {
        /// `aerobot::Heartbeat`: every process.
        Heartbeat for aerobot_msgs::Heartbeat {
            /// Sequence number (per process).
            seq: u64 = header.seq,
            /// Simulation time, ns.
            sim_time_ns: u64 = header.sim_time_ns,
            /// The recorder's: drain requests answered (SIGUSR1); others 0.
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// ProcessId: 0 physics, 1 estimator, 2 controller, 3 planner, 4 recorder, 5 disturb.
            process: u32 = process,
            /// ProcessState: 0 starting, 1 running, 2 degraded, 3 stopping.
            state: u32 = state,
        }
    }

    record! {
        /// `aerobot::MotionCommand`: `aerobot-ctl` → controller.
        MotionCommand for aerobot_msgs::MotionCommand {
            /// Sequence number.
            seq: u64 = header.seq,
            /// Simulation time, ns.
            sim_time_ns: u64 = header.sim_time_ns,
            /// Answered seq.
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// Caller's id.
            id: u32 = id,
            /// MotionTarget: 0 stand, 1 sit, 2 height, 3 pose.
            target: u32 = target,
            /// MotionMethod: 0 TO, 1 TSID, 2 TSID improved.
            method: u32 = method,
            /// ProfileName: 0 slow, 1 fast.
            profile: u32 = profile,
            /// Hip height for the height target, m.
            height: f64 = height,
            /// Start at this sim time, ns (0 = on receipt).
            at_sim_ns: u64 = at_sim_ns,
        }
    }

    record! {
        /// `aerobot::PlanRequest`: controller → planner.
        PlanRequest for aerobot_msgs::PlanRequest {
            /// Sequence number.
            seq: u64 = header.seq,
            /// Simulation time, ns.
            sim_time_ns: u64 = header.sim_time_ns,
            /// The estimate the state comes from.
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// Request id.
            id: u32 = id,
            /// MotionTarget.
            target: u32 = target,
            /// MotionMethod.
            method: u32 = method,
            /// ProfileName.
            profile: u32 = profile,
            /// Hip height, m.
            height: f64 = height,
            /// Start configuration.
            q0: [f64; NQ] = q0,
            /// Start velocity.
            v0: [f64; NQ] = v0,
            /// Start acceleration.
            a0: [f64; NQ] = a0,
            /// End pose for the pose target.
            qn: [f64; NQ] = qn,
        }
    }

    record! {
        /// `aerobot::Plan`: planner → controller.
        Plan for aerobot_msgs::Plan {
            /// Sequence number.
            seq: u64 = header.seq,
            /// Simulation time, ns.
            sim_time_ns: u64 = header.sim_time_ns,
            /// Answered seq.
            source_seq: u64 = header.source_seq,
            /// CLOCK_MONOTONIC at publication, ns.
            wall_ns: u64 = header.wall_ns,
            /// Id of the request answered.
            id: u32 = id,
            /// PlanStatus: 0 ok, 1 invalid request, 2 infeasible, 3 solver failure.
            status: u32 = status,
            /// PlanKind: 0 joint plan, 1 COM profile.
            kind: u32 = kind,
            /// MotionMethod requested.
            method: u32 = method,
            /// Horizon, s.
            duration: f64 = duration,
            /// Joint plan: 8 coefficients per TO joint (wheel, stabiliser, thigh, torso,
            /// shoulders), row-major.
            coeffs: RowMajor<PLAN_JOINTS, PLAN_COEFFS> = coeffs,
            /// Start configuration.
            q0: [f64; NQ] = q0,
            /// End configuration.
            qn: [f64; NQ] = qn,
            /// COM profile: ProfileName.
            profile: u32 = profile,
            /// COM profile: segments used in snap.
            n_segments: u32 = n_segments,
            /// COM profile: COM x held, m.
            com_x0: f64 = com_x0,
            /// COM profile: start height, m.
            com_z0: f64 = com_z0,
            /// COM profile: snap per segment, m/s^4.
            snap: [f64; PLAN_MAX_SEGMENTS] = snap,
            /// Solver iterations.
            iterations: u32 = iterations,
            /// Solve wall time, ns.
            solve_time_ns: u64 = solve_time_ns,
            /// Objective value.
            objective: f64 = objective,
            /// Worst relative bound use.
            worst_ratio: f64 = worst_ratio,
            /// Human-readable detail.
            message: Text<PLAN_MESSAGE_LEN> = message,
        }
    }
}
