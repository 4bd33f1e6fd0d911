//! Observers: every event, in production order, delivered without the dispatcher's lock, one at
//! a time; an observer reacts at the virtual instant of the event and may call back into the
//! dispatcher, whose new events follow in the same delivery loop. Also the structured causes of
//! `Failed` and `interrupt_all`.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, Weak};
use std::thread;

use gantry_dispatch::{
    ControllerError, DevicePlan, DispatchEvent, DispatchObserver, Dispatcher, DryQueue, FailCause,
    InjectedFault, InjectedKind, MoveError, MoveId, MoveOrder, SimConfig, SimulatedController,
    Start, UpdateError, VirtualClock,
};

use crate::common::{close, rig, seg_t, xyz};

fn cruise(device: &str, v: f64, seconds: f64) -> DevicePlan {
    DevicePlan::new(device).with_contiguous_axis(0, &[seg_t(v, 0.0, 0.0, seconds, 1.0)])
}

/// The instant an event reports, if it reports one.
fn event_time(e: &DispatchEvent) -> Option<f64> {
    match e {
        DispatchEvent::Submitted { time, .. }
        | DispatchEvent::Started { time, .. }
        | DispatchEvent::SegmentDone { time, .. }
        | DispatchEvent::Paused { time, .. }
        | DispatchEvent::Resumed { time, .. }
        | DispatchEvent::Finished { time, .. }
        | DispatchEvent::Failed { time, .. } => Some(*time),
        DispatchEvent::Faulted { fault, .. } => Some(fault.time),
        _ => None,
    }
}

/// Records each event with the virtual time at delivery, and checks that deliveries never
/// overlap (one thread at a time, never re-entrant).
struct Recorder {
    time: VirtualClock,
    seen: Mutex<Vec<(DispatchEvent, f64)>>,
    inside: AtomicUsize,
    overlaps: AtomicUsize,
}

impl Recorder {
    fn new(time: &VirtualClock) -> Arc<Self> {
        Arc::new(Self {
            time: time.clone(),
            seen: Mutex::new(Vec::new()),
            inside: AtomicUsize::new(0),
            overlaps: AtomicUsize::new(0),
        })
    }

    fn events(&self) -> Vec<DispatchEvent> {
        self.seen
            .lock()
            .expect("seen")
            .iter()
            .map(|(e, _)| e.clone())
            .collect()
    }
}

impl DispatchObserver for Recorder {
    fn on_event(&self, event: &DispatchEvent) {
        if self.inside.fetch_add(1, Ordering::SeqCst) > 0 {
            self.overlaps.fetch_add(1, Ordering::SeqCst);
        }
        self.seen
            .lock()
            .expect("seen")
            .push((event.clone(), self.time.now()));
        self.inside.fetch_sub(1, Ordering::SeqCst);
    }
}

fn weak(observer: &Arc<impl DispatchObserver + 'static>) -> Weak<dyn DispatchObserver> {
    let observer: Arc<dyn DispatchObserver> = observer.clone();
    Arc::downgrade(&observer)
}

#[test]
fn observer_gets_every_event_in_order_at_its_instant() {
    let r = rig(&[("a", 2), ("b", 1)]);
    let recorder = Recorder::new(&r.time);
    r.dispatcher.observe(weak(&recorder));
    let channel = r.dispatcher.subscribe();
    let a = r.dispatcher.submit(cruise("a", 10.0, 1.0)).expect("a");
    r.time.advance_to(0.3);
    let b = r
        .dispatcher
        .submit(DevicePlan::new("b").with_contiguous_axis(
            1,
            &[
                seg_t(5.0, 0.0, 0.0, 0.4, 1.0),
                seg_t(-5.0, 0.0, 0.0, 0.4, 1.0),
            ],
        ))
        .expect("b");
    r.time.advance_to(0.5);
    b.pause().expect("pause");
    r.time.run_until_idle();
    b.abort().expect("abort");
    assert!(a.wait().is_ok());
    let seen = recorder.seen.lock().expect("seen").clone();
    let sent: Vec<DispatchEvent> = channel.try_iter().collect();
    assert_eq!(
        seen.iter().map(|(e, _)| e.clone()).collect::<Vec<_>>(),
        sent,
        "observer and channel see one stream"
    );
    assert!(seen.len() >= 8, "{seen:?}");
    // Each event reached the observer at its own virtual instant, before the clock moved on.
    for (event, delivered) in &seen {
        let t = event_time(event).expect("timed");
        assert!(close(t, *delivered, 1e-12), "{event:?} at {delivered}");
    }
    assert_eq!(recorder.overlaps.load(Ordering::SeqCst), 0);
}

