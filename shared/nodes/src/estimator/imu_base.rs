//! The base state from the shank IMU and the contact kinematics (issue 19), for sensor samples
//! with `sensor_status::IMU_BASE`: the plant measures no base position, only the shank's pitch
//! and pitch rate (with noise and bias) and the joint encoders.
//!
//! - **Pitch** (complementary filter): the gyro's rate, less its estimated bias, integrated,
//!   pulled toward the pitch of the closed contact chain (wheel and castor on flat ground:
//!   [`ClosedChain`] solves the base from the joint angles) with a corner of
//!   [`ImuBaseSettings::pitch_corner_hz`]. The gyro gives the fast part, the kinematics (no
//!   drift, no bias) the slow part. The IMU's own pitch reading (biased by its mounting) only
//!   seeds the first chain solve.
//! - **Gyro bias**: a low-pass ([`ImuBaseSettings::bias_corner_hz`]) of the gyro's rate minus
//!   the chain's pitch rate.
//! - **Base x, z and their rates**: from the drive wheel's two constraints (axle at its rolling
//!   height, rolling without slip) at the fused pitch and rate. The world origin is the wheel's
//!   ground contact at the first sample (the physics starts there too).
//!
//! Pure: no I/O; sized once, no allocation per update.

use aerobot_model::{
    ClosedChain, ContactModel, Data, Model, contact_jacobian, contact_points, forward_kinematics,
};
use aerobot_msgs::NQ;
use aerobot_msgs::idx::{BASE_PITCH, BASE_X, BASE_Z};

/// Settings of the fusion, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuBaseSettings {
    /// Sample period (s). Default 1e-3.
    pub dt: f64,
    /// Corner of the complementary filter (Hz): below it the pitch follows the contact
    /// kinematics, above it the gyro. Default 2 Hz.
    pub pitch_corner_hz: f64,
    /// Corner of the gyro-bias estimate (Hz). Default 0.2 Hz.
    pub bias_corner_hz: f64,
}

impl Default for ImuBaseSettings {
    fn default() -> Self {
        ImuBaseSettings {
            dt: 1e-3,
            pitch_corner_hz: 2.0,
            bias_corner_hz: 0.2,
        }
    }
}

/// The base-state estimator of IMU samples (see the module docs).
#[derive(Debug, Clone)]
pub struct ImuBase {
    chain: ClosedChain,
    data: Data,
    settings: ImuBaseSettings,
    beta: f64,
    gamma: f64,
    started: bool,
    /// The last chain solution (Newton's start for the next).
    q_kin: [f64; NQ],
    pitch: f64,
    bias: f64,
    rolling_ref: f64,
}

impl ImuBase {
    /// A fusion for `model` (settings assumed finite and > 0; the estimator checks them).
    pub fn new(model: &Model, contacts: &ContactModel, settings: ImuBaseSettings) -> Self {
        let q0 = [0.0; NQ];
        let smoothing = |hz: f64| 1.0 - (-std::f64::consts::TAU * hz * settings.dt).exp();
        ImuBase {
            chain: ClosedChain::new(model, contacts, &q0),
            data: Data::new(model),
            settings,
            beta: smoothing(settings.pitch_corner_hz),
            gamma: smoothing(settings.bias_corner_hz),
            started: false,
            q_kin: q0,
            pitch: 0.0,
            bias: 0.0,
            rolling_ref: 0.0,
        }
    }

    /// Starts again at the next sample (a new physics).
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// The estimated gyro bias (rad/s).
    pub fn gyro_bias(&self) -> f64 {
        self.bias
    }

