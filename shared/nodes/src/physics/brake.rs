//! The braking law of safe mode: what the motor drivers do once commands have stopped.
//!
//! Two laws, chosen with `--safe-stop` ([`SafeStop`]):
//!
//! - [`SafeStop::Ramp`] (the default), a controlled stop along the current motion (IEC
//!   61800-5-2's SS1/SS2: decelerate, then hold at standstill). At entry every joint's position
//!   `q₀`, velocity `v₀` and the held command's torque `τ_held` are latched. All joints follow
//!   one braking reference of a common stop time `T`,
//!
//!   `v_ref(t) = v₀ φ(t/T)`, `φ(σ) = 1 − 3σ² + 2σ³` (`φ(σ ≥ 1) = 0`),
//!   `q_ref(t) = q₀ + v₀ T (σ − σ³ + σ⁴/2)` (so `q_ref(T) = q₀ + v₀ T / 2`),
//!
//!   tracked with the held torque as preload plus a spring and a two-band damper:
//!
//!   `τ = clamp(τ_held + K (q_ref − q) + D (v_ref − q̇) + D_slow (v_ref − q̇_slow), ±effort)`,
//!
//!   `q̇_slow` the measured velocity low-passed at 3 Hz ([`LowPass`]): the slow motion of a stop
//!   is damped by `D + D_slow`, the fast one by `D` alone, so that the loop keeps its phase
//!   margin with a few milliseconds of sensor and actuator delay (the realistic plant's 3.3 ms
//!   made the single-band damper oscillate, docs/FAULTS.md). Once the reference is at rest the
//!   robot is held there for [`RampStop::standstill_s`] before a command may end the stop.
//!
//!   The reference starts at the joint's own state (no torque step at entry) and its
//!   deceleration `v₀ φ'(σ)/T` rises from zero and falls back to zero (peak `1.5 |v₀| / T` at
//!   `σ = ½`), so the contact forces change smoothly. `T = clamp(max_i 1.5 |v₀,i| / a_max,i,
//!   T_min, T_max)`: the slowest-to-stop joint at its bounded deceleration `a_max,i` sets it, and
//!   *every* joint stops over the same `T`. A common `T` scales the whole joint velocity by
//!   `φ`, so the robot slows down along the path it was on: on the ground the base's motion
//!   follows from the joints' through the contacts, its velocity scales with them, and the
//!   centre of mass decelerates at about `|v_com| · 1.5 / T` — a bounded vertical deceleration
//!   is what keeps the contacts closed and the landing soft (a stop that locks the joints at
//!   speed throws the torso's momentum into the contacts: the robot hops). Each joint's
//!   deceleration needs a torque well inside its effort limit with the defaults
//!   ([`RampStop::MAX_DECEL`]); the drivers need only their own joint's state, no whole-body
//!   model. A robot whose COM sinks at entry is stopped over at least `1.5 |ż| /`
//!   [`RampStop::max_sink_decel`] (the COM's vertical deceleration loads the contacts).
//!
//!   A stop entered at rest whose held torques would bend the joints away from the model's
//!   static equilibrium ([`RampStop::static_preload`], a push at entry) moves the preload
//!   `τ_held` to the static torques at the measured pose once the reference is at rest, so
//!   that the robot comes to rest in the pose of the entry, not bent by a load that has ended.
//!
//!   The drive wheel (actuated index 0) is damped toward its reference velocity only, and with
//!   [`RampStop::balance_wheel`] its torque stays within the bounds of [`super::support`]: each
//!   contact's normal force between a minimum and a multiple of its static load, from the
//!   measured pose and contact forces — braking a roll at the deceleration the ZMP margin
//!   allows, rolling with a push that unloads a contact. The stop then lasts until the wheel is
//!   at rest.
//! - [`SafeStop::Lock`], the brake before 2026-12-17: every joint is braked at the position
//!   `q_lock` it has at entry, `τ = clamp(τ_held + w (K (q_lock − q) − D q̇), ±effort)` with `w`
//!   ramping 0 → 1 over the ramp ticks. It locks a moving robot at speed (measured: both
//!   contacts open for 71 ms when the stand-up is stopped at speed), kept to show the
//!   difference (docs/FAULTS.md).
//!
//! Allocation-free: a [`BrakePlan`] is a few fixed arrays, latched once per safe-mode entry.

use super::support::WheelBounds;
use aerobot_sim::NU;

/// Which braking law safe mode applies (`aerobot-physics --safe-stop`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SafeStop {
    /// Decelerate every joint from its current velocity along one smooth reference, then hold
    /// (the default).
    #[default]
    Ramp,
    /// Brake every joint at the position of the safe-mode entry (the brake before 2026-12-17).
    Lock,
}