/// Submits a follow-up move for `b` when `a`'s move finishes, and extends it when it starts.
struct Chain {
    dispatcher: Arc<Dispatcher>,
    first: Mutex<Option<MoveId>>,
    follow: Mutex<Option<gantry_dispatch::MoveResult>>,
    recorder: Arc<Recorder>,
}

impl DispatchObserver for Chain {
    fn on_event(&self, event: &DispatchEvent) {
        self.recorder.on_event(event);
        let first = *self.first.lock().expect("first");
        match event {
            DispatchEvent::Finished { id, .. } if Some(*id) == first => {
                let next = self
                    .dispatcher
                    .submit(cruise("b", 20.0, 0.5))
                    .expect("submit from the observer");
                *self.follow.lock().expect("follow") = Some(next);
            }
            DispatchEvent::Started { id, .. } if Some(*id) != first => {
                let follow = self.follow.lock().expect("follow");
                if let Some(m) = follow.as_ref().filter(|m| m.id() == *id) {
                    m.extend(vec![gantry_dispatch::AxisPlan {
                        axis: 0,
                        segments: vec![gantry_dispatch::TimedSegment {
                            start: 0.5,
                            segment: seg_t(-20.0, 0.0, 0.0, 0.25, 1.0),
                        }],
                    }])
                    .expect("extend from the observer");
                }
            }
            _ => {}
        }
    }
}

#[test]
fn observer_may_call_back_into_the_dispatcher() {
    let time = VirtualClock::new();
    let dispatcher = Arc::new(Dispatcher::new(time.clock()).expect("dispatcher"));
    for name in ["a", "b"] {
        let sim = SimulatedController::new(
            xyz(),
            time.clock(),
            SimConfig {
                queue_capacity: 2,
                initial_position: Some(vec![100.0, 50.0, 20.0]),
                fault: None,
            },
        )
        .expect("sim");
        dispatcher.add_device(name, sim).expect("add");
    }
    let chain = Arc::new(Chain {
        dispatcher: Arc::clone(&dispatcher),
        first: Mutex::new(None),
        follow: Mutex::new(None),
        recorder: Recorder::new(&time),
    });
    dispatcher.observe(weak(&chain));
    let first = dispatcher.submit(cruise("a", 10.0, 1.0)).expect("first");
    *chain.first.lock().expect("first") = Some(first.id());
    time.run_until_idle();
    assert!(first.wait().is_ok());
    let follow = chain
        .follow
        .lock()
        .expect("follow")
        .take()
        .expect("submitted by the observer");
    let report = follow.wait().expect("follow-up ok");
    // Submitted at the instant the first move finished, extended when it started.
    assert_eq!(report.started, 1.0);
    assert!(close(report.finished, 1.75, 1e-12));
    assert!(close(report.position[0], 100.0 + 10.0 - 5.0, 1e-9));
    let seen = chain.recorder.seen.lock().expect("seen").clone();
    let kinds: Vec<(&str, u64, f64)> = seen
        .iter()
        .filter_map(|(e, at)| match e {
            DispatchEvent::Submitted { id, .. } => Some(("submitted", id.0, *at)),
            DispatchEvent::Started { id, .. } => Some(("started", id.0, *at)),
            DispatchEvent::Finished { id, .. } => Some(("finished", id.0, *at)),
            _ => None,
        })
        .collect();
    assert_eq!(
        kinds,
        [
            ("submitted", 0, 0.0),
            ("started", 0, 0.0),
            ("finished", 0, 1.0),
            ("submitted", 1, 1.0),
            ("started", 1, 1.0),
            ("finished", 1, 1.75),
        ]
    );
    assert_eq!(chain.recorder.overlaps.load(Ordering::SeqCst), 0);
}

