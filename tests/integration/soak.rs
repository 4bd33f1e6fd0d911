//! The bounded soak inside the test command (issue 16): the same cases as `cargo xtask soak`, fewer of
//! them and on smaller decks, so it stays well within a minute on two cores. A finding fails the
//! test with the case, the command that reproduces it, the deck and the transcript.

use gantry_soak::{run, Settings};

/// Seed of the bounded soak (`cargo xtask soak --seed 16` runs more of the same stream).
const SEED: u64 = 16;

#[test]
fn soak_random_decks_and_streams_never_collide_and_resolve_every_move() {
    let settings = Settings {
        cases: 24,
        seed: SEED,
        max_arms: 6,
        max_boxes: 120,
        max_requests: 6,
        ..Settings::default()
    };
    let tally = run(&settings, |_, _| {});
    eprintln!("bounded soak (seed {SEED}):\n{tally}");
    let findings: Vec<String> = tally.findings.iter().map(|f| f.to_string()).collect();
    assert!(findings.is_empty(), "{}", findings.join("\n\n"));
    assert_eq!(tally.collisions, 0, "{tally}");
    assert_eq!(tally.violations, 0, "{tally}");
    // The run must have exercised what it claims to: plans and executions checked, every kind of
    // fault injected, pauses and refusals taken — a soak that checks nothing would pass by itself.
    assert_eq!(tally.cases, 24);
    assert_eq!(tally.executions, 24, "{tally}");
    assert!(tally.plans > 24, "{tally}");
    for kind in ["stall", "encoder", "drive", "rejected segment"] {
        assert!(
            tally.faults.get(kind).copied().unwrap_or(0) > 0,
            "no {kind} fault: {tally}"
        );
    }
    assert!(
        tally.controls.get("pause").copied().unwrap_or(0) > 0,
        "{tally}"
    );
    assert!(
        tally.outcomes.get("done").copied().unwrap_or(0) > 0,
        "{tally}"
    );
    assert!(
        tally.outcomes.get("failed").copied().unwrap_or(0) > 0,
        "{tally}"
    );
    assert!(
        tally.refusals.keys().any(|k| k.starts_with("request/")),
        "{tally}"
    );
    assert!(!tally.refusals.contains_key("internal"), "{tally}");
}

/// Soak findings that were fixed, rerun as they were found (`cargo xtask soak --seed 1 --only K`):
/// case 14, a plate set down 1 nm above where it was gripped, which ended 1 nm short of its target;
/// case 1276, a take of a plate another gripper's transfer still carried, an internal error;
/// cases 578, 848, 998, 1594 and 1793, a controller refusing a segment of an extension of a running
/// move, which `submit` returned as an internal error; cases 1473 and 1668, a channel's statement
/// that counted on an earlier statement moving its arm, which a stop cut short, and that then ended
/// "done" short of its target; case 1989, listed with them, which no longer reproduced at e6dba2b;
/// case 1067, a group of two statements for one gripper with conflicting y targets, whose first
/// statement ended with y at the second's target; case 195, a pushed train of channels whose
/// members moved at different speeds planned to touch, which collided when one braked. They were
/// found before drift was a random fault and rerun with the streams of then (`drifts: false`).
/// Then, with drift among the faults (`drifts: true`), the collisions after a stop inside a pushed
/// row or train on a rail or a beam (cases 20, 623, 665, 918, 1207, 1254, 1494, 1526, 1585, 1605,
/// 1658, 1680, 1782, 1834, 1899, 1932), fixed by brake-safe pushes; and two found while the mover
/// was made to follow its pushes (case 1778, two channels without clearance 2e-6 mm into each other
/// after a drift of the leader, fixed by keeping both drift budgets; case 658, a channel's target
/// missed by 0.05 mm after a drift, gone with it). Once pushes ended twice the drift budgets
/// apart (2ed85bc), cases 80, 972 and 1834 had what ran miss a target (`TargetMissed`, 0.016–0.21
/// mm): a statement was ended, and its device read, at the end of a push that outlasted its move
/// while the device ran its next statement, fixed by ending it at its device's arrival (d40fa28).
/// Cases 1125, 1214, 1263 and 1823 (each fails at
/// a5d3d10): a take stopped on its way down left the gripper inside the plate after its grip (and
/// with it the exemption) was taken back; the exemption now follows the gripper until the engine
/// has backed it out straight up (`live/fingers.rs`); case 55 passes at a5d3d10 but failed with the
/// first version of that fix (the exemption ended where the chain's later motion ended, over a
/// move sideways).
#[test]
fn soak_findings_once_fixed_stay_fixed() {
    let before_drift = [
        14, 1276, 578, 848, 998, 1594, 1793, 1473, 1668, 1989, 1067, 195,
    ];
    let with_drift = [
        20, 623, 665, 918, 1207, 1254, 1494, 1526, 1585, 1605, 1658, 1680, 1782, 1834, 1899, 1932,
        1778, 658, 80, 972, 1125, 1214, 1263, 1823, 55,
    ];
    let cases = before_drift
        .iter()
        .map(|&c| (c, false))
        .chain(with_drift.iter().map(|&c| (c, true)));
    for (case, drifts) in cases {
        let settings = Settings {
            cases: 2000,
            seed: 1,
            only: Some(case),
            drifts,
            ..Settings::default()
        };
        let tally = run(&settings, |_, _| {});
        let findings: Vec<String> = tally.findings.iter().map(|f| f.to_string()).collect();
        assert!(
            findings.is_empty(),
            "case {case} (drifts {drifts}): {}",
            findings.join("\n\n")
        );
        assert_eq!(tally.cases, 1, "case {case}: {tally}");
        assert!(tally.plans > 0, "case {case}: {tally}");
    }
}

