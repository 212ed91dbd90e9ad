//! Wire layout checks: sizes, alignments, no implicit padding, all-zero defaults, type names.
#![allow(clippy::unwrap_used)]

use core::mem::{align_of, offset_of, size_of, size_of_val};

use aerobot_msgs::*;
use iceoryx2::prelude::ZeroCopySend;

/// Asserts that the listed fields (all fields, in declaration order) are laid out back to back
/// from offset 0 and fill the whole struct: no implicit padding anywhere.
macro_rules! assert_contiguous {
    ($t:ty; $($f:ident),+ $(,)?) => {{
        let v = <$t>::default();
        let mut expected = 0usize;
        $(
            assert_eq!(offset_of!($t, $f), expected,
                concat!(stringify!($t), ".", stringify!($f), " offset (implicit padding before it?)"));
            expected += size_of_val(&v.$f);
        )+
        assert_eq!(expected, size_of::<$t>(), concat!(stringify!($t), " has trailing padding or unlisted fields"));
    }};
}

fn bytes_of<T: WireMessage>(v: &T) -> &[u8] {
    // SAFETY: every wire type is repr(C) plain old data without implicit padding (checked by
    // `no_implicit_padding`), so all its bytes are initialised.
    unsafe { core::slice::from_raw_parts((v as *const T).cast::<u8>(), size_of::<T>()) }
}

#[test]
fn sizes_and_alignments() {
    assert_eq!(size_of::<Header>(), 32);
    assert_eq!(size_of::<AppliedDisturbance>(), 40);
    assert_eq!(size_of::<SensorSample>(), 488);
    assert_eq!(size_of::<StateEstimate>(), 440);
    assert_eq!(size_of::<ActuatorCommand>(), 88);
    assert_eq!(size_of::<Disturbance>(), 136);
    assert_eq!(size_of::<ControllerStatus>(), 264);
    assert_eq!(size_of::<Heartbeat>(), 40);
    for (name, align) in [
        ("Header", align_of::<Header>()),
        ("SensorSample", align_of::<SensorSample>()),
        ("StateEstimate", align_of::<StateEstimate>()),
        ("ActuatorCommand", align_of::<ActuatorCommand>()),
        ("Disturbance", align_of::<Disturbance>()),
        ("ControllerStatus", align_of::<ControllerStatus>()),
        ("Heartbeat", align_of::<Heartbeat>()),
    ] {
        assert_eq!(align, 8, "{name} alignment");
    }
    assert_eq!(SensorSample::SIZE, 488);
    assert_eq!(StateEstimate::ALIGN, 8);
}

#[test]
fn no_implicit_padding() {
    assert_contiguous!(Header; seq, sim_time_ns, source_seq, wall_ns);
    assert_contiguous!(AppliedDisturbance; force, point, active, id);
    assert_contiguous!(SensorSample; header, q, v, tau_applied, contact_force, contact_flags,
        _pad0, disturbance, status_flags, _pad1, missed_commands, rejected_commands, q_true, v_true,
        com_true, zmp_true);
    assert_contiguous!(StateEstimate; header, q, v, a, com, com_vel, com_acc, zmp_x, support,
        contact_force, contact_flags, flags, external_force, push_estimate);
    assert_contiguous!(ActuatorCommand; header, tau, mode, flags);
    assert_contiguous!(Disturbance; header, id, profile, link, point, force, start, _pad,
        start_ns, duration_ns, frequency_hz);
    assert_contiguous!(ControllerStatus; header, mode, qp_status, solve_time_ns, iterations,
        active_set_size, com_desired, com_velocity_desired, com_error, torso_error,
        posture_error, wheel_error, progress, q_desired, joint_error, active_constraints, flags,
        _pad, disturbance, pushes, shift_x);
    assert_contiguous!(Heartbeat; header, process, state);
}

fn assert_default_zero<T: WireMessage>() {
    let v = T::default();
    assert!(
        bytes_of(&v).iter().all(|&b| b == 0),
        "{} default is not all-zero bytes",
        T::TYPE_NAME
    );
}