/// On a fault, interrupts the other moves at once.
struct Guard {
    dispatcher: Arc<Dispatcher>,
    others: Mutex<Vec<MoveId>>,
    stopped: Mutex<Vec<Result<f64, UpdateError>>>,
}

impl DispatchObserver for Guard {
    fn on_event(&self, event: &DispatchEvent) {
        if let DispatchEvent::Faulted { .. } = event {
            let ids = self.others.lock().expect("others").clone();
            let results = self.dispatcher.interrupt_all(&ids, "neighbour faulted");
            self.stopped.lock().expect("stopped").extend(results);
        }
    }
}

#[test]
fn observer_interrupts_the_others_at_the_fault_instant() {
    let time = VirtualClock::new();
    let dispatcher = Arc::new(Dispatcher::new(time.clock()).expect("dispatcher"));
    let mut sims = Vec::new();
    for name in ["a", "b", "c"] {
        let sim = SimulatedController::new(
            xyz(),
            time.clock(),
            SimConfig {
                queue_capacity: 2,
                initial_position: Some(vec![100.0, 50.0, 20.0]),
                fault: None,
            },
        )
        .expect("sim");
        dispatcher.add_device(name, sim.clone()).expect("add");
        sims.push(sim);
    }
    sims[0].inject_fault(InjectedFault {
        time: 0.7,
        axis: Some(0),
        kind: InjectedKind::Stall,
        reason: "following error".into(),
    });
    let guard = Arc::new(Guard {
        dispatcher: Arc::clone(&dispatcher),
        others: Mutex::new(Vec::new()),
        stopped: Mutex::new(Vec::new()),
    });
    dispatcher.observe(weak(&guard));
    let events = dispatcher.subscribe();
    let group = dispatcher
        .submit_group(
            vec![
                MoveOrder::new(cruise("a", 100.0, 2.0)),
                MoveOrder::new(cruise("b", 100.0, 2.0)),
                MoveOrder::new(cruise("c", -40.0, 2.0)),
            ],
            Start::Now,
        )
        .expect("group");
    *guard.others.lock().expect("others") = vec![group[1].id(), group[2].id()];
    time.run_until_idle();
    let stopped = guard.stopped.lock().expect("stopped").clone();
    assert_eq!(stopped, vec![Ok(0.7), Ok(0.7)]);
    for (m, v) in [(&group[1], 100.0), (&group[2], -40.0)] {
        match m.wait() {
            Err(MoveError::PausedByEngine {
                time,
                position,
                reason,
                ..
            }) => {
                assert_eq!(time, 0.7);
                assert_eq!(reason, "neighbour faulted");
                assert!(close(position[0], 100.0 + v * 0.7, 1e-9));
            }
            other => panic!("{other:?}"),
        }
    }
    // Every device brakes from 0.7 s: |v|/2000 s over v²/4000 mm.
    time.advance_to(2.0);
    assert!(close(sims[0].position()[0], 170.0 + 2.5, 1e-9));
    assert!(close(sims[1].position()[0], 170.0 + 2.5, 1e-9));
    assert!(close(sims[2].position()[0], 72.0 - 0.4, 1e-9));
    let interrupted = events
        .try_iter()
        .filter(|e| {
            matches!(e, DispatchEvent::Failed { time, cause: FailCause::Interrupted { reason }, .. }
                if *time == 0.7 && reason == "neighbour faulted")
        })
        .count();
    assert_eq!(interrupted, 2);
}

