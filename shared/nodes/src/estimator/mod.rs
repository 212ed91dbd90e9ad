//! The pure estimator: the paper's first-order low-pass filters on `q` (980 Hz), `v` (500 Hz)
//! and `a` (100 Hz, from the filtered `v`; corners as −3 dB points, see [`aerobot_filters`]),
//! then COM position/velocity/acceleration, ZMP and the support segment from the filtered
//! state; and the external-force observer (De Luca and Mattone's generalized-momentum
//! residual, [`aerobot_observer`]) on the raw `q`, `v`, the applied torques and the measured
//! contact forces, published as `external_force` and, as a force at the hip, `push_estimate`.
//! With a shank IMU instead of a measured base, the base comes from [`imu_base`].
//!
//! [`Estimator::update`] is the node: one sensor sample in, one estimate out, no clock, no
//! I/O (the `aerobot-estimator` process runs it in the service shell; tests and the latency
//! floor call it directly).

pub mod imu_base;

use aerobot_filters::{FilterConfigError, StateFilter, StateFilterConfig};
use aerobot_model::{ContactModel, Data, Model, center_of_mass, contact_points, zmp};
use aerobot_msgs::{NQ, SensorSample, StateEstimate, estimate_flags};
use aerobot_observer::{MomentumObserver, ObserverError, ObserverSettings};
use imu_base::{ImuBase, ImuBaseSettings};

/// The filter and observer settings `aerobot-estimator` runs with by default (the paper's
/// corners at 1 kHz, corner-matched; the observer's default gain at that rate). The
/// estimator's command line has these defaults (a test of `aerobot-estimator` keeps them
/// equal).
pub fn default_settings() -> (StateFilterConfig, ObserverSettings) {
    let filters = StateFilterConfig::default();
    let observer = ObserverSettings {
        dt: 1.0 / filters.rate_hz,
        ..ObserverSettings::default()
    };
    (filters, observer)
}

