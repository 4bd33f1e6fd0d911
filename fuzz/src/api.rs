//! The `api` target: a session of HTTP requests against the server's router (`gantry serve`,
//! `docs/api.md`), driven in-process — no sockets — on simulated controllers and a virtual clock, so
//! a session is deterministic and as fast as the engine.
//!
//! An input is a session, one request per line:
//!
//! ```text
//! POST /api/moves {"request": "move liha x=600mm"}
//! advance 0.5
//! GET /api/moves/1?wait=1
//! POST /api/moves/1/pause
//! PUT /api/objects/plate_1 {"min": [0, 0, 0], "max": [1, 1, 1]}
//! ```
//!
//! `METHOD PATH [BODY]` is sent as it is (the body as `application/json`; a line starting with `!`
//! sends it with no content type); `advance S` moves the virtual clock on by `S` seconds (clamped to
//! `[0, 60]`). What must hold for every session:
//!
//! * nothing panics, and no answer is a 5xx (the API's word for a defect of the server or engine);
//! * every answer of an `/api` route is JSON, an error one with an `error.kind` and a message;
//! * at the end, with every move run out on the virtual clock and what is paused or held aborted,
//!   the engine's timeline
//!   (`GET /api/report`) and what the controllers ran (`GET /api/report/executed`) pass the
//!   independent checker.
//!
//! Two things a session cannot do, so that it stays bounded: `GET /api/events` (an endless stream)
//! is sent as `GET /api`, and a `wait=` of more than 0.01 s is sent as `wait=0.01` (a wait is wall
//! time; the clock here is virtual and does not move while the session waits).

use std::sync::OnceLock;

use axum::body::Body;
use axum::http::{header, Method, Request, StatusCode};
use gantry_dispatch::VirtualClock;
use gantry_engine::{Engine, LiveEngine};
use gantry_geometry::default_scene;
use gantry_web::Service;
use serde_json::Value;
use tower_service::Service as _;

/// Requests per session at most.
const MAX_REQUESTS: usize = 24;

/// One runtime for every session (a target runs many sessions per process).
fn runtime() -> &'static tokio::runtime::Runtime {
    static RT: OnceLock<tokio::runtime::Runtime> = OnceLock::new();
    RT.get_or_init(|| {
        match tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .max_blocking_threads(2)
            .build()
        {
            Ok(rt) => rt,
            Err(e) => panic!("no tokio runtime: {e}"),
        }
    })
}

/// One line of a session.
#[derive(Debug)]
enum Line {
    Advance(f64),
    Http {
        method: String,
        path: String,
        body: Option<String>,
        json: bool,
    },
}

fn parse_line(raw: &str) -> Option<Line> {
    let line = raw.trim_start();
    if let Some(rest) = line.strip_prefix("advance") {
        let dt: f64 = rest.trim().parse().ok()?;
        return Some(Line::Advance(if dt.is_nan() {
            0.0
        } else {
            dt.clamp(0.0, 60.0)
        }));
    }
    let (json, line) = match line.strip_prefix('!') {
        Some(rest) => (false, rest),
        None => (true, line),
    };
    let mut parts = line.splitn(3, ' ');
    let method = parts.next()?.to_owned();
    let path = parts.next()?.to_owned();
    let body = parts.next().map(str::to_owned);
    Some(Line::Http {
        method,
        path: bounded_path(&path),
        body,
        json,
    })
}

/// The path as sent: the endless event stream replaced, long waits shortened (see the module docs).
fn bounded_path(path: &str) -> String {
    if path.starts_with("/api/events") {
        return "/api".into();
    }
    let Some((route, query)) = path.split_once('?') else {
        return path.to_owned();
    };
    let query: Vec<String> = query
        .split('&')
        .map(|kv| match kv.split_once('=') {
            Some(("wait", v)) if v.parse::<f64>().is_ok_and(|w| w > 0.01) => "wait=0.01".into(),
            _ => kv.to_owned(),
        })
        .collect();
    format!("{route}?{}", query.join("&"))
}