/// Counts events into a counter that outlives it.
struct Counter(Arc<AtomicUsize>);

impl DispatchObserver for Counter {
    fn on_event(&self, _event: &DispatchEvent) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }
}

#[test]
fn a_dropped_observer_stops_observing() {
    let r = rig(&[("arm", 2)]);
    let count = Arc::new(AtomicUsize::new(0));
    let counter = Arc::new(Counter(Arc::clone(&count)));
    r.dispatcher.observe(weak(&counter));
    let first = r
        .dispatcher
        .submit(cruise("arm", 10.0, 1.0))
        .expect("first");
    r.time.run_until_idle();
    assert!(first.wait().is_ok());
    // Submitted, Started, SegmentDone, Finished.
    assert_eq!(count.load(Ordering::SeqCst), 4);
    drop(counter);
    let second = r
        .dispatcher
        .submit(cruise("arm", 10.0, 1.0))
        .expect("second");
    r.time.run_until_idle();
    assert!(second.wait().is_ok());
    assert_eq!(
        count.load(Ordering::SeqCst),
        4,
        "held weakly: gone when dropped"
    );
}

#[test]
fn concurrent_callers_deliver_one_ordered_stream() {
    let time = VirtualClock::new();
    let dispatcher = Arc::new(Dispatcher::new(time.clock()).expect("dispatcher"));
    let names: Vec<String> = (0..4).map(|i| format!("d{i}")).collect();
    for name in &names {
        let sim = SimulatedController::new(xyz(), time.clock(), SimConfig::default()).expect("sim");
        dispatcher.add_device(name.clone(), sim).expect("add");
    }
    let recorder = Recorder::new(&time);
    dispatcher.observe(weak(&recorder));
    let channel = dispatcher.subscribe();
    let workers: Vec<_> = names
        .iter()
        .cloned()
        .map(|name| {
            let dispatcher = Arc::clone(&dispatcher);
            thread::spawn(move || {
                let mut results = Vec::new();
                for k in 0..20 {
                    let v = if k % 2 == 0 { 10.0 } else { -10.0 };
                    results.push(dispatcher.submit(cruise(&name, v, 0.01)).expect("submit"));
                }
                results
            })
        })
        .collect();
    let driver = {
        let time = time.clone();
        thread::spawn(move || {
            for k in 1..=50 {
                time.advance_to(0.01 * f64::from(k));
                thread::yield_now();
            }
        })
    };
    let results: Vec<_> = workers
        .into_iter()
        .flat_map(|w| w.join().expect("worker"))
        .collect();
    driver.join().expect("driver");
    time.run_until_idle();
    for m in &results {
        assert!(m.wait().is_ok());
    }
    assert_eq!(recorder.overlaps.load(Ordering::SeqCst), 0);
    let sent: Vec<DispatchEvent> = channel.try_iter().collect();
    assert_eq!(recorder.events(), sent);
    // 80 moves: submitted, started, one segment, finished.
    assert_eq!(sent.len(), 80 * 4);
}

/// A controller whose start always fails, to see the causes of a failed group.
struct NoStart(SimulatedController);

impl gantry_dispatch::MotionController for NoStart {
    fn kinematics(&self) -> gantry_dispatch::DeviceKinematics {
        self.0.kinematics()
    }
    fn status(&mut self) -> gantry_dispatch::ControllerStatus {
        self.0.status()
    }
    fn queue(
        &mut self,
        axis: usize,
        segment: gantry_dispatch::InterpolationSegment,
    ) -> Result<(), ControllerError> {
        self.0.queue(axis, segment)
    }
    fn start(&mut self, _at: f64) -> Result<(), ControllerError> {
        Err(ControllerError::Device {
            message: "drive not enabled".into(),
        })
    }
    fn stop(&mut self) -> Result<f64, ControllerError> {
        self.0.stop()
    }
}

