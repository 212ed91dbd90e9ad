//! The live view: `aerobot-launch run hold --realtime --live ADDR` on a free loopback port,
//! watched by a Foxglove WebSocket client spoken here over the `tungstenite` WebSocket
//! library: the protocol's JSON advertise/subscribe and its binary message frames, not the
//! SDK's server code. The SDK 0.30 server negotiates the subprotocol `foxglove.sdk.v1` (the
//! successor of `foxglove.websocket.v1`, same v1 messages).

use std::collections::BTreeMap;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::{Duration, Instant};

use aerobot_tests::launch_run;
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

const SUBPROTOCOL: &str = "foxglove.sdk.v1";

fn free_port() -> SocketAddr {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind");
    l.local_addr().expect("addr")
}

/// Connects, retrying while the recorder starts (it is the first process of the set).
fn connect(addr: SocketAddr, deadline: Instant) -> WebSocket<TcpStream> {
    loop {
        if let Ok(tcp) = TcpStream::connect(addr) {
            tcp.set_read_timeout(Some(Duration::from_secs(5))).ok();
            let mut req = format!("ws://{addr}/")
                .into_client_request()
                .expect("request");
            req.headers_mut().insert(
                "Sec-WebSocket-Protocol",
                SUBPROTOCOL.parse().expect("header"),
            );
            match tungstenite::client::client(req, tcp) {
                Ok((ws, resp)) => {
                    assert_eq!(
                        resp.headers()
                            .get("Sec-WebSocket-Protocol")
                            .and_then(|v| v.to_str().ok()),
                        Some(SUBPROTOCOL)
                    );
                    return ws;
                }
                Err(e) => eprintln!("live test: handshake: {e}"),
            }
        }
        assert!(Instant::now() < deadline, "no live view on {addr}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn a_realtime_run_with_live_is_watched_by_a_foxglove_websocket_client() {
    let addr = free_port();
    let out = std::env::temp_dir().join(format!("aerobot-live-test-{}", std::process::id()));
    let mut launcher = launch_run("launch/scenarios/hold.toml", &out)
        .arg("--realtime")
        .arg("--live")
        .arg(addr.to_string())
        .arg("--live-rate-hz")
        .arg("50")
        .spawn()
        .expect("launcher starts");
    let mut ws = connect(addr, Instant::now() + Duration::from_secs(20));

    // serverInfo, then the advertisements of every channel.
    let mut channels: BTreeMap<String, u64> = BTreeMap::new();
    let want = [
        "/tf",
        "/scene",
        "/robot_description",
        "/log",
        "/aerobot/sensor",
        "/aerobot/estimate",
        "/aerobot/command",
        "/aerobot/controller_status",
        "/aerobot/heartbeat",
    ];
    let mut server_info = false;
    let deadline = Instant::now() + Duration::from_secs(10);
    while !want.iter().all(|t| channels.contains_key(*t)) {
        assert!(Instant::now() < deadline, "advertised only {channels:?}");
        if let Message::Text(t) = ws.read().expect("read") {
            let v: serde_json::Value = serde_json::from_str(t.as_str()).expect("json");
            match v["op"].as_str() {
                Some("serverInfo") => server_info = true,
                Some("advertise") => {
                    for c in v["channels"].as_array().expect("channels") {
                        let topic = c["topic"].as_str().expect("topic").to_owned();
                        if topic.starts_with("/aerobot/") {
                            assert_eq!(c["encoding"], "protobuf", "{topic}");
                        }
                        channels.insert(topic, c["id"].as_u64().expect("id"));
                    }
                }
                _ => {}
            }
        }
    }
    assert!(server_info, "no serverInfo");

    // Subscribe to /tf, /robot_description and the sensor topic.
    let subs = [
        ("/tf", 1u32),
        ("/robot_description", 2),
        ("/aerobot/sensor", 3),
    ];
    let list: Vec<serde_json::Value> = subs
        .iter()
        .map(|(t, id)| serde_json::json!({"id": id, "channelId": channels[*t]}))
        .collect();
    ws.send(Message::text(
        serde_json::json!({"op": "subscribe", "subscriptions": list}).to_string(),
    ))
    .expect("subscribe");

    // Binary frames: opcode 1, subscription id (u32 LE), log time (u64 LE), payload.
    let mut tf_times = Vec::new();
    let mut tf_wall = Vec::new();
    let mut sensor = 0;
    let mut description = false;
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(3) {
        match ws.read() {
            Ok(Message::Binary(b)) => {
                assert_eq!(b[0], 1, "message data opcode");
                let sub = u32::from_le_bytes(b[1..5].try_into().expect("sub"));
                let t = u64::from_le_bytes(b[5..13].try_into().expect("time"));
                match sub {
                    1 => {
                        let msg = aerobot_recording::decode_frame_transforms(&b[13..])
                            .expect("FrameTransforms");
                        assert!(
                            msg.transforms.len() > 10,
                            "{} transforms",
                            msg.transforms.len()
                        );
                        tf_times.push(t);
                        tf_wall.push(start.elapsed().as_secs_f64());
                    }
                    2 => {
                        let v: serde_json::Value = serde_json::from_slice(&b[13..]).expect("json");
                        description = v["data"].as_str().is_some_and(|u| u.contains("<robot"));
                    }
                    3 => sensor += 1,
                    other => panic!("subscription {other}"),
                }
            }
            Ok(_) => {}
            Err(e) => panic!("live view closed early: {e}"),
        }
    }
    drop(ws);
    let status = launcher.wait().expect("launcher");
    assert!(status.success(), "launcher failed: {status}");
    std::fs::remove_dir_all(&out).ok();

    assert!(description, "no /robot_description received");
    assert!(tf_times.len() > 50, "{} transforms in 3 s", tf_times.len());
    // 50 Hz of sim time (one /tf per 20 ms) and, in realtime, of wall time.
    let span_ns = (tf_times[tf_times.len() - 1] - tf_times[0]) as f64;
    let sim_rate = (tf_times.len() - 1) as f64 / (span_ns * 1e-9);
    assert!(
        (45.0..=55.0).contains(&sim_rate),
        "/tf at {sim_rate:.1} Hz of sim time"
    );
    let wall_rate = (tf_wall.len() - 1) as f64 / (tf_wall[tf_wall.len() - 1] - tf_wall[0]);
    assert!(
        (35.0..=65.0).contains(&wall_rate),
        "/tf at {wall_rate:.1} Hz of wall time"
    );
    assert!(
        (sensor as f64 / tf_times.len() as f64 - 1.0).abs() < 0.2,
        "sensor {sensor} vs tf {}",
        tf_times.len()
    );
}