#[test]
fn defaults_are_all_zero() {
    assert_default_zero::<SensorSample>();
    assert_default_zero::<StateEstimate>();
    assert_default_zero::<ActuatorCommand>();
    assert_default_zero::<Disturbance>();
    assert_default_zero::<ControllerStatus>();
    assert_default_zero::<Heartbeat>();
    // Zero decodes to the documented default variants.
    assert_eq!(
        ActuatorCommand::default().control_mode(),
        Ok(ControlMode::Hold)
    );
    assert_eq!(
        Disturbance::default().profile_kind(),
        Ok(DisturbanceProfile::Step)
    );
    assert_eq!(
        Disturbance::default().start_mode(),
        Ok(StartMode::AtSimTime)
    );
}

fn assert_type_name<T: WireMessage>(expected: &str) {
    assert_eq!(T::TYPE_NAME, expected);
    // SAFETY: `type_name` only returns the literal from the derive attribute.
    assert_eq!(unsafe { <T as ZeroCopySend>::type_name() }, expected);
}

#[test]
fn type_names_match_the_derive_attribute() {
    assert_type_name::<SensorSample>("aerobot::SensorSample");
    assert_type_name::<StateEstimate>("aerobot::StateEstimate");
    assert_type_name::<ActuatorCommand>("aerobot::ActuatorCommand");
    assert_type_name::<Disturbance>("aerobot::Disturbance");
    assert_type_name::<ControllerStatus>("aerobot::ControllerStatus");
    assert_type_name::<Heartbeat>("aerobot::Heartbeat");
}

#[test]
fn header_accessors_reach_the_header() {
    let mut s = SensorSample::default();
    s.header_mut().seq = 7;
    s.header_mut().source_seq = 3;
    assert_eq!(s.header.seq, 7);
    assert_eq!(s.header().source_seq, 3);
}

#[test]
fn layout_hash_is_a_compile_time_constant_and_nonzero() {
    const H: u64 = layout_hash();
    assert_eq!(H, layout_hash());
    assert_ne!(H, 0);
    assert_eq!(LAYOUT_VERSION, 4);
}

#[test]
fn dimensions() {
    assert_eq!((NQ, NV, NU, NC, ACTUATED_OFFSET), (9, 9, 6, 3, 3));
    assert_eq!(idx::RIGHT_SHOULDER, NQ - 1);
    assert_eq!(idx::WHEEL, ACTUATED_OFFSET);
}

#[test]
fn enums_round_trip_and_reject_unknown_values() {
    for m in ControlMode::ALL {
        assert_eq!(ControlMode::try_from(u32::from(m)), Ok(m));
    }
    let e = ControlMode::try_from(4).unwrap_err();
    assert_eq!((e.enum_name, e.value, e.max), ("ControlMode", 4, 3));
    assert!(e.to_string().contains("ControlMode"));
    for p in ProcessId::ALL {
        assert_eq!(ProcessId::try_from(p as u32), Ok(p));
    }
    assert!(ProcessId::try_from(6).is_err());
    assert!(ProcessId::try_from(u32::MAX).is_err());
    for s in [0u32, 1, 2, 3] {
        assert_eq!(ProcessState::try_from(s).map(u32::from), Ok(s));
        assert_eq!(DisturbanceProfile::try_from(s).map(u32::from), Ok(s));
    }
    assert!(ProcessState::try_from(4).is_err());
    assert!(DisturbanceProfile::try_from(4).is_err());
    assert_eq!(StartMode::try_from(1), Ok(StartMode::AfterReceipt));
    assert!(StartMode::try_from(2).is_err());
    let cmd = ActuatorCommand {
        mode: 9,
        ..Default::default()
    };
    assert!(cmd.control_mode().is_err());
}

#[test]
fn topic_names_are_distinct_and_namespaced() {
    for (i, a) in topics::ALL.iter().enumerate() {
        assert!(a.starts_with("aerobot/"), "{a}");
        for b in &topics::ALL[i + 1..] {
            assert_ne!(a, b);
        }
    }
    assert_eq!(topics::SENSOR, "aerobot/sensor");
    assert_eq!(topics::HEARTBEAT, "aerobot/heartbeat");
}