/// Sends one request through the router; the status and the body.
async fn send(
    router: &mut axum::Router,
    method: Method,
    path: &str,
    body: Option<String>,
    json: bool,
) -> Option<(StatusCode, Vec<u8>)> {
    let mut builder = Request::builder()
        .method(method)
        .uri(path)
        .header(header::HOST, "127.0.0.1:8080");
    if json && body.is_some() {
        builder = builder.header(header::CONTENT_TYPE, "application/json");
    }
    // A path that is not a URI at all never reaches the server (hyper refuses it first).
    let request = builder
        .body(body.map_or_else(Body::empty, Body::from))
        .ok()?;
    let response = match router.call(request).await {
        Ok(r) => r,
        Err(never) => match never {},
    };
    let status = response.status();
    let bytes = match axum::body::to_bytes(response.into_body(), 16 << 20).await {
        Ok(b) => b.to_vec(),
        Err(e) => panic!("the body of an answer could not be read: {e}"),
    };
    Some((status, bytes))
}

/// The target: one session (see the module docs).
pub fn api(data: &[u8]) {
    let input = crate::text(data);
    let lines: Vec<Line> = input
        .lines()
        .filter_map(parse_line)
        .take(MAX_REQUESTS)
        .collect();
    if lines.is_empty() {
        return;
    }
    let clock = VirtualClock::new();
    let engine = match Engine::new(default_scene(), crate::config()) {
        Ok(e) => e,
        Err(e) => panic!("the default deck has no engine: {e}"),
    };
    let live = match LiveEngine::simulated(engine, clock.clock()) {
        Ok(l) => l,
        Err(e) => panic!("the default deck has no live engine: {e}"),
    };
    let service = Service::new(live);
    runtime().block_on(async {
        let mut router = service.router();
        for line in &lines {
            match line {
                Line::Advance(dt) => {
                    clock.advance_to(clock.now() + dt);
                }
                Line::Http {
                    method,
                    path,
                    body,
                    json,
                } => {
                    let Ok(m) = Method::from_bytes(method.as_bytes()) else {
                        continue;
                    };
                    let Some((status, bytes)) =
                        send(&mut router, m, path, body.clone(), *json).await
                    else {
                        continue;
                    };
                    judge_answer(line, status, &bytes, &input);
                }
            }
        }
        // What is paused or held at the end is aborted (as `gantry run` does), then all runs out.
        clock.run_until_idle();
        if let Err(e) = service.live().abort_all("the fuzz session ended") {
            panic!("abort at the end of a session: {e}\ninput: {input:?}");
        }
        clock.run_until_idle();
        for path in ["/api/report", "/api/report/executed"] {
            let Some((status, bytes)) = send(&mut router, Method::GET, path, None, false).await
            else {
                panic!("`GET {path}` is not a request");
            };
            if status != StatusCode::OK {
                panic!(
                    "`GET {path}` answered {status}: {}\ninput: {input:?}",
                    String::from_utf8_lossy(&bytes)
                );
            }
            let report: Value = match serde_json::from_slice(&bytes) {
                Ok(v) => v,
                Err(e) => panic!("`GET {path}` is not JSON: {e}\ninput: {input:?}"),
            };
            crate::assert_checked(&format!("`GET {path}` after the session"), &input, &report);
        }
    });
}

fn judge_answer(line: &Line, status: StatusCode, bytes: &[u8], input: &str) {
    let Line::Http { path, .. } = line else {
        return;
    };
    let text = String::from_utf8_lossy(bytes);
    if status.is_server_error() {
        panic!("{line:?} answered {status} (a defect): {text}\ninput: {input:?}");
    }
    let route = path.split(['?', '#']).next().unwrap_or("");
    if route != "/api" && !route.starts_with("/api/") {
        return;
    }
    let value: Value = match serde_json::from_slice(bytes) {
        Ok(v) => v,
        Err(e) => panic!("{line:?} answered {status} with a body that is not JSON ({e}): {text}\ninput: {input:?}"),
    };
    if !status.is_success() {
        let kind = value["error"]["kind"].as_str().unwrap_or("");
        let message = value["error"]["message"].as_str().unwrap_or("");
        if kind.is_empty() || message.is_empty() {
            panic!("{line:?} answered {status} without an error kind and message: {text}\ninput: {input:?}");
        }
    }
}