/// Why [`Estimator::new`] refused its settings.
#[derive(Debug, thiserror::Error)]
pub enum EstimatorConfigError {
    /// Filter settings.
    #[error("filter configuration: {0}")]
    Filter(#[from] FilterConfigError),
    /// Observer settings (`--observer-gain`, `--rate-hz`).
    #[error("observer configuration: {0}")]
    Observer(#[from] ObserverError),
}

/// The pure estimator: filters and model, sized once.
#[derive(Debug, Clone)]
pub struct Estimator {
    model: Model,
    contacts: ContactModel,
    data: Data,
    config: StateFilterConfig,
    filter: StateFilter<NQ>,
    observer: MomentumObserver,
    imu: ImuBase,
    hip_frame: usize,
    seq: u64,
    last_sensor_seq: u64,
    restarts: u64,
}

impl Estimator {
    /// Builds the filters and the observer (validated) for the model.
    pub fn new(
        model: Model,
        contacts: ContactModel,
        config: &StateFilterConfig,
        observer: ObserverSettings,
    ) -> Result<Self, EstimatorConfigError> {
        let hip_frame = model.frame_id(aerobot_model::aerobot::HIP_FRAME).ok_or(
            ObserverError::UnknownFrame(aerobot_model::aerobot::HIP_FRAME),
        )?;
        Ok(Estimator {
            data: Data::new(&model),
            observer: MomentumObserver::new(&model, &contacts, observer)?,
            imu: ImuBase::new(
                &model,
                &contacts,
                ImuBaseSettings {
                    dt: observer.dt,
                    ..ImuBaseSettings::default()
                },
            ),
            hip_frame,
            model,
            contacts,
            config: *config,
            filter: StateFilter::new(config)?,
            seq: 1,
            last_sensor_seq: 0,
            restarts: 0,
        })
    }

    /// Times the filters restarted because the sensor seq went back (a new physics process).
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// Estimates the state from one sensor sample. Header: own seq (1 for the first), the
    /// sensor's sim time, `source_seq` = the sensor's seq; `wall_ns` is the publisher's.
    ///
    /// One stage per part of the estimate, each reading the sample (`q`, `v`, `tau_applied`,
    /// `contact_force`, …) and the model: a new quantity (e.g. an external-force observer
    /// from `q`, `v`, the applied torques and the contact forces) is a stage of its own,
    /// sized in [`Estimator::new`], called here and written into its field of the estimate.
    /// Allocation-free.
    pub fn update(&mut self, s: &SensorSample) -> StateEstimate {
        self.restart_on_new_physics(s);
        let (mut qm, mut vm) = (s.q, s.v);
        let mut base_ok = true;
        if s.status_flags & aerobot_msgs::sensor_status::IMU_BASE != 0 {
            // No measured base: from the IMU and the contact kinematics.
            base_ok = self
                .imu
                .update(&self.model, &self.contacts, &mut qm, &mut vm);
        }
        let (q, v, a) = self.filter(&qm, &vm);
        let mut e = StateEstimate {
            q,
            v,
            a,
            contact_force: s.contact_force,
            contact_flags: s.contact_flags,
            ..StateEstimate::default()
        };
        self.com_and_zmp(&mut e);
        if !base_ok {
            e.flags &= !estimate_flags::VALID;
        }
        self.external_force(s, &qm, &vm, &mut e);
        if s.status_flags & aerobot_msgs::sensor_status::SAFE_MODE != 0 {
            e.flags |= estimate_flags::PHYSICS_SAFE_MODE;
        }
        e.header.seq = self.seq;
        e.header.sim_time_ns = s.header.sim_time_ns;
        e.header.source_seq = s.header.seq;
        self.seq += 1;
        e
    }

    /// A sensor seq at or below the previous one means a new physics process: the filters
    /// start again from this sample.
    fn restart_on_new_physics(&mut self, s: &SensorSample) {
        if self.last_sensor_seq != 0
            && s.header.seq <= self.last_sensor_seq
            && let Ok(fresh) = StateFilter::new(&self.config)
        {
            self.filter = fresh;
            self.observer.reset();
            self.imu.reset();
            self.restarts += 1;
        }
        self.last_sensor_seq = s.header.seq;
    }

    /// The observer's external generalized force, from the raw sample (the filters' lag would
    /// delay it), and its equivalent force at the hip (fills `external_force`,
    /// `push_estimate` and the `OBSERVER_VALID` flag).
    fn external_force(
        &mut self,
        s: &SensorSample,
        q: &[f64; NQ],
        v: &[f64; NQ],
        e: &mut StateEstimate,
    ) {
        let r = self.observer.update(q, v, &s.tau_applied, &s.contact_force);
        if !r.valid {
            return;
        }
        e.external_force = r.generalized;
        if let Some(f) = self
            .observer
            .point_force(q, self.hip_frame, [0.0, 0.0], &r.generalized)
        {
            e.push_estimate = f;
        }
        e.flags |= estimate_flags::OBSERVER_VALID;
    }

    /// The low-pass filtered `q`, `v` and `a` (from the filtered `v`).
    fn filter(&mut self, q: &[f64; NQ], v: &[f64; NQ]) -> ([f64; NQ], [f64; NQ], [f64; NQ]) {
        let (q, v, a) = self.filter.update(q, v);
        (*q, *v, *a)
    }

    /// COM position, velocity and acceleration, ZMP and support segment of the filtered
    /// state in `e` (fills `com*`, `zmp_x`, `support`, `flags`).
    fn com_and_zmp(&mut self, e: &mut StateEstimate) {
        let com = center_of_mass(&self.model, &mut self.data, &e.q, &e.v, &e.a);
        let zmp_x = zmp(&self.model, &self.data);
        let support = contact_points(&self.contacts, &self.data).support_segment();
        let [_, com_vel, com_acc] = self.data.com;
        let mut flags = estimate_flags::VALID;
        if let Some(x) = zmp_x
            && x >= support[0]
            && x <= support[1]
        {
            flags |= estimate_flags::ZMP_INSIDE_SUPPORT;
        }
        e.com = [com.x, com.y];
        e.com_vel = [com_vel.x, com_vel.y];
        e.com_acc = [com_acc.x, com_acc.y];
        e.zmp_x = zmp_x.unwrap_or(f64::NAN);
        e.support = support;
        e.flags = flags;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use aerobot_model::aerobot::sitting_pose;

    fn estimator() -> (Estimator, [f64; NQ]) {
        let path = std::path::Path::new(aerobot_test_support::urdf::PATH);
        let (model, contacts) = aerobot_process::load_aerobot(&path).unwrap();
        let q = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
        (
            Estimator::new(
                model,
                contacts,
                &StateFilterConfig::default(),
                ObserverSettings::default(),
            )
            .unwrap(),
            q,
        )
    }

    #[test]
    fn a_static_pose_has_its_zmp_at_the_com_and_inside_the_support() {
        let (mut est, q) = estimator();
        let mut s = SensorSample {
            q,
            ..Default::default()
        };
        let mut e = StateEstimate::default();
        for k in 0..10 {
            s.header.seq = k;
            e = est.update(&s);
        }
        assert!((e.zmp_x - e.com[0]).abs() < 1e-12);
        assert!(e.flags & estimate_flags::ZMP_INSIDE_SUPPORT != 0);
        assert!(e.support[0] < e.com[0] && e.com[0] < e.support[1]);
        assert_eq!(e.header.source_seq, 9);
        assert_eq!(e.header.seq, 10, "the first estimate has seq 1");
    }

    #[test]
    fn the_physics_safe_mode_is_passed_on() {
        let (mut est, q) = estimator();
        let mut s = SensorSample {
            q,
            ..Default::default()
        };
        s.header.seq = 1;
        assert_eq!(est.update(&s).flags & estimate_flags::PHYSICS_SAFE_MODE, 0);
        s.header.seq = 2;
        s.status_flags = aerobot_msgs::sensor_status::SAFE_MODE;
        assert_ne!(est.update(&s).flags & estimate_flags::PHYSICS_SAFE_MODE, 0);
    }

    #[test]
    fn a_sensor_seq_that_goes_back_restarts_the_filters() {
        let (mut est, q) = estimator();
        let mut s = SensorSample {
            q,
            ..Default::default()
        };
        for k in 1..=20 {
            s.header.seq = k;
            est.update(&s);
        }
        // A new physics starts elsewhere: the first estimate is its first sample, unfiltered.
        let mut moved = q;
        moved[0] += 0.5;
        let s2 = SensorSample {
            q: moved,
            header: aerobot_msgs::Header {
                seq: 1,
                ..Default::default()
            },
            ..Default::default()
        };
        let e = est.update(&s2);
        assert_eq!(est.restarts(), 1);
        assert_eq!(e.q, moved);
        assert_eq!(e.v, [0.0; NQ]);
    }

    #[test]
    fn bad_settings_are_named() {
        let (est, _) = estimator();
        let bad = StateFilterConfig {
            a_corner_hz: -5.0,
            ..Default::default()
        };
        let err = Estimator::new(
            est.model.clone(),
            est.contacts.clone(),
            &bad,
            ObserverSettings::default(),
        )
        .unwrap_err();
        assert!(err.to_string().contains("a_corner_hz"), "{err}");
        let bad_gain = ObserverSettings {
            gain: f64::NAN,
            ..ObserverSettings::default()
        };
        let err = Estimator::new(
            est.model.clone(),
            est.contacts.clone(),
            &StateFilterConfig::default(),
            bad_gain,
        )
        .unwrap_err();
        assert!(err.to_string().contains("gain"), "{err}");
    }

    #[test]
    fn the_observer_estimate_is_published() {
        let (mut est, q) = estimator();
        let mut s = SensorSample {
            q,
            ..SensorSample::default()
        };
        for k in 1..=3 {
            s.header.seq = k;
            let e = est.update(&s);
            // The first sample starts the observer's integral; the next ones carry it.
            assert!(e.flags & estimate_flags::OBSERVER_VALID != 0);
            assert!(e.external_force.iter().all(|x| x.is_finite()));
        }
        s.v[0] = f64::NAN;
        s.header.seq = 4;
        let e = est.update(&s);
        assert_eq!(
            e.flags & estimate_flags::OBSERVER_VALID,
            0,
            "a non-finite sample"
        );
    }
}