/// Case 658 of seed 2 (with drifts), which never ended: a following-error stop of an arm, the
/// engine's model of its braking ending 8.9e-14 s before the controller's, so the dispatcher
/// refused the replanned exact start as missed, and the engine planned the same start again at
/// the same instant, forever. The dispatcher now takes a nanosecond-scale difference as a joint,
/// and the engine fails a start refused twice at one instant instead of planning it a third time
/// (`live::tests`). Run on a thread with a deadline, so a regression fails instead of hanging.
#[test]
fn soak_seed_2_case_658_ends() {
    case_of_seed_stays_fixed(2, 658);
}

/// Case 2866 of seed 2: `move arm1 x=758.5mm` pushed `arm2` to x = 850.5, inside its range (851),
/// where its gripper (±30 mm, wider than the arm) stuck out of the 880 mm deck by 0.5 mm (a plan
/// the checker refused as OutsideDeck). Pushes and moves aside now stop where a body riding on the
/// pushed one would leave the deck (`Refusal::DeckEdge`); this request is refused.
#[test]
fn soak_seed_2_case_2866_pushes_nothing_off_the_deck() {
    let settings = Settings {
        cases: 20_000,
        seed: 2,
        only: Some(2866),
        ..Settings::default()
    };
    let tally = run(&settings, |_, _| {});
    let findings: Vec<String> = tally.findings.iter().map(|f| f.to_string()).collect();
    assert!(findings.is_empty(), "{}", findings.join("\n\n"));
    assert_eq!(tally.cases, 1, "{tally}");
}

