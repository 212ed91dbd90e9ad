//! The plant in the physics core: the actuators' delay shifts the applied torques by exactly N
//! ticks, the sample's `q` is the sensors' reading (quantised, delayed) while its `q_true` is the
//! truth, and a tick with every plant model on allocates nothing.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;

use aerobot_physics::PhysicsCore;
use aerobot_plant::{ActuatorSpec, Actuators, Plant};
use aerobot_sim::{SimConfig, Simulator};
use aerobot_test_support::alloc::{Counting, allocations};
use common::*;

#[global_allocator]
static GLOBAL: Counting = Counting;

const REALISTIC: &str = include_str!("../../../launch/plants/realistic.toml");

/// A core on `plant` at the sitting pose, 1 ms period.
fn plant_core(plant: &Plant) -> PhysicsCore {
    let (model, contacts) = aerobot();
    let p = plant.apply(&model, &contacts).unwrap();
    let (q, _) = sitting();
    let config = SimConfig {
        dissipation: p.dissipation,
        ..SimConfig::default()
    };
    let sim = Simulator::new(p.model, p.contacts, config, &q).unwrap();
    let mut core = PhysicsCore::new(sim, 1_000_000);
    core.set_actuators(Actuators::new(plant.actuators, 1e-3));
    let sensors = aerobot_physics::plant_sensors(plant, None, core.sim()).unwrap();
    core.set_sensors(sensors);
    core
}

/// The torques applied in each of `ticks` ticks, commanding the static torques plus a 5 N m
/// step on the thigh from tick 20 on.
fn applied(plant: &Plant, ticks: u64) -> Vec<[f64; 6]> {
    let (_, tau) = sitting();
    let mut core = plant_core(plant);
    let mut out = Vec::new();
    for k in 0..ticks {
        core.sensor_sample();
        core.sample_published();
        let mut cmd = tau;
        if k >= 20 {
            cmd[2] += 5.0;
        }
        core.offer_command(&command(k + 1, k + 1, cmd)).unwrap();
        core.step().unwrap();
        out.push(core.sim().last_output().tau_applied);
    }
    out
}

#[test]
fn the_actuator_delay_shifts_the_torques_by_exactly_n_ticks() {
    let lagged = ActuatorSpec {
        bandwidth_hz: Some(200.0),
        ..ActuatorSpec::default()
    };
    let plant = |delay_ticks| Plant {
        actuators: ActuatorSpec {
            delay_ticks,
            ..lagged
        },
        ..Plant::default()
    };
    let base = applied(&plant(0), 80);
    for n in [1usize, 3] {
        let delayed = applied(&plant(n), 80);
        assert!(
            delayed[..n].iter().all(|t| *t == [0.0; 6]),
            "{:?}",
            &delayed[..n]
        );
        assert_eq!(delayed[n..], base[..80 - n], "delay {n}");
    }
}

#[test]
fn a_tick_of_the_realistic_plant_does_not_allocate() {
    let plant = Plant::parse(REALISTIC, "realistic.toml").unwrap();
    let (_, tau) = sitting();
    let mut core = plant_core(&plant);
    let before = allocations();
    for k in 0..300u64 {
        let s = core.sensor_sample();
        core.sample_published();
        std::hint::black_box(s);
        if k % 9 != 8 {
            core.offer_command(&command(k + 1, k + 1, tau)).unwrap();
        }
        core.step().unwrap();
    }
    assert_eq!(allocations() - before, 0, "the plant's tick allocated");
}

#[test]
fn the_sample_shows_the_sensors_and_keeps_the_truth() {
    let plant = Plant::parse(
        "[sensors]\ncounts_per_rev = 4096\ndelay_ticks = 2\nv_noise = 0.01\n",
        "t",
    )
    .unwrap();
    let (_, tau) = sitting();
    let mut core = plant_core(&plant);
    let quantum = std::f64::consts::TAU / 4096.0;
    let mut truths = Vec::new();
    for k in 0..40u64 {
        let s = core.sensor_sample();
        core.sample_published();
        assert_eq!(s.q_true, *core.sim().q());
        assert_eq!(s.v_true, *core.sim().v());
        for j in 3..9 {
            let counts = s.q[j] / quantum;
            assert!(
                (counts - counts.round()).abs() < 1e-9,
                "q[{j}] = {}",
                s.q[j]
            );
        }
        // The base state is not measured by encoders: exact, but delayed like the joints.
        let delayed = truths.len().saturating_sub(2);
        let truth: &[f64; 9] = truths.get(delayed).unwrap_or(&s.q_true);
        assert_eq!(s.q[0..3], truth[0..3], "tick {k}");
        assert!(s.com_true[1] > 0.2 && s.zmp_true.is_finite() || k == 0);
        truths.push(s.q_true);
        core.offer_command(&command(k + 1, k + 1, tau)).unwrap();
        core.step().unwrap();
    }
}
