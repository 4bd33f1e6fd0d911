//! The event stream (`GET /api/events`, server-sent events): what changes on the deck, pushed to
//! every watcher at once, so the tools and lab programs never poll.
//!
//! One producer, many consumers: a ticker reads the engine every [`TICK`] — the moves' status, the
//! bodies' positions while anything moves, the planned paths when a plan changed — and broadcasts
//! each change once, already serialised; the dispatcher's own events are forwarded as they come.
//! Each watcher only copies what the broadcast hands it, so a hundred browsers cost the engine
//! what one costs. A watcher too slow to keep up is not waited for: it skips ahead and gets a
//! fresh `hello` (the full picture) instead of the events it missed.
//!
//! Event names: `hello` (on connect and after a skip: `{moves, state, paths}`), `moves` (the moves
//! whose status changed), `state` (a [`DeckView`](gantry_engine::LiveEngine::view) of every body
//! and object), `paths` (the motion still planned, per body), `object` (an outside change of an
//! object and the bodies it stopped), `dispatch` (a dispatcher event: started, segment done,
//! finished, faulted, …).

use std::convert::Infallible;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use axum::extract::State;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::Stream;
use gantry_engine::LiveEngine;
use serde_json::{json, Value};
use tokio::sync::broadcast;

use crate::json::{self, Move};
use crate::Service;

/// How often the ticker looks at the engine (wall time): 20 pictures a second while arms move.
pub const TICK: Duration = Duration::from_millis(50);

/// Samples per planned path sent to watchers.
pub const PATH_POINTS: usize = 96;

/// Events a watcher may fall behind by before it is skipped ahead.
const BACKLOG: usize = 512;

/// One serialised event, shared by every watcher.
#[derive(Clone, Debug)]
pub(crate) struct Message {
    name: &'static str,
    data: Arc<str>,
}

/// The broadcast and what the ticker last saw.
pub(crate) struct Hub {
    tx: broadcast::Sender<Message>,
    started: AtomicBool,
    /// A change the ticker cannot see in the moves' status (an object moved from outside): send
    /// the state and the paths on the next tick.
    dirty: AtomicBool,
    last: Mutex<Seen>,
}

#[derive(Default)]
struct Seen {
    moves: Vec<Move>,
    /// Whether anything moved at the last tick (so the picture at rest is sent once more).
    moving: bool,
}

impl Hub {
    /// A hub for `live`, forwarding its dispatcher's events from now on (on a thread of its own:
    /// the dispatcher's feed is a blocking channel).
    pub(crate) fn new(live: &LiveEngine) -> Hub {
        let (tx, _) = broadcast::channel(BACKLOG);
        let feed = live.dispatcher().subscribe();
        let forward = tx.clone();
        // If the thread cannot be started, watchers miss only the dispatcher's raw events; moves,
        // states and paths come from the ticker.
        let _forwarder = std::thread::Builder::new()
            .name("gantry-web-dispatch".into())
            .spawn(move || {
                // Ends when the dispatcher goes away (the sender side is dropped).
                for event in feed {
                    if forward.receiver_count() == 0 {
                        continue;
                    }
                    if let Ok(data) = serde_json::to_string(&event) {
                        let _ = forward.send(Message {
                            name: "dispatch",
                            data: data.into(),
                        });
                    }
                }
            });
        Hub {
            tx,
            started: AtomicBool::new(false),
            dirty: AtomicBool::new(true),
            last: Mutex::new(Seen::default()),
        }
    }

    /// Starts the ticker once, on the current Tokio runtime.
    pub(crate) fn start(&self, service: &Service) {
        if self.started.swap(true, Ordering::SeqCst) {
            return;
        }
        let service = service.clone();
        tokio::spawn(async move {
            let mut every = tokio::time::interval(TICK);
            every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            loop {
                every.tick().await;
                let s = service.clone();
                // The engine's lock is a blocking one; reading it is quick, but never on the
                // runtime's own threads while a planning request may hold it.
                let _ = tokio::task::spawn_blocking(move || s.hub().tick(s.live())).await;
            }
        });
    }

    /// Marks a change the ticker cannot see by itself (an object changed from outside).
    pub(crate) fn touch(&self) {
        self.dirty.store(true, Ordering::SeqCst);
    }

    /// Broadcasts an event now.
    pub(crate) fn send(&self, name: &'static str, data: &Value) {
        if self.tx.receiver_count() > 0 {
            let _ = self.tx.send(Message {
                name,
                data: data.to_string().into(),
            });
        }
    }

    /// One look at the engine: broadcasts what changed since the last look. Nobody watching,
    /// nothing to do (a watcher that connects gets the full picture in its `hello`).
    fn tick(&self, live: &LiveEngine) {
        if self.tx.receiver_count() == 0 {
            return;
        }
        let moves = json::moves(live);
        let mut seen = self.last.lock().unwrap_or_else(PoisonError::into_inner);
        let changed: Vec<&Move> = moves
            .iter()
            .enumerate()
            .filter(|(i, m)| seen.moves.get(*i) != Some(*m))
            .map(|(_, m)| m)
            .collect();
        let dirty = self.dirty.swap(false, Ordering::SeqCst);
        let view = live.view();
        let moving = view.bodies.iter().any(|b| b.moving);
        if !changed.is_empty() {
            self.send("moves", &json!(changed));
        }
        if moving || seen.moving || dirty || !changed.is_empty() {
            self.send("state", &json!(view));
        }
        if dirty || !changed.is_empty() {
            self.send("paths", &json!(live.planned_paths(PATH_POINTS)));
        }
        seen.moves = moves;
        seen.moving = moving;
    }
}

/// The full picture, for a watcher that just connected or fell behind.
fn hello(live: &LiveEngine) -> Message {
    let data = json!({
        "moves": json::moves(live),
        "state": live.view(),
        "paths": live.planned_paths(PATH_POINTS),
    });
    Message {
        name: "hello",
        data: data.to_string().into(),
    }
}

fn event(m: &Message) -> Result<Event, Infallible> {
    Ok(Event::default().event(m.name).data(&*m.data))
}

/// `GET /api/events`: the event stream for one watcher.
pub(crate) async fn stream(
    State(service): State<Service>,
) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    service.hub().start(&service);
    // Subscribe before the picture is taken, so nothing between the two is lost.
    let rx = service.hub().tx.subscribe();
    let first = hello(service.live());
    let stream = futures_util::stream::unfold(
        (rx, Some(first), service),
        |(mut rx, pending, service)| async move {
            if let Some(m) = pending {
                return Some((event(&m), (rx, None, service)));
            }
            loop {
                match rx.recv().await {
                    Ok(m) => return Some((event(&m), (rx, None, service))),
                    Err(broadcast::error::RecvError::Lagged(_)) => {
                        let s = service.clone();
                        let again = tokio::task::spawn_blocking(move || hello(s.live())).await;
                        if let Ok(m) = again {
                            return Some((event(&m), (rx, None, service)));
                        }
                    }
                    Err(broadcast::error::RecvError::Closed) => return None,
                }
            }
        },
    );
    Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(15)))
}
