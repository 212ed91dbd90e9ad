//! `cargo run --release -p aerobot-tests --example push_probe -- METHOD PHASE FX DURATION [off|ff|on]`:
//! one in-process closed-loop run with a hip push, printing what the push did (a tool to
//! explore the push response quickly; the real experiments run the process set).
use aerobot_control::balance::BalanceSettings;
use aerobot_control::supervisor::SupervisorSettings;
use aerobot_planner::com_profile::ComProfileKind;
use aerobot_tests::{HipPush, LoopConfig, Method, closed_loop_with};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let method = match args.get(1).map(String::as_str).unwrap_or("to") {
        "to" => Method::To,
        "tsid-slow" => Method::Tsid(ComProfileKind::Slow),
        "tsid-fast" => Method::Tsid(ComProfileKind::Fast),
        "improved-slow" => Method::TsidImproved(ComProfileKind::Slow),
        "improved-fast" => Method::TsidImproved(ComProfileKind::Fast),
        m => panic!("unknown method {m}"),
    };
    let phase = args.get(2).map(String::as_str).unwrap_or("standing");
    let fx: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(300.0);
    let dur: f64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(0.1);
    let mut balance = match args.get(5).map(String::as_str).unwrap_or("on") {
        "off" => BalanceSettings::OFF,
        "ff" => BalanceSettings {
            compliance: false,
            ..BalanceSettings::ON
        },
        "comp" => BalanceSettings {
            feed_forward: false,
            ..BalanceSettings::ON
        },
        _ => BalanceSettings::ON,
    };
    if let Some(g) = args.get(6).and_then(|s| s.parse().ok()) {
        balance.brake_gain = g;
    }
    // stand at 0.5, sit at 4.0, 6.5 s (the experiments' schedule).
    let at = match phase {
        "standing" => 2.5,
        "stand-up" => 0.5 + 0.3,
        "sit-down" => 4.0 + 0.3,
        "sitting" => 0.3,
        p => p.parse().expect("phase or time"),
    };
    let mut settings = SupervisorSettings::default();
    settings.balance = balance;
    let cfg = LoopConfig {
        method,
        stand_at: Some(0.5),
        sit_at: Some(4.0),
        pushes: vec![HipPush {
            at,
            duration: dur,
            fx,
        }],
        duration: 6.5,
        settings,
    };
    let (ticks, _targets) = closed_loop_with(&cfg);
    let lost: Vec<_> = ticks
        .iter()
        .filter(|t| !t.in_contact && t.t > 0.01)
        .collect();
    let first_lost = lost.first().map(|t| t.t);
    let min_w = ticks
        .iter()
        .skip(10)
        .map(|t| t.lambda[0])
        .fold(f64::INFINITY, f64::min);
    let min_c = ticks
        .iter()
        .skip(10)
        .map(|t| t.lambda[2])
        .fold(f64::INFINITY, f64::min);
    let tilt = ticks
        .iter()
        .map(|t| (t.q[2] + t.q[5] + t.q[6]).abs())
        .fold(0.0, f64::max);
    let pitch = ticks.iter().map(|t| t.q[2].abs()).fold(0.0, f64::max);
    let i0 = ticks.iter().position(|t| t.t >= at).unwrap_or(0);
    let i1 = ticks.iter().position(|t| t.t >= at + dur).unwrap_or(0);
    let x0 = ticks[i0].q[0];
    // settle: last time |vx| > 0.05 before the next motion or end
    let window_end = if at < 4.0 { 4.0 } else { 6.5 };
    let settle = ticks
        .iter()
        .filter(|t| t.t > at && t.t < window_end && t.v[0].abs() > 0.05)
        .map(|t| t.t)
        .fold(at, f64::max);
    let peak_est = ticks[i0..(i1 + 30).min(ticks.len())]
        .iter()
        .map(|t| t.push_estimate[0])
        .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
    let delay = ticks[i0..]
        .iter()
        .position(|t| t.push_estimate[0].abs() >= 0.5 * fx.abs())
        .map(|k| k as f64);
    let xmax = ticks[i0..]
        .iter()
        .map(|t| (t.q[0] - x0).abs())
        .fold(0.0, f64::max);
    let end = ticks.last().expect("ticks");
    let standing = ticks
        .iter()
        .find(|t| t.t >= 3.95)
        .map_or(f64::NAN, |t| t.hip);
    let faults = ticks.iter().filter(|t| t.fault).count();
    let false_detect = ticks
        .iter()
        .filter(|t| {
            t.t < at && t.disturbance != aerobot_control::balance::DisturbancePhase::Nominal
        })
        .count();
    print!("hip@3.95 {standing:.3} faults {faults} early-detect {false_detect} | ");
    println!(
        "lost {} (first {:?}) min wheel {:.1} castor {:.1} tilt {:.2} pitch {:.2} | x rolled max {:.3} end {:.3} settle {:.2}s after push end | est peak {:.1} delay(50%) {:?} ms | end hip_z {:.3} phase {:?}",
        lost.len(),
        first_lost,
        min_w,
        min_c,
        tilt,
        pitch,
        xmax,
        ticks[(i0 + 1500).min(ticks.len() - 1)].q[0] - x0,
        settle - (at + dur),
        peak_est,
        delay,
        end.hip,
        end.disturbance
    );
    if let Ok(from) = std::env::var("TRACE") {
        let from: f64 = from.parse().unwrap_or(at - 0.02);
        let i = ticks.iter().position(|t| t.t >= from).unwrap_or(0);
        let step: usize = std::env::var("STEP")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(10);
        for t in ticks.iter().skip(i).step_by(step).take(200) {
            println!(
                "{:.3} x {:+.3} vx {:+.3} wN {:6.1} cN {:6.1} push {:6.1} est {:6.1} {:?} {:?} q_w {:.2} thigh {:.2} tilt {:.2} comx-x {:.3} pitch {:.2}",
                t.t,
                t.q[0],
                t.v[0],
                t.lambda[0],
                t.lambda[2],
                t.push[0],
                t.push_estimate[0],
                t.disturbance,
                t.mode,
                t.q[3],
                t.q[5],
                t.q[2] + t.q[5] + t.q[6],
                t.com[0] - t.q[0],
                t.q[2]
            );
        }
    }
}
