//! Many server clients at once (issue 16, "Faults and concurrency"): `gantry serve`'s service on a
//! loopback port, on simulated controllers sped up, and [`CLIENTS`] threads that each send
//! [`REQUESTS`] requests over their own connections — submit, wait for the move, read the state and
//! the moves, pause, resume and abort — in [`ROUNDS`] rounds. Every request is answered (a status and
//! a JSON body; no 5xx other than the documented 503 `too_slow` of an overloaded machine), nothing
//! deadlocks (the run is bounded by a timeout), memory stays bounded (the process' resident set grows
//! by less than [`RSS_GROWTH_MB`] over the last round, once the first rounds have warmed it up), and
//! at the end the engine's timeline and what the controllers ran pass the checker and are one motion.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use gantry_geometry::default_scene;
use gantry_web::{Listener, Service};
use serde_json::Value;

use crate::checker::{assert_same_motion, assert_valid};

/// Client threads at once.
pub const CLIENTS: usize = 16;
/// Requests per client and round.
pub const REQUESTS: usize = 12;
/// Rounds.
pub const ROUNDS: usize = 4;
/// Largest growth of the resident set over the last round (MB).
pub const RSS_GROWTH_MB: f64 = 24.0;

/// Sends one request on its own connection; the status and the body (`None`: no answer).
fn http(addr: SocketAddr, method: &str, path: &str, body: Option<&str>) -> Option<(u16, Vec<u8>)> {
    let mut s = TcpStream::connect(addr).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(60))).ok()?;
    let body = body.unwrap_or("");
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).ok()?;
    s.write_all(body.as_bytes()).ok()?;
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).ok()?;
    let text = String::from_utf8_lossy(&raw);
    let status: u16 = text.split(' ').nth(1)?.parse().ok()?;
    let start = raw.windows(4).position(|w| w == b"\r\n\r\n")? + 4;
    let headers = text[..start].to_ascii_lowercase();
    let mut payload = raw[start..].to_vec();
    if headers.contains("transfer-encoding: chunked") {
        payload = dechunk(&payload);
    }
    Some((status, payload))
}

fn dechunk(mut raw: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = raw.windows(2).position(|w| w == b"\r\n") {
        let size =
            usize::from_str_radix(String::from_utf8_lossy(&raw[..eol]).trim(), 16).unwrap_or(0);
        if size == 0 || raw.len() < eol + 2 + size {
            break;
        }
        out.extend_from_slice(&raw[eol + 2..eol + 2 + size]);
        raw = &raw[(eol + 4 + size).min(raw.len())..];
    }
    out
}

/// The resident set of this process (MB), from `/proc/self/statm` (None elsewhere).
pub fn rss_mb() -> Option<f64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: f64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096.0 / (1024.0 * 1024.0))
}

/// One client's requests of one round.
fn client(addr: SocketAddr, k: usize, answered: &AtomicUsize, overloaded: &AtomicUsize) {
    let devices = ["liha", "roma", "mca96", "liha/2", "liha/5"];
    let device = devices[k % devices.len()];
    let judge = |what: String, answer: Option<(u16, Vec<u8>)>| -> Value {
        let Some((status, body)) = answer else {
            panic!("client {k}: `{what}` got no answer");
        };
        let value: Value = serde_json::from_slice(&body).unwrap_or_else(|e| {
            panic!(
                "client {k}: `{what}` answered {status} with no JSON ({e}): {}",
                String::from_utf8_lossy(&body)
            )
        });
        if status == 503 && value["error"]["kind"] == "too_slow" {
            overloaded.fetch_add(1, Ordering::Relaxed);
        } else if status >= 500 {
            panic!("client {k}: `{what}` answered {status}: {value}");
        }
        answered.fetch_add(1, Ordering::Relaxed);
        value
    };
    let mut last: Option<u64> = None;
    for i in 0..REQUESTS {
        match i % 6 {
            0 | 3 => {
                let x = 150.0 + ((k * 37 + i * 53) % 700) as f64;
                let axis = if device.contains('/') { "y" } else { "x" };
                let x = if axis == "y" { 100.0 + x % 300.0 } else { x };
                let body = format!("{{\"request\": \"move {device} {axis}={x}mm\"}}");
                let v = judge(
                    format!("POST /api/moves {body}"),
                    http(addr, "POST", "/api/moves", Some(&body)),
                );
                last = v["moves"][0]["id"].as_u64().or(last);
            }
            1 => {
                // Without an accepted move of its own the client asks for move 1 (or gets a 404).
                let id = last.unwrap_or(1);
                let path = format!("/api/moves/{id}?wait=2");
                judge(format!("GET {path}"), http(addr, "GET", &path, None));
            }
            2 => {
                judge(
                    "GET /api/state".into(),
                    http(addr, "GET", "/api/state", None),
                );
            }
            4 => {
                let id = last.unwrap_or(1);
                let verb = ["pause", "resume", "abort"][(k + i) % 3];
                let path = format!("/api/moves/{id}/{verb}");
                judge(format!("POST {path}"), http(addr, "POST", &path, None));
            }
            _ => {
                judge(
                    "GET /api/moves".into(),
                    http(addr, "GET", "/api/moves", None),
                );
            }
        }
    }
}