    /// Fills the base entries of the measured `q`, `v` (joints from the encoders, `q[2]`,
    /// `v[2]` the IMU's pitch and rate) with the estimated base state. Returns `false` (and
    /// leaves the base entries as they are) if the contact chain cannot be closed.
    pub fn update(
        &mut self,
        model: &Model,
        contacts: &ContactModel,
        q: &mut [f64; NQ],
        v: &mut [f64; NQ],
    ) -> bool {
        let (imu_pitch, gyro) = (q[BASE_PITCH], v[BASE_PITCH]);
        // The chain's base for these joint angles, Newton from the last solution.
        let mut qk = *q;
        if self.started {
            qk[..3].copy_from_slice(&self.q_kin[..3]);
        } else {
            qk[BASE_X] = 0.0;
            qk[BASE_Z] = 0.0;
            qk[BASE_PITCH] = imu_pitch;
            self.chain.set_rolling_reference(model, contacts, &qk);
        }
        if self.chain.solve_position(model, contacts, &mut qk).is_err() {
            return false;
        }
        if !self.started {
            // The origin at the wheel's ground contact.
            forward_kinematics(model, &mut self.data, &qk);
            qk[BASE_X] -= contact_points(contacts, &self.data).wheel_centre.x;
            self.chain.set_rolling_reference(model, contacts, &qk);
            self.rolling_ref = self.chain.rolling_reference();
        }
        let mut vk = *v;
        if self
            .chain
            .solve_velocity(model, contacts, &qk, &mut vk)
            .is_err()
        {
            return false;
        }
        self.q_kin = qk;
        let (pitch_kin, rate_kin) = (qk[BASE_PITCH], vk[BASE_PITCH]);
        if !self.started {
            self.pitch = pitch_kin;
            self.bias = 0.0;
            self.started = true;
        } else {
            self.bias += self.gamma * ((gyro - rate_kin) - self.bias);
            let predicted = self.pitch + self.settings.dt * (gyro - self.bias);
            self.pitch = predicted + self.beta * (pitch_kin - predicted);
        }
        let rate = gyro - self.bias;
        // Base x, z from the wheel's constraints at the fused pitch: one Newton step solves
        // them (they are linear in x, z), a second removes the rounding.
        q[BASE_X] = qk[BASE_X];
        q[BASE_Z] = qk[BASE_Z];
        q[BASE_PITCH] = self.pitch;
        for _ in 0..2 {
            forward_kinematics(model, &mut self.data, q);
            let c = contact_points(contacts, &self.data);
            let res = [
                c.wheel_gap,
                c.wheel_centre.x - contacts.wheel_radius * c.wheel_angle - self.rolling_ref,
            ];
            contact_jacobian(model, contacts, &mut self.data);
            let Some(step) = self.solve_wheel_base(res) else {
                return false;
            };
            q[BASE_X] -= step[0];
            q[BASE_Z] -= step[1];
        }
        // Their rates: J_wheel v = 0 with the fused pitch rate and the joints' rates.
        v[BASE_PITCH] = rate;
        let mut rhs = [0.0; 2];
        for (r, rhs_r) in rhs.iter_mut().enumerate() {
            for (i, vi) in v.iter().enumerate().skip(BASE_PITCH) {
                *rhs_r -= self.data.jc[(r, i)] * vi;
            }
        }
        let Some(vb) = self.solve_wheel_base(rhs) else {
            return false;
        };
        v[BASE_X] = vb[0];
        v[BASE_Z] = vb[1];
        true
    }

    /// Solves `B x = b` for the wheel rows (height, rolling) of `J_c` in the base x, z
    /// columns (`None` if singular).
    fn solve_wheel_base(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        let j = |r, c| self.data.jc[(r, c)];
        let det = j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0);
        if det.is_nan() || det.abs() <= 1e-12 {
            return None;
        }
        Some([
            (j(1, 1) * b[0] - j(0, 1) * b[1]) / det,
            (j(0, 0) * b[1] - j(1, 0) * b[0]) / det,
        ])
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use aerobot_model::aerobot::sitting_pose;
    use aerobot_process::load_aerobot;

    fn model() -> (Model, ContactModel) {
        let path = std::path::Path::new(aerobot_test_support::urdf::PATH);
        load_aerobot(&path).unwrap()
    }

    #[test]
    fn a_resting_robot_is_found_where_it_is_and_a_gyro_bias_is_learnt() {
        let (model, contacts) = model();
        let q_rest = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
        let mut imu = ImuBase::new(&model, &contacts, ImuBaseSettings::default());
        let (pitch_bias, rate_bias) = (0.02, 0.01);
        let mut last = ([0.0; NQ], [0.0; NQ]);
        for _ in 0..20_000 {
            let mut q = q_rest;
            let mut v = [0.0; NQ];
            q[0] = 0.0;
            q[1] = 0.0;
            q[2] += pitch_bias;
            v[2] = rate_bias;
            assert!(imu.update(&model, &contacts, &mut q, &mut v));
            last = (q, v);
        }
        let (q, v) = last;
        // The sitting pose has its wheel contact at x = 0, as the estimate's origin.
        for i in 0..3 {
            assert!(
                (q[i] - q_rest[i]).abs() < 1e-6,
                "q[{i}] {} vs {}",
                q[i],
                q_rest[i]
            );
            assert!(v[i].abs() < 1e-6, "v[{i}] {}", v[i]);
        }
        assert!(
            (imu.gyro_bias() - rate_bias).abs() < 1e-6,
            "{}",
            imu.gyro_bias()
        );
    }

    #[test]
    fn a_rolling_robot_is_followed_by_the_wheel_odometry() {
        let (model, contacts) = model();
        let q0 = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
        let mut truth = ClosedChain::new(&model, &contacts, &q0);
        let mut imu = ImuBase::new(&model, &contacts, ImuBaseSettings::default());
        let wheel_rate = 2.0; // rad/s
        let mut err = 0.0_f64;
        for k in 0..1000 {
            let mut q = q0;
            q[3] += wheel_rate * k as f64 * 1e-3;
            truth.solve_position(&model, &contacts, &mut q).unwrap();
            let mut v = [0.0; NQ];
            v[3] = wheel_rate;
            truth.solve_velocity(&model, &contacts, &q, &mut v).unwrap();
            let (mut qm, mut vm) = (q, v);
            (qm[0], qm[1], vm[0], vm[1]) = (0.0, 0.0, 0.0, 0.0);
            assert!(imu.update(&model, &contacts, &mut qm, &mut vm));
            for i in 0..3 {
                err = err.max((qm[i] - q[i]).abs()).max((vm[i] - v[i]).abs());
            }
        }
        assert!(err < 1e-9, "largest base error {err}");
    }
}
