//! The asynchronous surface: `impl Future` with a stored waker, blocking waits with and without
//! timeout, and a dispatcher on a (sped-up) real-time clock driven by its worker thread.

use std::future::Future;
use std::pin::pin;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::task::{Context, Poll, Wake, Waker};
use std::thread::{self, Thread};
use std::time::{Duration, Instant};

use gantry_dispatch::{
    Clock, DevicePlan, Dispatcher, DryQueue, MoveReport, SimConfig, SimulatedController,
};

use crate::common::{close, is_hold, rig, seg_t, trapezoid, xyz, Opaque};

/// Counts wake-ups and unparks the thread that blocks on the future.
struct CountingWaker {
    wakes: AtomicUsize,
    thread: Thread,
}

impl Wake for CountingWaker {
    fn wake(self: Arc<Self>) {
        self.wakes.fetch_add(1, Ordering::SeqCst);
        self.thread.unpark();
    }
}

/// A minimal executor: poll, park until woken, poll again.
fn block_on<F: Future>(future: F) -> (F::Output, usize) {
    let waker_state = Arc::new(CountingWaker {
        wakes: AtomicUsize::new(0),
        thread: thread::current(),
    });
    let waker = Waker::from(Arc::clone(&waker_state));
    let mut cx = Context::from_waker(&waker);
    let mut future = pin!(future);
    let mut polls = 0;
    loop {
        polls += 1;
        if let Poll::Ready(out) = future.as_mut().poll(&mut cx) {
            return (out, polls);
        }
        thread::park_timeout(Duration::from_secs(5));
    }
}

