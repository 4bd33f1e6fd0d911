//! Workspace-level integration tests: one binary (link time on 2 cores), one module per concern.
//!
//! * `checker` — the independent trajectory-report checker (issue 7, Verification).
//! * `checker_self` — hand-built reports proving the checker catches each kind of defect.
//! * `scenarios` — the named scenarios, planned by the engine and judged by the checker.
//! * `live` — the live path: requests while others run, pause, resume, abort, faults; every
//!   scenario checked as planned and as executed.
//! * `openings` — channels going into wells (issue 17), planned, executed and checked.
//! * `mca` — the 96-channel head entering a whole plate at once (issue 17), planned and executed.
//! * `mca_tips` — the 96-channel head taking and dropping a whole rack of tips, planned, executed
//!   and stopped live.
//! * `twin` — a planning engine for scenario tests that replays what it committed through the live
//!   path when the test ends and checks what ran.
//! * `matrix` — every search strategy × every smoothing strategy on the scenario set, planned and
//!   executed.
//! * `random_scenes` — property tests of random small scenes and requests, and of random requests on
//!   the default deck.
//! * `clients` — many server clients at once over loopback: every request answered, memory bounded.
//! * `faults` — every fault kind of the simulated controller mid-move, mid-push and mid-transfer.
//! * `follow` — pushed bodies lead, the mover follows at a brake-safe distance (issue 14 item 1,
//!   issue 16): times against the axis kinematics, brake safety against a braking simulation.
//! * `fuzz` — the fuzz targets of `fuzz/` on their committed corpus plus seeded generated inputs.
//! * `soak` — the bounded soak (`gantry-soak`): random decks and streams with pauses, aborts and
//!   faults, planned and executed, every report judged by the checker.
//! * `throughput` — the decks of `scenes/` and shortened protocols of `protocols/`, planned and
//!   executed, judged by the checker.

mod active_evading;
mod carrying;
mod checker;
mod checker_self;
mod clients;
mod docs_examples;
mod faults;
mod follow;
mod fuzz;
mod live;
mod matrix;
mod mca;
mod mca_tips;
mod openings;
mod pipetting;
mod random_scenes;
mod scenarios;
mod soak;
mod throughput;
mod tips;
mod twin;