/// Settings of the [`SafeStop::Ramp`] stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RampStop {
    /// Largest deceleration of each joint's reference, actuated order (rad/s²).
    pub max_decel: [f64; NU],
    /// Shortest stop time `T_min` (s): a robot at rest settles on the brake over it.
    pub min_time_s: f64,
    /// Longest stop time `T_max` (s): a joint faster than its `a_max` allows is stopped over
    /// `T_max` at a higher deceleration (the effort limit bounds its torque).
    pub max_time_s: f64,
    /// The drive wheel (actuated index 0) is damped toward its reference velocity only, with
    /// [`Self::wheel_damping`] and no spring or preload: a pushed robot rolls under the push,
    /// damped, as the controller's push response lets it (a wheel held in place, or damped
    /// with the joints' brake damping of 30 N m s/rad — 3000 N s/m at the 0.1 m radius —
    /// lifted the wheel under a 300 N push toward the castor, measured). Default true.
    pub damped_wheel: bool,
    /// The damped wheel's damping (N m s / rad): 4 is 400 N s/m at the ground (0.1 m radius),
    /// which stops the 47 kg robot's rolling with a time constant of about 0.12 s. Measured
    /// (docs/FAULTS.md): with 1 the base rolled back under a stop 0.45 s into the stand-up and
    /// the castor lifted; with the joints' 30 the wheel lifted under the push toward the castor.
    pub wheel_damping: f64,
    /// The damped wheel's torque is kept within the bounds that keep each contact's normal
    /// force at or above [`Self::min_normal_force`] ([`super::support`]): braking a roll at
    /// the deceleration the ZMP allows, driving with a push that unloads a contact. Default
    /// true; false is the stop before 2026-12-17 (the wheel damped only, which lifted the
    /// castor for 0.98 s under a push toward the wheel, docs/FAULTS.md).
    pub balance_wheel: bool,
    /// The normal force [`Self::balance_wheel`] keeps at each contact (N). Default 25 N, as the
    /// controller's push response (`BalanceSettings::min_normal_force`): standing, the castor
    /// carries 80 N, so the braking may use about two thirds of its load.
    pub min_normal_force: f64,
    /// ... and at or below this multiple of its static load at the measured pose. Default 1.2:
    /// issue 17's 1.5 is against the load at rest at the end, and after a stop at the
    /// sit-down's peak speed the castor's static load falls by ~20 % while the robot settles
    /// (measured: with 1.4 the castor peaked at 1.76× its load at the end).
    pub max_load_ratio: f64,
    /// ... but the ceiling never keeps the wheel from braking a roll at this deceleration
    /// (m/s²). Default 0.3: after a push toward the castor the robot stands on a deflected
    /// castor arm, whose static load (45 N) left the ceiling no room to brake: it rolled back at
    /// 0.4–0.5 m/s for 2 s (measured).
    pub min_brake_decel: f64,
    /// With [`Self::balance_wheel`], the stop is over only once the wheel has come to rest,
    /// below this speed (rad/s; 0.1 rad/s is 1 cm/s at the 0.1 m radius), so that a command
    /// takes over a robot at rest, not one still rolling (whose braking by a restarted
    /// controller's hold lifted the castor, measured). Default 0.1.
    pub wheel_rest_speed: f64,
    /// ... or once this long has passed since the entry (s), whatever the wheel does (a robot
    /// pushed on and on, a slope). Default 3 s: a 300 N × 0.1 s push leaves the standing robot
    /// rolling at about 0.6 m/s, which the castor's load lets it brake in about 1.5 s.
    pub max_roll_time_s: f64,
    /// A robot whose COM sinks at entry (`ż < 0`, from the drivers' model at the measured
    /// `q`, `v`) is stopped over at least `1.5 |ż| / max_sink_decel`: the stop's vertical
    /// deceleration of the COM, peak `1.5 |ż| / T`, is what loads the contacts beyond the weight
    /// (m/s²). Default 1.5 (0.15 g). Rising and level COMs keep the joints' time: stopping a rise
    /// unloads the contacts, and a longer stop carries the robot further along (measured: the
    /// stand-up stopped over 0.59 s lifted the castor).
    pub max_sink_decel: f64,
    /// The longest stop of a sinking COM (s). Default 0.5.
    pub max_sink_time_s: f64,
    /// The stop holds the robot at standstill for at least this long after its reference has
    /// come to rest (s) before a command may take over (SS2's standstill). Default 0.1, about
    /// two time constants (53 ms) of the slow damper's 3 Hz low-pass
    /// ([`super::core::SafeModeConfig::SLOW_DAMPING_HZ`]): the controller takes over a robot the
    /// brake has held at rest, and every stop lasts at least `min_time_s` + 0.1 s (before, a
    /// stop at rest ended with the outage, 85 ticks after an estimator restart on a quiet
    /// machine).
    pub standstill_s: f64,
    /// A stop entered at rest moves the joints' preload from the held command's torques to
    /// the model's static equilibrium at the measured pose
    /// ([`super::support::SupportModel::static_torques`], with the inertia of the base's
    /// horizontal acceleration from the measured wheel force): once the reference is at rest,
    /// over [`Self::static_preload_time_s`], `τ_pre = τ_held + (1 − φ((t − T)/T_pre))
    /// (τ_static − τ_held)`. Entered at rest, what the held torques carry beyond the statics is
    /// an external load, a push, that ends; held on after it, the difference bends each joint
    /// by `Δτ / K` away from the stop's pose (measured, 2026-12-17: 0.036 rad on the stabiliser
    /// after a 300 N push toward the castor, the robot then rested leaning forward, the castor
    /// at 36 N instead of 80 N). Default true; the joints of a moving stop keep the held
    /// torques (measured with the static preload blended in there from the entry: the castor
    /// peaked at up to 1.96× its load at rest after a stop at the stand-up's peak speed, 1.57×
    /// in the sit-down), and so do held torques within [`Self::static_preload_min_bend`] of
    /// the statics.
    pub static_preload: bool,
    /// The time `T_pre` over which the preload moves (s). Default 1 (with 0.3 the braking of
    /// the backward roll after the push toward the castor peaked at 1.46× the castor's load at
    /// rest, with 0.5 and 1 at 1.42× and 1.41×, all beginning at `T`; measured).
    pub static_preload_time_s: f64,
    /// A stop counts as entered at rest if every joint but the wheel is slower than this at
    /// entry (rad/s). Default 0.5 (the stand-up's and sit-down's peaks: 6.9 rad/s, the thigh
    /// 3.1).
    pub static_preload_max_speed: f64,
    /// ... and only if the held torques at entry would bend a joint by at least this much
    /// away from the static equilibrium at the entry pose, `max |τ_held − τ_static| / K`
    /// (rad): held torques that are the statics up to the model's error and the sensors'
    /// noise stay the preload. Default 0.01 (measured at entry: 0.0006–0.003 rad for the
    /// robots at rest of `services/physics/tests/safe_stop_plant.rs`, where moving their
    /// preload raised the realistic plant's joint speed at the end from 0.012 to 0.019 rad/s
    /// with 2 ms more actuator delay; mid-push, the stabiliser's ~90 N m is 0.036 rad).
    pub static_preload_min_bend: f64,
}