/// Findings of seed 2 (with drifts), fixed, rerun as they were found (`cargo xtask soak --seed 2
/// --cases 20000 --only K`; each fails at ff95c22).
///
/// Cases 4374, 6881, 8486, 9018, 9684 and 18780 returned an internal error (`segments appended to
/// the move of … start -1.08 must be finite and >= 0`), and 5174 and 12403 had it inside a
/// reaction: a cut at or before the start of a dispatcher move that had not begun left that move
/// pending, and the next hand-over appended motion that began before it; the emptied move is now
/// ended and the motion handed over as a new move (`react`).
///
/// Case 10002 returned `InternalError::Drift`: a drift that began at a momentary standstill
/// (between two statements of one stream) reached the following-error limit; the engine put it on
/// the latest standstill, which explains the position but not the velocity, so its braking ended
/// 0.26 mm off the controller's and the next reading at rest had nothing to explain it. The
/// controller now reports the real velocity with the following error and the engine takes the
/// drift that fits it; 13201 and 13212 missed targets in what ran for the same reason.
///
/// Case 18495 returned the same error at a stop, and 591, 2035, 6121 and 17437 had it inside a
/// reaction (a reaction's internal error fails the open statements and reaches no call, so the
/// soak saw only what ran missing targets); 9836 and 10162 missed targets or left a range without
/// it: a drift that began before a stretch that went past its end is now put there, with the
/// rewrite's distance off the plan as its stated drift. Case 334 was an internal error in
/// planning (`position jumps from 1570.9 to 1359.6`): a blocker moved aside after its committed
/// motion, but from where it stood at the collision moment (`push::apply_axis_move` now starts
/// from where it stands then). Cases 1273, 8937 and 14950 were plans the checker refused: a channel
/// at z = 0 pushed along the beam across a site of zero height, 0.5 mm (its clearance) into it;
/// the push's check measured overlap as the length the boxes share on each axis, 0 against a flat
/// box (`push::overlap_depth` now measures how far apart they would have to move). Cases 6213 and
/// 6704 were arms braking into the gripper of the arm they had pushed (1.3 mm, 0.5 mm): rows kept
/// the arms' own boxes apart, not the grippers wider than them (`gantry_resolve::row_extent`, in
/// pushes and in brake-safe following).
///
/// Cases 298, 8802, 24, 242, 559, 748, 1464 and 2878 (each fails at a5d3d10): a gripper left inside
/// a plate by a stopped take (its grip and exemption taken back) or by a free whose way up a stall
/// cut (its exemption ending at the planned top); the exemption now follows the gripper until the
/// engine has backed it out straight up (`live/fingers.rs`). Cases 5062, 7319 and 17911 pass at
/// a5d3d10 but failed with first versions of that fix: an exemption without a hold that ended
/// after a later move sideways (the end of a body's motion cut later taken for the chain's rest;
/// a clear gripper's exemption left open while paused; a cut of an ancestor at rest taken for a
/// cut of the gripper's way up). Case 6946 (fails at a5d3d10): a free whose way up its controller
/// refused at once kept a later move sideways of the gripper still inside the plate (its contact at
/// the release was read as inside the hold's exemption, which ends there). Each case runs on a
/// thread with a deadline, so a regression fails instead of hanging.
///
/// Cases 7978, 8101, 1086, 3078, 3213, 8500, 16820 and 18383 (each fails at abc2d08): a drift that
/// began at a standstill inside one dispatcher move (between two statements or steps of a stream)
/// and that no reading saw — the move's end read little or no error (an arm back where its drift
/// began), so what ran and the timeline parted in between (`NotSameMotion`, `TargetMissed`), and
/// in 18383 a channel stood 0.03 mm further into its clearance than the timeline knew
/// (`ObjectOverlap` in what ran, with no drift stated). The engine now reads the controller at
/// every standstill inside a stream and, off its plan, takes that as truth and plans again from
/// there (`Shared::read_at_segment_end`).
///
/// Cases 14123 and 8234 (each fails at abc2d08): a stop of a statement whose path runs on two
/// devices (an arm's x and its channel's y and z; an arm's x and its gripper carriage's y) braked
/// each device by its own coordinated stop — after an abort, the arm at rest after 52 ms, the
/// channel after 128 ms — so the braked motion left the collision-checked path and the channel
/// ran 0.05 mm into a box (14123), the gripper 2.4 mm into one (8234), in the engine's timeline
/// and in what ran alike. The devices of one path now brake over their longest stop together
/// (`react::stop_bodies_along`, `gantry_dispatch::coordinated_stop_over`), on the path's tangent.
///
/// Case 8608 (fails at abc2d08): a transfer of `plate1` stopped before its grip; the hold was
/// taken back and the detector built again, which read where that hold would have set the plate
/// down for an outside actor's change and put it on `site0` from t = 0 on. The transfer was
/// planned again from there (a grip and release in place), and a later transfer of `plate0` was
/// planned around a `plate1` that stood elsewhere, and ran into it (15 mm). The rebuilt
/// detector now keeps where an object stood before anything carried it (`Timeline::with_motions`).
///
/// Case 934 (fails at d3bfc39): a gripper's z drifted below its following-error limit from a
/// standstill at 18 mm before a move that lifts it over `box7` and lowers it back to 18 without a
/// standstill between; the move's end read no error, yet the gripper ran 0.09 mm below its plan
/// over the box, 1.2e-6 mm into its clearance (`ObjectOverlap` in what ran). The engine now reads
/// the controller at every segment end mid-motion too, and off its plan brakes the statement's
/// bodies there and plans it again (`Shared::read_at_segment_end`). Case 12904 (found with that
/// reading): a channel braked with its arm over their common duration; the arm's next move was
/// cut where it would begin, which forgot that duration, and when the channel's controller refused
/// its next move at once the arm's braking was modelled again by its own, shorter stop, 9.8 mm
/// short of where its controller came to rest, until its start was refused twice (an internal
/// error). A cut after a common braking now keeps its record (`react::model_stop`).
#[test]
fn soak_seed_2_findings_once_fixed_stay_fixed() {
    for case in [
        4374, 6881, 8486, 9018, 9684, 18780, 10002, 18495, 591, 2035, 5174, 6121, 12403, 17437,
        9836, 10162, 13201, 13212, 334, 1273, 8937, 14950, 6213, 6704, 298, 8802, 24, 242, 559,
        748, 1464, 2878, 5062, 7319, 17911, 6946, 7978, 8101, 1086, 3078, 3213, 8500, 16820, 18383,
        14123, 8234, 8608, 934, 12904,
    ] {
        case_of_seed_stays_fixed(2, case);
    }
}

