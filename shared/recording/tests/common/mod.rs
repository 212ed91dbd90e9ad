//! Helpers of the recording crate's integration tests: temp folders and random samples of
//! every wire type.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};

use aerobot_msgs::*;

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A fresh, empty directory under the system temp dir.
pub fn temp_dir(tag: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!(
        "aerobot-recording-{tag}-{}-{n}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// xorshift64*: deterministic test values without a dependency.
#[derive(Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.max(1))
    }

    pub fn u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    pub fn u32(&mut self) -> u32 {
        (self.u64() >> 32) as u32
    }

    /// Any finite f64, from its bits: subnormals, huge exponents, negative zero included.
    pub fn f64(&mut self) -> f64 {
        loop {
            let v = f64::from_bits(self.u64());
            if v.is_finite() {
                return v;
            }
        }
    }

    pub fn fill<const N: usize>(&mut self) -> [f64; N] {
        core::array::from_fn(|_| self.f64())
    }

    pub fn header(&mut self, seq: u64) -> Header {
        Header {
            seq,
            sim_time_ns: seq * 1_000_000 + self.u64() % 1000,
            source_seq: self.u64(),
            wall_ns: self.u64(),
        }
    }

    pub fn sensor(&mut self, seq: u64) -> SensorSample {
        SensorSample {
            header: self.header(seq),
            q: self.fill(),
            v: self.fill(),
            tau_applied: self.fill(),
            contact_force: self.fill(),
            contact_flags: self.u32(),
            _pad0: 0,
            disturbance: AppliedDisturbance {
                force: self.fill(),
                point: self.fill(),
                active: self.u32(),
                id: self.u32(),
            },
            status_flags: self.u32(),
            _pad1: 0,
            missed_commands: self.u64(),
            rejected_commands: self.u64(),
            q_true: self.fill(),
            v_true: self.fill(),
            com_true: self.fill(),
            zmp_true: self.f64(),
        }
    }

    pub fn estimate(&mut self, seq: u64) -> StateEstimate {
        StateEstimate {
            header: self.header(seq),
            q: self.fill(),
            v: self.fill(),
            a: self.fill(),
            com: self.fill(),
            com_vel: self.fill(),
            com_acc: self.fill(),
            zmp_x: self.f64(),
            support: self.fill(),
            contact_force: self.fill(),
            contact_flags: self.u32(),
            flags: self.u32(),
            external_force: self.fill(),
            push_estimate: self.fill(),
        }
    }

    pub fn command(&mut self, seq: u64) -> ActuatorCommand {
        ActuatorCommand {
            header: self.header(seq),
            tau: self.fill(),
            mode: self.u32(),
            flags: self.u32(),
        }
    }

    pub fn disturbance(&mut self, seq: u64) -> Disturbance {
        let mut d = Disturbance {
            header: self.header(seq),
            id: self.u32(),
            profile: self.u32(),
            point: self.fill(),
            force: self.fill(),
            start: self.u32(),
            _pad: 0,
            start_ns: self.u64(),
            duration_ns: self.u64(),
            frequency_hz: self.f64(),
            ..Default::default()
        };
        let names = [
            "torso",
            "head",
            "left_arm",
            "a_link_name_of_exactly_32_bytes_",
        ];
        d.set_link_name(names[seq as usize % names.len()]).unwrap();
        d
    }

    pub fn status(&mut self, seq: u64) -> ControllerStatus {
        ControllerStatus {
            header: self.header(seq),
            mode: self.u32(),
            qp_status: self.u32(),
            solve_time_ns: self.u64(),
            iterations: self.u32(),
            active_set_size: self.u32(),
            com_desired: self.fill(),
            com_velocity_desired: self.fill(),
            com_error: self.fill(),
            torso_error: self.f64(),
            posture_error: self.f64(),
            wheel_error: self.f64(),
            progress: self.f64(),
            q_desired: self.fill(),
            joint_error: self.fill(),
            active_constraints: self.u64(),
            flags: self.u32(),
            _pad: 0,
            disturbance: self.u32(),
            pushes: self.u32(),
            shift_x: self.f64(),
        }
    }

    pub fn heartbeat(&mut self, seq: u64) -> Heartbeat {
        Heartbeat {
            header: self.header(seq),
            process: self.u32(),
            state: self.u32(),
        }
    }

    pub fn plan_request(&mut self, seq: u64) -> PlanRequest {
        PlanRequest {
            header: self.header(seq),
            id: self.u32(),
            target: self.u32(),
            method: self.u32(),
            profile: self.u32(),
            height: self.f64(),
            q0: self.fill(),
            v0: self.fill(),
            a0: self.fill(),
            qn: self.fill(),
        }
    }

    pub fn plan(&mut self, seq: u64) -> Plan {
        let mut p = Plan {
            header: self.header(seq),
            id: self.u32(),
            status: self.u32(),
            kind: self.u32(),
            method: self.u32(),
            duration: self.f64(),
            coeffs: core::array::from_fn(|_| self.fill()),
            q0: self.fill(),
            qn: self.fill(),
            profile: self.u32(),
            n_segments: self.u32(),
            com_x0: self.f64(),
            com_z0: self.f64(),
            snap: self.fill(),
            iterations: self.u32(),
            _pad: 0,
            solve_time_ns: self.u64(),
            objective: self.f64(),
            worst_ratio: self.f64(),
            ..Default::default()
        };
        p.set_message("infeasible: height 1.9 m out of reach, \"quoted\", comma, é");
        p
    }

    pub fn motion(&mut self, seq: u64) -> MotionCommand {
        MotionCommand {
            header: self.header(seq),
            id: self.u32(),
            target: self.u32(),
            method: self.u32(),
            profile: self.u32(),
            height: self.f64(),
            at_sim_ns: self.u64(),
        }
    }
}