impl RampStop {
    /// Deceleration bounds for the shipped URDF (wheel, stabiliser, thigh, torso, shoulders).
    /// The thigh, whose rotation lifts the torso (most of the mass, ~0.4 m away), is the one
    /// that matters: 20 rad/s² stops its stand-up peak speed (3.1 rad/s, measured) in 0.24 s,
    /// 0.37 rad past the pose of the entry: a longer stop carries the robot so far along its
    /// motion that it leaves its balance (measured with 8 rad/s²: 0.59 s, the castor lifted),
    /// a shorter one throws the torso's momentum into the contacts. The stabiliser and torso
    /// get the same bound; the wheel (radius 0.1 m) and the light arms (4 rad/s at the
    /// stand-up's peak) may stop faster.
    pub const MAX_DECEL: [f64; NU] = [40.0, 20.0, 20.0, 20.0, 40.0, 40.0];
}

impl Default for RampStop {
    fn default() -> Self {
        RampStop {
            max_decel: Self::MAX_DECEL,
            min_time_s: 0.05,
            max_time_s: 0.3,
            damped_wheel: true,
            wheel_damping: 4.0,
            balance_wheel: true,
            min_normal_force: 25.0,
            max_load_ratio: 1.2,
            min_brake_decel: 0.3,
            wheel_rest_speed: 0.1,
            max_roll_time_s: 3.0,
            max_sink_decel: 1.5,
            max_sink_time_s: 0.5,
            standstill_s: 0.1,
            static_preload: true,
            static_preload_time_s: 1.0,
            static_preload_max_speed: 0.5,
            static_preload_min_bend: 0.01,
        }
    }
}

/// Brake spring and damper, actuated order, and the lock brake's engagement ramp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeGains {
    /// Stiffness `K` (N m / rad).
    pub stiffness: [f64; NU],
    /// Damping `D` (N m s / rad) on the measured velocity.
    pub damping: [f64; NU],
    /// [`SafeStop::Ramp`]: damping `D_slow` (N m s / rad) on the low-passed velocity (see
    /// [`BrakePlan::torque`]); the lock brake ignores it.
    pub slow_damping: [f64; NU],
    /// [`SafeStop::Lock`]: ticks over which `K` and `D` engage (≥ 1).
    pub ramp_ticks: u64,
}

/// The stop latched at a safe-mode entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakePlan {
    /// The law.
    pub stop: SafeStop,
    /// Joint positions at entry (actuated order, rad): `q_lock` of [`SafeStop::Lock`], `q₀` of
    /// the ramp.
    pub q0: [f64; NU],
    /// Joint velocities at entry (rad/s); zero for [`SafeStop::Lock`].
    pub v0: [f64; NU],
    /// The held command's torques at entry: the preload (N m; see
    /// [`RampStop::static_preload`]).
    pub tau_held: [f64; NU],
    /// Common stop time `T` (s); 0 for [`SafeStop::Lock`].
    pub stop_time_s: f64,
    /// [`RampStop::standstill_s`]: the hold at rest after `T` before the stop may end (s); 0
    /// for [`SafeStop::Lock`].
    pub standstill_s: f64,
    /// [`RampStop::damped_wheel`]'s damping (N m s / rad); `None`: the wheel is braked like
    /// the other joints ([`SafeStop::Lock`]).
    pub wheel_damping: Option<f64>,
    /// [`RampStop::balance_wheel`]: the wheel's rest speed (rad/s) and the longest stop (s)
    /// that end the stop; `None`: the stop ends with its reference.
    pub wheel_rest: Option<(f64, f64)>,
    /// [`RampStop::static_preload`]: the time (s) over which the preload moves to the static
    /// torques once the reference is at rest; `None`: the held torques stay the preload (a
    /// moving entry, [`SafeStop::Lock`]).
    pub static_preload_s: Option<f64>,
}

/// `φ(σ) = 1 − 3σ² + 2σ³` on `[0, 1]`, 0 beyond, and its integral `σ − σ³ + σ⁴/2` (½ beyond 1).
fn profile(sigma: f64) -> (f64, f64) {
    let s = sigma.clamp(0.0, 1.0);
    let phi = 1.0 - s * s * (3.0 - 2.0 * s);
    let integral = s - s * s * s + 0.5 * s * s * s * s;
    (phi, integral)
}

/// The drivers' first-order low-pass of the joint velocities (actuated order), for the ramp's
/// slow damping: `y ← y + a (v − y)`, `a = 1 − exp(−2π f_c dt)`. Allocation-free, `Copy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass {
    /// The filtered velocity (rad/s).
    pub value: [f64; NU],
}