/// Findings of seed 3 (20 000 cases, first run at b74be1d), fixed:
///
/// * Case 13318 (no drift injected): a stop modelled again from inside a common braking wrote the
///   braking's record from there, so when the controller (still braking) reported the braking's
///   start again, the record was gone and the braking was modelled by the arm's own, shorter stop:
///   the timeline ran 3.288 mm off what ran. On d3bfc39 that was "explained" as a drift of 3.288
///   mm, which the soak's old allowance (twice the stated drift) let pass; the readings mid-motion
///   saw it and could explain it by no drift (an internal error). The record now stays from the
///   braking's start (`react::model_stop`).
/// * Case 13528 (fails at d3bfc39): an encoder fault read 2.2e-7 mm off the timeline, below any
///   check and explained by no drift (the dispatcher's nanosecond joints), was an internal error
///   that failed every open statement; the timeline now stands there (`reconcile_moving`).
/// * Case 10783 (fails at d3bfc39): `move arm4/1 x=1487.2mm y=60mm; move arm4/4 y=6.22cm`, the
///   second statement pushed `arm4/1` down the beam while the first still moved its arm: the first
///   ended 25 mm off its `y` target (`TargetMissed` in the engine's timeline). A push or a move
///   aside of a body now waits for the statements whose target it sets (`push::held_until`).
/// * Case 18380 (fails at d3bfc39): after stops, the engine's timeline had `arm0/g/1` move
///   124 mm on x inside `plate0`'s box during an exemption a stopped grip left, and that exemption
///   overlapping a hold of the plate (`ObjectOverlap`). It passes once the bodies a stop makes
///   brake are found on a copy first and braked together (`react::with_followers`), and fails
///   with the same code without that (checked by switching it off); how the later rounds of the
///   old cascade produced it was not traced.
#[test]
fn soak_seed_3_findings_once_fixed_stay_fixed() {
    for case in [13318, 13528, 10783, 18380] {
        case_of_seed_stays_fixed(3, case);
    }
}

/// Findings of seed 4 (20 000 cases, first run at d01d3ec), fixed: cases 7725 (`move arm2/1 y=6cm
/// x+=26.9mm; move arm2/2 z=26.9mm y=32000um`) and 13760, the kind of seed 3's 10783 in plans —
/// a sibling statement moved a channel aside off the `y` target it already stood at while its arm
/// still brought it to its `x` (`TargetMissed`, each failing at d01d3ec); and case 1515, the kind
/// of seed 3's 18380 (a gripper inside a plate's exemption while it held it, failing at d01d3ec).
#[test]
fn soak_seed_4_findings_once_fixed_stay_fixed() {
    for case in [7725, 13760, 1515] {
        case_of_seed_stays_fixed(4, case);
    }
}

/// Finding of seed 5 (20 000 cases, first run at 6bb846d), fixed: case 16131 (fails at d3bfc39 and
/// 6bb846d), `ObjectOverlap [arm1/g/1, plate0]` in the engine's timeline: the resumed `move arm1
/// x-=1.02cm` moved the gripper 20.9 mm on x during an exemption [5.884, 6.849] no grip had left.
/// A stop at 3.232 s cut the queued `take arm1/g/1 plate0` ahead, first after its grip (6.849 s:
/// the grip taken back, an exemption opened from the way down at 5.884 s), then in a later round
/// of the same cascade where that way down begins: the gripper never went in, yet the exemption
/// stayed, closed at the first cut's rest. Such an exemption is now dropped (`open_fingers`).
///
/// Seed 6 (first run with that fix, at ca36dec) found what its first form broke: case 18622
/// (passes at 6bb846d, fails at ca36dec), `free arm1/g/1` paused before it began, its release kept
/// and its way up cut where it begins; the exemption opened at that cut was dropped in the
/// cascade's next round as if no release had been made (and a form that counted an ancestor's cut
/// dropped it when a fault in the next reaction cut the gripper's arm): the fingers stood 8 mm
/// inside the plate with nothing excusing them. Only a later cut of the gripper's own motion,
/// earlier than the one that opened the exemption, drops it now.
#[test]
fn soak_seed_5_and_6_findings_once_fixed_stay_fixed() {
    case_of_seed_stays_fixed(5, 16131);
    case_of_seed_stays_fixed(6, 18622);
}

