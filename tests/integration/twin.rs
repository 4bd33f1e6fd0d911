//! Every scenario checked twice (issue 12): a [`Twin`] is the planning [`Engine`] a scenario test
//! uses, and it remembers every request it commits with the instant it was planned at. When the test
//! ends without a failure, the twin submits the same requests through the live path
//! ([`LiveEngine`]) on a virtual clock at the same instants and checks that what the simulated
//! controllers ran passes the checker and is the very motion that was planned.

use std::cell::RefCell;
use std::ops::Deref;

use gantry_dispatch::VirtualClock;
use gantry_engine::{Config, Engine, EngineError, LiveEngine, MoveSummary, Plan};
use gantry_geometry::Scene;

use crate::checker::assert_valid;
use crate::live::assert_same_motion;

/// A planning engine that is also run live when the test ends.
pub struct Twin {
    engine: Engine,
    scene: Scene,
    /// Requests planned (text, instant), newest last; moved to `committed` when committed.
    planned: RefCell<Vec<(String, f64)>>,
    committed: RefCell<Vec<(String, f64)>>,
}

impl Twin {
    /// A twin for `scene` with the default configuration.
    pub fn new(scene: Scene) -> Twin {
        Twin {
            engine: Engine::new(scene.clone(), Config::default())
                .expect("engine for a valid scene"),
            scene,
            planned: RefCell::default(),
            committed: RefCell::default(),
        }
    }

    /// [`Engine::plan`], remembered.
    pub fn plan(&self, request: &str) -> Result<Plan, EngineError> {
        self.plan_at(request, 0.0)
    }

    /// [`Twin::plan`] that must succeed, with its trajectory report, which must pass the checker
    /// (the executed half of the check comes at the end, as for every plan of a twin).
    pub fn plan_checked(&self, request: &str) -> (Plan, serde_json::Value) {
        let plan = self.plan(request).unwrap_or_else(|err| panic!("{err}"));
        let report = crate::scenarios::report_json(&plan);
        assert_valid(&report);
        (plan, report)
    }

    /// [`Engine::plan_at`], remembered.
    pub fn plan_at(&self, request: &str, now: f64) -> Result<Plan, EngineError> {
        let plan = self.engine.plan_at(request, now)?;
        self.planned.borrow_mut().push((request.to_owned(), now));
        Ok(plan)
    }

    /// [`Engine::commit`]; the plan's request is replayed live at the end.
    pub fn commit(&self, plan: &Plan) -> Result<(), EngineError> {
        self.engine.commit(plan)?;
        let texts: Vec<&str> = plan
            .moves()
            .iter()
            .map(|m| m.record.request.as_str())
            .collect();
        let mut planned = self.planned.borrow_mut();
        let k = planned
            .iter()
            .rposition(|(r, _)| {
                let mut statements = r.split(';').map(str::trim);
                // Steps of a take, free or transfer repeat their statement's text.
                texts.iter().all(|t| r.contains(t)) && statements.all(|s| texts.contains(&s))
            })
            .expect("a committed plan was planned by this twin");
        let entry = planned.remove(k);
        self.committed.borrow_mut().push(entry);
        Ok(())
    }

    /// [`Engine::plan_and_commit`], remembered. Unused today, but it must shadow the engine's own
    /// (reached through `Deref`), or a test using it would escape the live replay.
    #[allow(dead_code)]
    pub fn plan_and_commit(
        &self,
        request: &str,
        now: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let s = self.engine.plan_and_commit(request, now)?;
        self.committed.borrow_mut().push((request.to_owned(), now));
        Ok(s)
    }
}

impl Deref for Twin {
    type Target = Engine;
    fn deref(&self) -> &Engine {
        &self.engine
    }
}

impl Drop for Twin {
    fn drop(&mut self) {
        if std::thread::panicking() {
            return;
        }
        let committed = self.committed.borrow().clone();
        if committed.is_empty() {
            return;
        }
        let time = VirtualClock::new();
        let engine = Engine::new(self.scene.clone(), Config::default()).expect("engine");
        let live = LiveEngine::simulated(engine, time.clock()).expect("simulated deck");
        // Instants that go back (a test planning "in the past" of the clock) cannot be replayed at
        // the same instant; the run is still checked, but not compared with the plan.
        let mut same_instants = true;
        for (request, now) in &committed {
            if *now < time.now() {
                same_instants = false;
            }
            time.advance_to(*now);
            if let Err(e) = live.submit(request) {
                panic!(
                    "replayed live at t = {}, `{request}` was refused: {e}",
                    time.now()
                );
            }
        }
        time.run_until_idle();
        let ran =
            serde_json::to_value(live.executed_report().expect("executed report")).expect("json");
        assert_valid(&ran);
        let outcomes: Vec<&str> = ran["moves"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["outcome"].as_str().unwrap_or("none"))
            .collect();
        assert!(
            outcomes.iter().all(|o| *o == "done"),
            "replayed live, not every move was done: {outcomes:?}"
        );
        if same_instants {
            let planned = serde_json::to_value(self.engine.report()).expect("json");
            assert_same_motion(&planned, &ran);
        }
    }
}