impl LowPass {
    /// Starts at `v` (no step at the safe-mode entry); non-finite entries start at 0.
    pub fn start(v: &[f64; NU]) -> LowPass {
        LowPass {
            value: v.map(|x| if x.is_finite() { x } else { 0.0 }),
        }
    }

    /// One tick of `dt_s` with corner `cutoff_hz`: the filter moves toward `v` (a non-finite
    /// sample leaves its entry unchanged; a non-positive or non-finite corner freezes it).
    pub fn update(&mut self, v: &[f64; NU], cutoff_hz: f64, dt_s: f64) {
        let a = 1.0 - (-std::f64::consts::TAU * cutoff_hz * dt_s).exp();
        if !(a.is_finite() && a > 0.0) {
            return;
        }
        let a = a.min(1.0);
        for (y, x) in self.value.iter_mut().zip(v) {
            if x.is_finite() {
                *y += a * (x - *y);
            }
        }
    }
}

impl BrakePlan {
    /// Latches the stop at entry: joint positions `q`, velocities `v` (actuated order), the
    /// held torques, the COM's vertical velocity `com_vz` (m/s). The ramp's `T` comes from the
    /// fastest joint relative to its bound, and for a sinking COM from its velocity
    /// ([`RampStop::max_sink_decel`]).
    pub fn start(
        stop: SafeStop,
        ramp: &RampStop,
        q: [f64; NU],
        v: [f64; NU],
        tau_held: [f64; NU],
        com_vz: f64,
    ) -> BrakePlan {
        match stop {
            SafeStop::Lock => BrakePlan {
                stop,
                q0: q,
                v0: [0.0; NU],
                tau_held,
                stop_time_s: 0.0,
                standstill_s: 0.0,
                wheel_damping: None,
                wheel_rest: None,
                static_preload_s: None,
            },
            SafeStop::Ramp => {
                let mut t = ramp.min_time_s;
                for (vk, a_max) in v.iter().zip(&ramp.max_decel) {
                    // A non-finite velocity or bound gives no time: the limits below hold.
                    let need = 1.5 * vk.abs() / a_max;
                    if need.is_finite() {
                        t = t.max(need);
                    }
                }
                let mut t = t.min(ramp.max_time_s);
                let sink = 1.5 * (-com_vz) / ramp.max_sink_decel;
                if sink.is_finite() && sink > t {
                    t = sink.min(ramp.max_sink_time_s.max(ramp.max_time_s));
                }
                let t = t.max(f64::MIN_POSITIVE);
                let standstill = if ramp.standstill_s.is_finite() {
                    ramp.standstill_s.max(0.0)
                } else {
                    0.0
                };
                BrakePlan {
                    stop,
                    q0: q,
                    v0: v.map(|x| if x.is_finite() { x } else { 0.0 }),
                    tau_held,
                    stop_time_s: t,
                    standstill_s: standstill,
                    wheel_damping: ramp.damped_wheel.then_some(ramp.wheel_damping),
                    wheel_rest: (ramp.damped_wheel && ramp.balance_wheel).then_some((
                        ramp.wheel_rest_speed,
                        ramp.max_roll_time_s.max(t + standstill),
                    )),
                    // A NaN velocity is not at rest.
                    static_preload_s: (ramp.static_preload
                        && v[1..]
                            .iter()
                            .all(|x| x.abs() < ramp.static_preload_max_speed))
                    .then(|| {
                        if ramp.static_preload_time_s.is_finite() {
                            ramp.static_preload_time_s.max(0.0)
                        } else {
                            ramp.min_time_s
                        }
                    }),
                }
            }
        }
    }

    /// The reference at `t` s after entry: `(q_ref, v_ref)` (for [`SafeStop::Lock`], the lock
    /// pose and zero).
    pub fn reference(&self, t: f64) -> ([f64; NU], [f64; NU]) {
        if self.stop == SafeStop::Lock {
            return (self.q0, [0.0; NU]);
        }
        let big_t = self.stop_time_s;
        let (phi, integral) = profile(t / big_t);
        let mut q = [0.0; NU];
        let mut v = [0.0; NU];
        for k in 0..NU {
            q[k] = self.q0[k] + self.v0[k] * big_t * integral;
            v[k] = self.v0[k] * phi;
        }
        (q, v)
    }

    /// Whether the stop is over after `steps` safe-mode steps of `dt_s` with the wheel turning
    /// at `wheel_v` (rad/s, measured): the ramp's reference has come to rest and been held
    /// there for the standstill time (`(steps − 1) dt ≥ T + standstill`) and, with a balancing
    /// wheel, the wheel too (`|wheel_v|` below its rest speed, or
    /// the longest stop is over); the lock brake is over at once (a command ends it whenever
    /// it comes).
    pub fn finished(&self, steps: u64, dt_s: f64, wheel_v: f64) -> bool {
        let t = steps.saturating_sub(1) as f64 * dt_s;
        match self.stop {
            SafeStop::Lock => true,
            SafeStop::Ramp => {
                t >= self.stop_time_s + self.standstill_s
                    && self
                        .wheel_rest
                        .is_none_or(|(rest, longest)| wheel_v.abs() < rest || t >= longest)
            }
        }
    }