/// Findings of seed 8 (20 000 cases, first run at 56b9e51), fixed: cases 14605 and 2479 (each
/// failing at d3bfc39 too), internal errors. A controller latched a fault while its device stood
/// idle under a paused statement; the resume handed that statement to it, and the controller
/// refused it at once. Before that failure's event was handled, a reaction in the same instant
/// handed the device more: the dispatcher refused to extend the failed move (`Finished`), so the
/// engine began a new move where the refused one was to end. 14605: `arm1/2` ran `move arm1/2
/// z=0dm` from 12.5 mm off, the engine took that for a drift of 30.8 mm, and its braking from there
/// missed the exact start twice. 2479 (traced less far: its transcript has the same pause, fault
/// on an idle device and resume) had `arm2` 159 mm off, explained by no drift. A move that ends
/// before the motion handed to it is now left to its `Failed` event (`hand_over_streams`); both
/// cases pass with that alone.
#[test]
fn soak_seed_8_findings_once_fixed_stay_fixed() {
    for case in [14605, 2479] {
        case_of_seed_stays_fixed(8, case);
    }
}

/// Finding of seed 9 (20 000 cases, first run at 970b3b3), fixed: case 1641 (failing at d3bfc39
/// too), `ObjectOverlap [arm1/1, box3]` of 0.91 mm in the engine's timeline. `arm1` faulted at
/// 1.408 s while carrying `arm1/1` along a path that rises over `box3` and pushing `arm1/2` and
/// `arm1/3` ahead on the beam; the arm braked 62 mm by its own stop. The channel braked by its own
/// stop stayed below the box's top inside its footprint; braked along the path's tangent over the
/// arm's braking (0.33 s) it would have cleared the box, but ran into the channels it pushed, which
/// braked by their own stops, so that braking was not kept. Now the pushed bodies are given their
/// pusher's longer braking too when the path's alone meets something (`coherent_durations`).
#[test]
fn soak_seed_9_findings_once_fixed_stay_fixed() {
    case_of_seed_stays_fixed(9, 1641);
}

/// Findings of seed 10 (20 000 cases, first run at 633458a), fixed: cases 10050 and 15134 (each
/// failing at d3bfc39 too). `take arm0/g/1 plate0; move plate0, site0` while the gripper held the
/// plate already: the transfer puts it down at 5.631 s and the take grips it again at 7.589 s.
/// A fault at 4.169 s stopped the transfer before it let go — its release was taken back, the plate
/// still held — while the take's grip stayed: two holds of one plate, an internal error of the
/// reaction that failed every open statement and left the report of what ran impossible to make.
/// A grip of an object planned after a release taken back is now taken back too
/// (`take_back_carries`).
#[test]
fn soak_seed_10_findings_once_fixed_stay_fixed() {
    for case in [10050, 15134] {
        case_of_seed_stays_fixed(10, case);
    }
}

/// Case `case` of `seed` (20 000 cases, drifts on), run on a thread with a deadline so a
/// regression fails instead of hanging: no finding, and it ran to its end.
fn case_of_seed_stays_fixed(seed: u64, case: u64) {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let settings = Settings {
            cases: 20_000,
            seed,
            only: Some(case),
            ..Settings::default()
        };
        let _ = tx.send(run(&settings, |_, _| {}));
    });
    let Ok(tally) = rx.recv_timeout(std::time::Duration::from_secs(300)) else {
        panic!("case {case} of seed {seed} did not end within 300 s");
    };
    let findings: Vec<String> = tally.findings.iter().map(|f| f.to_string()).collect();
    assert!(
        findings.is_empty(),
        "case {case} of seed {seed}: {}",
        findings.join("\n\n")
    );
    assert_eq!(
        (tally.cases, tally.executions),
        (1, 1),
        "case {case} of seed {seed}: {tally}"
    );
}