/// What the run measured, for `docs/reliability.md`.
#[derive(Debug)]
pub struct Measured {
    /// Requests answered.
    pub answered: usize,
    /// Of them, 503 `too_slow`.
    pub overloaded: usize,
    /// Resident set after each round (MB).
    pub rss: Vec<f64>,
}

pub fn run() -> Measured {
    let service = Service::simulated(default_scene(), 20.0).expect("the default deck runs");
    let listener = Listener::bind(([127, 0, 0, 1], 0).into(), false).expect("a loopback port");
    let addr = listener.local_addr();
    let s = service.clone();
    std::thread::spawn(move || gantry_web::serve(s, listener));
    let answered = Arc::new(AtomicUsize::new(0));
    let overloaded = Arc::new(AtomicUsize::new(0));
    let mut rss = Vec::new();
    for _ in 0..ROUNDS {
        let threads: Vec<_> = (0..CLIENTS)
            .map(|k| {
                let (a, o) = (Arc::clone(&answered), Arc::clone(&overloaded));
                std::thread::spawn(move || client(addr, k, &a, &o))
            })
            .collect();
        for t in threads {
            if let Err(p) = t.join() {
                std::panic::resume_unwind(p);
            }
        }
        rss.extend(rss_mb());
    }
    // Everything runs out (the clock is sped up 20 times), then both reports are judged.
    let live = service.live();
    for _ in 0..600 {
        if live.report().makespan <= live.dispatcher().clock().now() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    live.abort_all("the clients test ended")
        .expect("abort at the end");
    std::thread::sleep(Duration::from_millis(300));
    let planned = serde_json::to_value(live.report()).expect("report");
    let ran = serde_json::to_value(live.executed_report().expect("executed")).expect("report");
    assert_valid(&planned);
    assert_valid(&ran);
    assert_same_motion(&planned, &ran);
    Measured {
        answered: answered.load(Ordering::Relaxed),
        overloaded: overloaded.load(Ordering::Relaxed),
        rss,
    }
}

#[test]
fn many_server_clients_at_once_are_all_answered_in_bounded_memory() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(std::panic::catch_unwind(run));
    });
    let m = match rx.recv_timeout(Duration::from_secs(300)) {
        Ok(Ok(m)) => m,
        Ok(Err(panic)) => std::panic::resume_unwind(panic),
        Err(_) => panic!("the clients did not finish within 300 s: a deadlock"),
    };
    eprintln!(
        "clients: {} requests answered ({} of them 503 too_slow), resident set per round {:?} MB",
        m.answered, m.overloaded, m.rss
    );
    // Every request of every client counted once: the moves' ids are there, so the pause and wait
    // requests were sent as well.
    assert_eq!(m.answered, CLIENTS * REQUESTS * ROUNDS, "{m:?}");
    if let [.., before, last] = m.rss[..] {
        assert!(
            last - before < RSS_GROWTH_MB,
            "the resident set grew from {before:.1} MB to {last:.1} MB in the last round: {m:?}"
        );
    }
}