    /// How far the held torques would bend the joints (not the wheel) away from the static
    /// torques `tau_static` on the springs `stiffness`: `max_k |τ_held,k − τ_static,k| / K_k`
    /// (rad; NaN if a value is not finite or a spring not positive).
    pub fn preload_bend(&self, tau_static: &[f64; NU], stiffness: &[f64; NU]) -> f64 {
        let mut bend: f64 = 0.0;
        for k in 1..NU {
            let b = (self.tau_held[k] - tau_static[k]).abs() / stiffness[k];
            if !(b.is_finite() && stiffness[k] > 0.0) {
                return f64::NAN;
            }
            bend = bend.max(b);
        }
        bend
    }

    /// [`Self::torque`] with the model's static-equilibrium torques at the measured pose,
    /// `tau_static` ([`RampStop::static_preload`]; `None`: not known, the held torques stay
    /// the preload). With [`Self::static_preload_s`], the preload of every joint but the wheel
    /// moves from `τ_held` to `tau_static` after the reference has come to rest; without it,
    /// or for the lock brake, this is [`Self::torque`].
    #[allow(clippy::too_many_arguments)]
    pub fn torque_with_preload(
        &self,
        step: u64,
        dt_s: f64,
        gains: &BrakeGains,
        effort: &[f64; NU],
        q: &[f64; NU],
        v: &[f64; NU],
        v_slow: &[f64; NU],
        wheel: Option<WheelBounds>,
        tau_static: Option<&[f64; NU]>,
    ) -> [f64; NU] {
        let mut plan = *self;
        if let (SafeStop::Ramp, Some(st), Some(blend)) =
            (self.stop, tau_static, self.static_preload_s)
        {
            let t = step.saturating_sub(1) as f64 * dt_s;
            let (phi, _) = profile((t - self.stop_time_s) / blend.max(f64::MIN_POSITIVE));
            let b = 1.0 - phi;
            // Not the wheel (index 0): it has no preload.
            for ((pre, held), s) in plan.tau_held.iter_mut().zip(&self.tau_held).zip(st).skip(1) {
                if s.is_finite() {
                    *pre = held + b * (s - held);
                }
            }
        }
        plan.torque(step, dt_s, gains, effort, q, v, v_slow, wheel)
    }