#[test]
fn future_is_woken_when_the_move_resolves() {
    let r = rig(&[("arm", 2)]);
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(50.0, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    let waker_state = Arc::new(CountingWaker {
        wakes: AtomicUsize::new(0),
        thread: thread::current(),
    });
    let waker = Waker::from(Arc::clone(&waker_state));
    let mut cx = Context::from_waker(&waker);
    let mut future = pin!(result);
    // Time stands still: pending, and nobody wakes us.
    assert!(future.as_mut().poll(&mut cx).is_pending());
    r.time.advance_to(0.5);
    assert!(future.as_mut().poll(&mut cx).is_pending());
    assert_eq!(waker_state.wakes.load(Ordering::SeqCst), 0);
    // Resolution wakes the stored waker exactly once.
    r.time.run_until_idle();
    assert_eq!(waker_state.wakes.load(Ordering::SeqCst), 1);
    match future.as_mut().poll(&mut cx) {
        Poll::Ready(Ok(MoveReport { position, .. })) => assert!(close(position[0], 150.0, 1e-9)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn block_on_a_move_driven_from_another_thread() {
    let r = rig(&[("arm", 2)]);
    let result = r
        .dispatcher
        .submit(
            DevicePlan::new("arm").with_contiguous_axis(0, &trapezoid(100.0, 100.0, 500.0, 1.0)),
        )
        .expect("submit");
    let time = r.time.clone();
    let driver = thread::spawn(move || {
        thread::sleep(Duration::from_millis(20));
        time.run_until_idle()
    });
    let (outcome, polls) = block_on(result);
    let end = driver.join().expect("driver");
    let report = outcome.expect("ok");
    assert!(close(report.position[0], 200.0, 1e-9));
    assert_eq!(report.finished, end);
    assert!(polls >= 2, "the first poll must have been pending");
}

#[test]
fn wait_timeout_times_out_while_time_stands_still() {
    let r = rig(&[("arm", 2)]);
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(50.0, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    let before = Instant::now();
    assert!(result.wait_timeout(Duration::from_millis(30)).is_none());
    assert!(before.elapsed() >= Duration::from_millis(30));
    assert!(result.try_outcome().is_none());
    r.time.run_until_idle();
    assert!(matches!(
        result.wait_timeout(Duration::from_millis(30)),
        Some(Ok(_))
    ));
    // A blocking wait on another thread returns once this thread drives time.
    let r = rig(&[("arm", 2)]);
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(50.0, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    let waiter = thread::spawn(move || result.wait());
    thread::sleep(Duration::from_millis(10));
    r.time.run_until_idle();
    assert!(waiter.join().expect("waiter").is_ok());
}

#[test]
fn scaled_real_time_clock_runs_a_fed_plan() {
    // 40x faster than real time: 1.25 s of motion in about 31 ms of wall time.
    let clock = Clock::scaled(40.0).expect("clock");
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
    dispatcher.add_device("arm", sim.clone()).expect("add");
    let segments: Vec<_> = trapezoid(200.0, 400.0, 2000.0, 1.0)
        .into_iter()
        .chain(trapezoid(-150.0, 400.0, 2000.0, 2.0))
        .collect();
    let wall = Instant::now();
    let result = dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &segments))
        .expect("submit");
    let (outcome, _) = block_on(result);
    let report = outcome.expect("ok");
    assert!(wall.elapsed() < Duration::from_secs(5));
    // Positions are exact whatever the thread timing: each segment ran to its end.
    assert!(close(report.position[0], 150.0, 1e-9));
    let log = sim.log();
    let x: Vec<_> = log.iter().filter(|e| e.axis == 0).collect();
    assert_eq!(x.len(), segments.len());
    assert!(log.iter().all(|e| e.completed && !e.braking));
    // y and z held for the whole move (padding), so every axis ended with x.
    for axis in [1, 2] {
        let holds: Vec<_> = log.iter().filter(|e| e.axis == axis).collect();
        assert_eq!(holds.len(), 1, "axis {axis}");
        assert!(is_hold(&holds[0].segment));
        assert!(close(holds[0].end_time, x[x.len() - 1].end_time, 1e-9));
    }
    let planned: f64 = segments.iter().map(|s| s.domain_end / s.step_width).sum();
    assert!(report.finished - report.started >= planned - 1e-9);
}

/// A waker that calls back into the dispatcher when woken (as an executor polling inline would).
struct ReentrantWaker {
    dispatcher: Arc<Dispatcher>,
    saw_idle: AtomicUsize,
}

impl Wake for ReentrantWaker {
    fn wake(self: Arc<Self>) {
        if self.dispatcher.is_idle() {
            self.saw_idle.fetch_add(1, Ordering::SeqCst);
        }
    }
}

#[test]
fn wakers_run_without_the_dispatcher_lock() {
    let time = gantry_dispatch::VirtualClock::new();
    let dispatcher = Arc::new(Dispatcher::new(time.clock()).expect("dispatcher"));
    let sim = SimulatedController::new(xyz(), time.clock(), SimConfig::default()).expect("sim");
    dispatcher.add_device("arm", sim).expect("add");
    let result = dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(50.0, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    let state = Arc::new(ReentrantWaker {
        dispatcher: Arc::clone(&dispatcher),
        saw_idle: AtomicUsize::new(0),
    });
    let waker = Waker::from(Arc::clone(&state));
    let mut cx = Context::from_waker(&waker);
    let mut future = pin!(result);
    assert!(future.as_mut().poll(&mut cx).is_pending());
    // Would deadlock if the waker ran while the clock's tick held the dispatcher lock.
    time.run_until_idle();
    assert_eq!(state.saw_idle.load(Ordering::SeqCst), 1);
    assert!(future.as_mut().poll(&mut cx).is_ready());
}

#[test]
fn dispatcher_and_results_can_be_shared_across_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Dispatcher>();
    send_sync::<gantry_dispatch::MoveResult>();
    send_sync::<SimulatedController>();
}

#[test]
fn real_time_abort_stops_where_the_log_says() {
    let clock = Clock::scaled(20.0).expect("clock");
    let dispatcher = Dispatcher::new(clock.clone()).expect("dispatcher");
    let sim = SimulatedController::new(xyz(), clock, SimConfig::default()).expect("sim");
    dispatcher.add_device("arm", sim.clone()).expect("add");
    // 1000 s of clock time = 50 s of wall time: far from done when aborted, even on a busy machine.
    let result = dispatcher
        .submit(
            DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(0.5, 0.0, 0.0, 1000.0, 1.0)]),
        )
        .expect("submit");
    thread::sleep(Duration::from_millis(50));
    result.abort().expect("abort");
    let Err(gantry_dispatch::MoveError::Aborted { time, position, .. }) = result.wait() else {
        panic!("expected aborted");
    };
    assert!(time > 0.0 && time < 1000.0, "{time}");
    let log = sim.log();
    let last = *log
        .iter()
        .rfind(|e| e.axis == 0 && !e.braking)
        .expect("log");
    assert!(!last.completed);
    // The reported instant is the controller's own: the one at which it cut the segment.
    assert_eq!(last.end_time, time);
    assert!(close(
        last.end_position,
        0.5 * (last.end_time - last.start_time),
        1e-9
    ));
    // The position is read just after the stop: at most microseconds into the braking, which at
    // 0.5 mm/s and 2000 mm/s² lasts 0.25 ms and covers 0.0625 µm.
    assert!(
        position[0] >= last.end_position
            && position[0] - last.end_position <= 0.5 * 0.5 * 2.5e-4 + 1e-12,
        "{} vs {}",
        position[0],
        last.end_position
    );
}

#[test]
fn controllers_without_event_times_are_polled() {
    let time = gantry_dispatch::VirtualClock::new();
    let dispatcher = Dispatcher::with_config(
        time.clock(),
        gantry_dispatch::DispatcherConfig {
            poll_interval: Duration::from_millis(100),
        },
    )
    .expect("dispatcher");
    let sim = SimulatedController::new(xyz(), time.clock(), SimConfig::default()).expect("sim");
    sim.set_dry_queue(DryQueue::Wait); // idealized: its segments end at speed
    dispatcher
        .add_device("arm", Opaque(sim.clone()))
        .expect("add");
    let segments = [
        seg_t(50.0, 0.0, 0.0, 0.25, 1.0),
        seg_t(50.0, 0.0, 0.0, 0.25, 1.0),
    ];
    let result = dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &segments))
        .expect("submit");
    time.run_until_idle();
    let report = result.wait().expect("ok");
    // Seen on the 100 ms polling grid: the second segment was queued at 0.3 s, after a stall.
    let log: Vec<_> = sim.log().into_iter().filter(|e| e.axis == 0).collect();
    assert!(close(log[1].start_time, 0.3, 1e-9), "{}", log[1].start_time);
    assert!(close(report.finished, 0.6, 1e-9), "{}", report.finished);
    assert!(close(report.position[0], 25.0, 1e-9));
}

#[test]
fn clear_pending_is_refused_by_default() {
    let time = gantry_dispatch::VirtualClock::new();
    let sim = SimulatedController::new(xyz(), time.clock(), SimConfig::default()).expect("sim");
    let mut opaque = Opaque(sim);
    assert!(matches!(
        gantry_dispatch::MotionController::clear_pending(&mut opaque),
        Err(gantry_dispatch::ControllerError::Unsupported {
            operation: "clear_pending"
        })
    ));
}