#[test]
fn failed_events_carry_a_structured_cause() {
    let r = rig(&[("arm", 2)]);
    let bad = SimulatedController::new(xyz(), r.time.clock(), SimConfig::default()).expect("sim");
    r.dispatcher.add_device("bad", NoStart(bad)).expect("add");
    let events = r.dispatcher.subscribe();
    let group = r
        .dispatcher
        .submit_group(
            vec![
                cruise("arm", 10.0, 1.0).into(),
                cruise("bad", 10.0, 1.0).into(),
            ],
            Start::Now,
        )
        .expect("group");
    assert!(group.iter().all(|m| m.try_outcome().is_some()));
    let replan = r
        .dispatcher
        .submit(
            MoveOrder::new(cruise("arm", 10.0, 1.0))
                .with_replanner(|_: &gantry_dispatch::ReplanRequest| Err("no route".to_string())),
        )
        .expect("replan");
    r.time.advance_to(0.5);
    replan.pause().expect("pause");
    r.time.advance_to(1.0);
    assert!(replan.resume().is_err());
    let last = r.dispatcher.submit(cruise("arm", 10.0, 1.0)).expect("last");
    let crate::common::Rig {
        dispatcher, time, ..
    } = r;
    time.advance_to(1.5);
    drop(dispatcher);
    assert!(matches!(
        last.wait(),
        Err(MoveError::DispatcherStopped { .. })
    ));
    let causes: Vec<(String, FailCause)> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::Failed { device, cause, .. } => Some((device, cause)),
            _ => None,
        })
        .collect();
    assert_eq!(
        causes,
        vec![
            (
                "arm".to_string(),
                FailCause::GroupMemberFailed {
                    failed_device: "bad".into()
                }
            ),
            (
                "bad".to_string(),
                FailCause::ControllerRejected {
                    message: "device error: drive not enabled".into()
                }
            ),
            (
                "arm".to_string(),
                FailCause::ReplanFailed {
                    reason: "no route".into()
                }
            ),
            ("arm".to_string(), FailCause::DispatcherStopped),
        ]
    );
}

/// Forwards events to a channel (from whichever thread delivers them).
struct Forward(Mutex<std::sync::mpsc::Sender<DispatchEvent>>);

impl DispatchObserver for Forward {
    fn on_event(&self, event: &DispatchEvent) {
        let _ = self.0.lock().expect("sender").send(event.clone());
    }
}

#[test]
fn observer_on_a_real_time_clock_is_served_by_the_worker() {
    let clock = gantry_dispatch::Clock::scaled(50.0).expect("clock");
    let dispatcher = Dispatcher::new(clock.clone()).expect("dispatcher");
    let sim = SimulatedController::new(
        xyz(),
        clock,
        SimConfig {
            queue_capacity: 2,
            initial_position: Some(vec![100.0, 50.0, 20.0]),
            fault: None,
        },
    )
    .expect("sim");
    sim.set_dry_queue(DryQueue::Wait); // idealized: its segments end at speed
    dispatcher.add_device("arm", sim).expect("add");
    let (tx, rx) = std::sync::mpsc::channel();
    let forward = Arc::new(Forward(Mutex::new(tx)));
    dispatcher.observe(weak(&forward));
    let result = dispatcher.submit(cruise("arm", 40.0, 0.5)).expect("submit");
    let wait = std::time::Duration::from_secs(10);
    let mut kinds = Vec::new();
    while kinds.last() != Some(&"finished") {
        let event = rx.recv_timeout(wait).expect("event delivered");
        kinds.push(match event {
            DispatchEvent::Submitted { .. } => "submitted",
            DispatchEvent::Started { .. } => "started",
            DispatchEvent::SegmentDone { .. } => "segment",
            DispatchEvent::Finished { .. } => "finished",
            _ => "other",
        });
    }
    assert_eq!(kinds, ["submitted", "started", "segment", "finished"]);
    assert!(result.wait().is_ok());
}