    /// The torque of safe-mode step `step` (1 at entry) of period `dt_s`, with the joints at
    /// `q`, `v` (actuated order) and `v_slow`, the velocity low-passed by the drivers
    /// ([`LowPass`]). `wheel`: the balancing wheel's torque bounds ([`super::support`]),
    /// applied to the damped wheel of a ramp stop with [`RampStop::balance_wheel`] (`None`: no
    /// bounds, e.g. a contact is open).
    ///
    /// The ramp's joints: `τ = τ_held + K (q_ref − q) + D (v_ref − q̇) + D_slow (v_ref − q̇_slow)`.
    /// Below the filter's corner the damping is `D + D_slow`; above it `D_slow` acts like a
    /// spring (`D_slow ω_f`), and only `D` damps: the loop's crossover, `≈ D / J` on the
    /// lightest joint load, stays low enough for the phase margin a few milliseconds of
    /// sensor and actuator delay take ([`super::core::SafeModeConfig::DAMPING`]).
    #[allow(clippy::too_many_arguments)]
    pub fn torque(
        &self,
        step: u64,
        dt_s: f64,
        gains: &BrakeGains,
        effort: &[f64; NU],
        q: &[f64; NU],
        v: &[f64; NU],
        v_slow: &[f64; NU],
        wheel: Option<WheelBounds>,
    ) -> [f64; NU] {
        let (w, t) = match self.stop {
            SafeStop::Lock => ((step as f64 / gains.ramp_ticks.max(1) as f64).min(1.0), 0.0),
            // The reference starts at the entry state: full gains at once, no torque step.
            SafeStop::Ramp => (1.0, step.saturating_sub(1) as f64 * dt_s),
        };
        let (q_ref, v_ref) = self.reference(t);
        let mut tau = [0.0; NU];
        for k in 0..NU {
            tau[k] = match self.wheel_damping {
                Some(d) if k == 0 => {
                    let damper = d * (v_ref[k] - v[k]);
                    match wheel {
                        // Never panics: a malformed pair yields its upper bound.
                        Some(b) if self.wheel_rest.is_some() => damper.max(b.lower).min(b.upper),
                        _ => damper,
                    }
                }
                _ => {
                    let mut damper = gains.damping[k] * (v_ref[k] - v[k]);
                    if self.stop == SafeStop::Ramp {
                        damper += gains.slow_damping[k] * (v_ref[k] - v_slow[k]);
                    }
                    self.tau_held[k] + w * (gains.stiffness[k] * (q_ref[k] - q[k]) + damper)
                }
            }
            .clamp(-effort[k], effort[k]);
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAINS: BrakeGains = BrakeGains {
        stiffness: [600.0, 2500.0, 2500.0, 1200.0, 150.0, 150.0],
        damping: [30.0, 150.0, 150.0, 70.0, 6.0, 6.0],
        slow_damping: [0.0; NU],
        ramp_ticks: 20,
    };
    const EFFORT: [f64; NU] = [60.0, 150.0, 250.0, 150.0, 30.0, 30.0];

    fn moving() -> ([f64; NU], [f64; NU], [f64; NU]) {
        (
            [0.1, -0.2, -1.0, 0.5, 0.0, 0.0],
            [2.0, 0.3, 1.2, -0.6, 0.1, -0.1],
            [1.0, 40.0, -120.0, 30.0, 2.0, 2.0],
        )
    }

    #[test]
    fn the_stop_time_is_set_by_the_joint_slowest_to_stop_within_its_bound() {
        let (q, v, tau) = moving();
        let ramp = RampStop::default();
        let plan = BrakePlan::start(SafeStop::Ramp, &ramp, q, v, tau, 0.0);
        // The thigh: 1.5 · 1.2 / 20 = 0.09 s (the wheel needs 1.5 · 2 / 40 = 0.075 s).
        assert!(
            (plan.stop_time_s - 0.09).abs() < 1e-12,
            "{}",
            plan.stop_time_s
        );
        // Over after T and the standstill hold (0.1 s).
        assert!(!plan.finished(190, 1e-3, 0.0) && plan.finished(192, 1e-3, 0.0));
        let lock = BrakePlan::start(SafeStop::Lock, &ramp, q, v, tau, 0.0);
        assert!(
            lock.finished(1, 1e-3, 5.0),
            "a command ends the lock brake at once"
        );
        // At rest the shortest time; a runaway joint at most the longest.
        let rest = BrakePlan::start(SafeStop::Ramp, &ramp, q, [0.0; NU], tau, 0.0);
        assert_eq!(rest.stop_time_s, ramp.min_time_s);
        let fast = BrakePlan::start(
            SafeStop::Ramp,
            &ramp,
            q,
            [0.0, 0.0, 100.0, 0.0, 0.0, 0.0],
            tau,
            0.0,
        );
        assert_eq!(fast.stop_time_s, ramp.max_time_s);
        let nan = BrakePlan::start(SafeStop::Ramp, &ramp, q, [f64::NAN; NU], tau, 0.0);
        assert_eq!(nan.stop_time_s, ramp.min_time_s);
        assert_eq!(nan.v0, [0.0; NU]);
    }

    #[test]
    fn a_sinking_com_is_stopped_over_a_longer_time_a_rising_one_is_not() {
        let (q, v, tau) = moving();
        let ramp = RampStop::default();
        // The joints alone need 0.09 s (the thigh).
        let rising = BrakePlan::start(SafeStop::Ramp, &ramp, q, v, tau, 0.45);
        assert!((rising.stop_time_s - 0.09).abs() < 1e-12);
        // Sinking at 0.45 m/s: 1.5 · 0.45 / 1.5 m/s² = 0.45 s, so the COM's deceleration stays
        // within 1.5 m/s².
        let sinking = BrakePlan::start(SafeStop::Ramp, &ramp, q, v, tau, -0.45);
        assert!(
            (sinking.stop_time_s - 0.45).abs() < 1e-12,
            "{}",
            sinking.stop_time_s
        );
        // At most the sinking stop's longest time; a NaN velocity changes nothing.
        let fast = BrakePlan::start(SafeStop::Ramp, &ramp, q, v, tau, -5.0);
        assert_eq!(fast.stop_time_s, ramp.max_sink_time_s);
        let nan = BrakePlan::start(SafeStop::Ramp, &ramp, q, v, tau, f64::NAN);
        assert_eq!(nan.stop_time_s, rising.stop_time_s);
    }

    #[test]
    fn the_reference_decelerates_within_the_bound_and_ends_at_rest() {
        let (q, v, tau) = moving();
        let ramp = RampStop::default();
        let plan = BrakePlan::start(SafeStop::Ramp, &ramp, q, v, tau, 0.0);
        let big_t = plan.stop_time_s;
        // Starts at the entry state.
        let (q_ref, v_ref) = plan.reference(0.0);
        assert_eq!((q_ref, v_ref), (q, v));
        // The deceleration (finite differences of v_ref) stays within each joint's bound and
        // never reverses the motion; position and velocity agree (q_ref' = v_ref).
        let h = 1e-4;
        let mut t = 0.0;
        while t < big_t + 0.1 {
            let (q1, v1) = plan.reference(t);
            let (q2, v2) = plan.reference(t + h);
            for k in 0..NU {
                let a = (v2[k] - v1[k]) / h;
                assert!(
                    a.abs() <= ramp.max_decel[k] * (1.0 + 1e-3),
                    "joint {k} at {t}: {a}"
                );
                assert!(v1[k] * v[k] >= 0.0, "joint {k} reverses at {t}");
                let dq = (q2[k] - q1[k]) / h;
                assert!(
                    (dq - 0.5 * (v1[k] + v2[k])).abs() < 1e-5,
                    "joint {k} at {t}"
                );
            }
            t += h * 37.0;
        }
        // At rest after T, at q0 + v0 T / 2, and held there.
        for t in [big_t, big_t + 1.0] {
            let (q_end, v_end) = plan.reference(t);
            for k in 0..NU {
                assert_eq!(v_end[k], 0.0);
                assert!((q_end[k] - (q[k] + 0.5 * v[k] * big_t)).abs() < 1e-12);
            }
        }
        // The thigh's peak deceleration is its bound: 1.5 v0 / T at T/2.
        let (_, va) = plan.reference(0.5 * big_t - h);
        let (_, vb) = plan.reference(0.5 * big_t + h);
        let a = (vb[2] - va[2]) / (2.0 * h);
        assert!((a + ramp.max_decel[2]).abs() < 1e-3, "{a}");
    }

    #[test]
    fn the_ramp_torque_starts_at_the_held_torque_and_tracks_the_reference() {
        let (q, v, tau) = moving();
        let plan = BrakePlan::start(SafeStop::Ramp, &RampStop::default(), q, v, tau, 0.0);
        // Entry: on the reference, the held torque exactly (no step), the wheel damped only.
        let entry = plan.torque(1, 1e-3, &GAINS, &EFFORT, &q, &v, &v, None);
        assert_eq!(entry[0], 0.0);
        assert_eq!(entry[1..], tau[1..]);
        // A joint that lags the reference is pushed on, one that leads is held back.
        let t = 0.1;
        let (q_ref, v_ref) = plan.reference(t);
        let step = 1 + (t / 1e-3).round() as u64;
        let mut q_lag = q_ref;
        q_lag[2] -= 0.01;
        let tau_lag = plan.torque(step, 1e-3, &GAINS, &EFFORT, &q_lag, &v_ref, &v_ref, None);
        assert!((tau_lag[2] - (tau[2] + GAINS.stiffness[2] * 0.01)).abs() < 1e-9);
        assert!(
            (tau_lag[1] - tau[1]).abs() < 1e-9,
            "on its reference: the preload"
        );
        // The wheel: damping toward v_ref, no spring, no preload.
        let mut v_fast = v_ref;
        v_fast[0] += 1.0;
        let tau_wheel = plan.torque(step, 1e-3, &GAINS, &EFFORT, &q_lag, &v_fast, &v_fast, None);
        assert!(
            (tau_wheel[0] + RampStop::default().wheel_damping).abs() < 1e-9,
            "{}",
            tau_wheel[0]
        );
        // Never beyond the effort limit.
        let far = [10.0; NU];
        let tau_far = plan.torque(
            step, 1e-3, &GAINS, &EFFORT, &far, &[0.0; NU], &[0.0; NU], None,
        );
        for k in 1..NU {
            assert_eq!(tau_far[k], -EFFORT[k], "joint {k}");
        }
    }

    #[test]
    fn the_balancing_wheel_stays_within_its_bounds_and_ends_the_stop_at_rest() {
        let (q, v, tau) = moving();
        let ramp = RampStop::default();
        let plan = BrakePlan::start(SafeStop::Ramp, &ramp, q, v, tau, 0.0);
        let bounds = WheelBounds {
            lower: -1.5,
            upper: 0.5,
        };
        // Rolling fast forward: the damper wants a large braking torque, the bound caps it.
        let mut fast = v;
        fast[0] = 6.0;
        let got = plan.torque(10, 1e-3, &GAINS, &EFFORT, &q, &fast, &fast, Some(bounds));
        assert_eq!(got[0], -1.5);
        let unbounded = plan.torque(10, 1e-3, &GAINS, &EFFORT, &q, &fast, &fast, None);
        assert!(unbounded[0] < -10.0, "{}", unbounded[0]);
        // The other joints do not see the wheel's bounds.
        assert_eq!(got[1..], unbounded[1..]);
        // A bound above zero drives the wheel even where the damper would brake (a push
        // that unloads the castor).
        let push = WheelBounds {
            lower: 2.0,
            upper: 9.0,
        };
        assert_eq!(
            plan.torque(10, 1e-3, &GAINS, &EFFORT, &q, &fast, &fast, Some(push))[0],
            2.0
        );
        // The stop is over when the reference is at rest *and* the wheel is.
        let t_end = ((plan.stop_time_s + plan.standstill_s) / 1e-3).ceil() as u64 + 2;
        assert!(!plan.finished(t_end, 1e-3, 1.0));
        assert!(plan.finished(t_end, 1e-3, 0.05));
        assert!(!plan.finished(t_end / 2, 1e-3, 0.0));
        // ... or when the longest stop has passed, rolling or not.
        let longest = (ramp.max_roll_time_s / 1e-3) as u64 + 2;
        assert!(plan.finished(longest, 1e-3, 1.0));
        // Without the balance law: the reference alone, the damper unbounded.
        let old = RampStop {
            balance_wheel: false,
            ..ramp
        };
        let plan = BrakePlan::start(SafeStop::Ramp, &old, q, v, tau, 0.0);
        assert!(plan.finished(t_end, 1e-3, 1.0));
        let got = plan.torque(10, 1e-3, &GAINS, &EFFORT, &q, &fast, &fast, Some(bounds));
        assert_eq!(got[0], unbounded[0]);
    }

    #[test]
    fn the_slow_damping_acts_on_the_low_passed_velocity() {
        let (q, v, tau) = moving();
        let plan = BrakePlan::start(SafeStop::Ramp, &RampStop::default(), q, v, tau, 0.0);
        let gains = BrakeGains {
            slow_damping: [0.0, 100.0, 100.0, 0.0, 0.0, 0.0],
            ..GAINS
        };
        // On the reference at entry: the held torque, with or without the slow damper.
        let entry = plan.torque(1, 1e-3, &gains, &EFFORT, &q, &v, &v, None);
        assert_eq!(entry[1..], tau[1..]);
        // A velocity step the filter has not followed yet is damped by D only; once it has
        // followed it, by D + D_slow.
        let (q_ref, v_ref) = plan.reference(0.0);
        let mut v_fast = v_ref;
        v_fast[2] += 0.1;
        let fresh = plan.torque(1, 1e-3, &gains, &EFFORT, &q_ref, &v_fast, &v_ref, None);
        assert!(
            (fresh[2] - (tau[2] - 150.0 * 0.1)).abs() < 1e-9,
            "{}",
            fresh[2]
        );
        let settled = plan.torque(1, 1e-3, &gains, &EFFORT, &q_ref, &v_fast, &v_fast, None);
        assert!(
            (settled[2] - (tau[2] - 250.0 * 0.1)).abs() < 1e-9,
            "{}",
            settled[2]
        );
        // The lock brake ignores it.
        let lock = BrakePlan::start(SafeStop::Lock, &RampStop::default(), q, v, tau, 0.0);
        let a = lock.torque(30, 1e-3, &gains, &EFFORT, &q, &v_fast, &v_ref, None);
        let b = lock.torque(30, 1e-3, &GAINS, &EFFORT, &q, &v_fast, &v_ref, None);
        assert_eq!(a, b);
    }

    #[test]
    fn the_low_pass_follows_a_step_with_its_time_constant() {
        let mut f = LowPass::start(&[0.0, 1.0, f64::NAN, 0.0, 0.0, 0.0]);
        assert_eq!(f.value[2], 0.0, "a NaN entry starts at 0");
        let step = [1.0; NU];
        // 5 Hz: a time constant of 1 / (2π 5) = 31.8 ms; after it, 1 − 1/e of the step.
        for _ in 0..32 {
            f.update(&step, 5.0, 1e-3);
        }
        assert!(
            (f.value[0] - (1.0 - (-32.0f64 / 31.83).exp())).abs() < 1e-3,
            "{:?}",
            f.value
        );
        assert_eq!(f.value[1], 1.0);
        // A NaN sample or a bad corner changes nothing.
        let before = f;
        f.update(&[f64::NAN; NU], 5.0, 1e-3);
        f.update(&step, f64::NAN, 1e-3);
        f.update(&step, -1.0, 1e-3);
        assert_eq!(f, before);
    }

    #[test]
    fn a_stop_entered_at_rest_moves_its_preload_to_the_static_torques_once_at_rest() {
        let (q, _, tau) = moving();
        let ramp = RampStop::default();
        let still = [0.0, 0.01, -0.02, 0.0, 0.0, 0.0];
        let plan = BrakePlan::start(SafeStop::Ramp, &ramp, q, still, tau, 0.0);
        assert_eq!(plan.static_preload_s, Some(ramp.static_preload_time_s));
        let st = [5.0, 10.0, -100.0, 20.0, 1.0, 1.0];
        let at = |t: f64| {
            let step = 1 + (t / 1e-3).round() as u64;
            let (q_ref, v_ref) = plan.reference(step.saturating_sub(1) as f64 * 1e-3);
            plan.torque_with_preload(
                step,
                1e-3,
                &GAINS,
                &EFFORT,
                &q_ref,
                &v_ref,
                &v_ref,
                None,
                Some(&st),
            )
        };
        // On the reference: the held torques until the reference is at rest, the static ones
        // after the preload time, the wheel untouched (damped only).
        let big_t = plan.stop_time_s;
        assert_eq!(at(0.0)[1..], tau[1..]);
        assert_eq!(at(big_t)[1..], tau[1..]);
        let end = at(big_t + ramp.static_preload_time_s);
        assert_eq!(end[0], 0.0);
        for k in 1..NU {
            assert!((end[k] - st[k]).abs() < 1e-9, "joint {k}: {}", end[k]);
        }
        let mid = at(big_t + 0.5 * ramp.static_preload_time_s);
        assert!((mid[2] - 0.5 * (tau[2] + st[2])).abs() < 1e-9, "{}", mid[2]);
        // The bend of the held torques on the springs: the stabiliser's 30 N m on 2500 N m/rad.
        let bend = plan.preload_bend(&st, &GAINS.stiffness);
        assert!((bend - 30.0 / 2500.0).abs() < 1e-12, "{bend}");
        assert!(
            plan.preload_bend(&[f64::NAN; NU], &GAINS.stiffness)
                .is_nan()
        );
        // Without static torques, the held ones.
        let (q_ref, v_ref) = plan.reference(10.0);
        let none = plan.torque_with_preload(
            5000, 1e-3, &GAINS, &EFFORT, &q_ref, &v_ref, &v_ref, None, None,
        );
        assert_eq!(none[1..], tau[1..]);
        // A moving entry, the lock brake, or the option off keep the held torques.
        let (_, v, _) = moving();
        let moving = BrakePlan::start(SafeStop::Ramp, &ramp, q, v, tau, 0.0);
        let lock = BrakePlan::start(SafeStop::Lock, &ramp, q, still, tau, 0.0);
        let off = RampStop {
            static_preload: false,
            ..ramp
        };
        let off = BrakePlan::start(SafeStop::Ramp, &off, q, still, tau, 0.0);
        let nan = BrakePlan::start(SafeStop::Ramp, &ramp, q, [f64::NAN; NU], tau, 0.0);
        for p in [moving, lock, off, nan] {
            assert_eq!(p.static_preload_s, None);
        }
    }

    #[test]
    fn the_lock_brake_is_the_old_law() {
        let (q, v, tau) = moving();
        let plan = BrakePlan::start(SafeStop::Lock, &RampStop::default(), q, v, tau, 0.0);
        let q1 = [0.11, -0.21, -0.98, 0.49, 0.0, 0.01];
        for step in [1, 10, 20, 500] {
            let got = plan.torque(step, 1e-3, &GAINS, &EFFORT, &q1, &v, &v, None);
            let w = (step as f64 / 20.0).min(1.0);
            for k in 0..NU {
                let expected = (tau[k]
                    + w * (GAINS.stiffness[k] * (q[k] - q1[k]) - GAINS.damping[k] * v[k]))
                    .clamp(-EFFORT[k], EFFORT[k]);
                assert!((got[k] - expected).abs() < 1e-9, "step {step} joint {k}");
            }
        }
    }
}
