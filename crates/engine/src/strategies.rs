//! The engine's exchangeable strategies (thesis §16.2.5 "generic algorithms"; the user's design:
//! each strategy can be swapped): how a blocked leg is resolved, how route corners are smoothed and
//! how the waypoint map is searched. Each sits behind the trait of the crate whose job it is —
//! `gantry_resolve::Resolver`, `gantry_spline::Smoother`, `gantry_pathfind::DynTraversal` — and the
//! engine takes whichever implementation it is given, the way rapier's pipeline takes its broad
//! phase and hooks. [`Strategies::from_config`] builds the defaults from a [`Config`].

use std::fmt;
use std::sync::Arc;

use gantry_detect::{DeckDetector, DetectError, SweepPrune};
use gantry_geometry::{Scene, State};
use gantry_pathfind::{DynTraversal, Stop};
use gantry_resolve::{FunctionResolver, ResolveConfig, Resolver};
use gantry_spline::Smoother;

use crate::Config;

/// A position of the addressed body on the planner's waypoint map: its absolute origin in integer
/// micrometres (so equal places compare equal). A traversal of your own searches stops of these.
pub type MapPosition = [i64; 3];

/// Builds the collision detector of a deck: a fresh one for the scene with every body parked at
/// the given state. The engine builds one per timeline (and again to take back holds, or for a
/// report of what ran), then commits to it and asks it.
#[derive(Clone)]
pub struct DetectorFactory(Arc<DetectorFn>);

type DetectorFn =
    dyn Fn(&Scene, &State) -> Result<Box<dyn DeckDetector>, DetectError> + Send + Sync;

impl DetectorFactory {
    /// A factory from a function building the detector.
    pub fn new(
        build: impl Fn(&Scene, &State) -> Result<Box<dyn DeckDetector>, DetectError>
            + Send
            + Sync
            + 'static,
    ) -> DetectorFactory {
        DetectorFactory(Arc::new(build))
    }

    /// The default: `gantry_detect::SweepPrune`.
    pub fn sweep_prune() -> DetectorFactory {
        DetectorFactory::new(|scene, state| Ok(Box::new(SweepPrune::new(scene, state)?)))
    }

    /// A fresh detector for `scene` with every body parked at `state`.
    pub fn build(
        &self,
        scene: &Scene,
        state: &State,
    ) -> Result<Box<dyn DeckDetector>, DetectError> {
        (self.0)(scene, state)
    }
}

impl fmt::Debug for DetectorFactory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("DetectorFactory")
    }
}

/// The strategies an [`Engine`](crate::Engine) plans with.
///
/// ```
/// use std::sync::atomic::{AtomicUsize, Ordering};
/// use std::sync::Arc;
/// use gantry_engine::{Config, Engine, Strategies};
/// use gantry_geometry::default_scene;
/// use gantry_spline::{NaturalSpline, SmoothedRoute, Smoother, SplineError, Waypoint3};
///
/// /// A smoother of one's own: the natural spline, counting how often it is asked.
/// struct Counting(AtomicUsize);
/// impl Smoother for Counting {
///     fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
///         self.0.fetch_add(1, Ordering::Relaxed);
///         NaturalSpline.smooth(route)
///     }
/// }
///
/// let counting = Arc::new(Counting(AtomicUsize::new(0)));
/// let config = Config::default();
/// let strategies = Strategies {
///     smoother: Some(counting.clone()),
///     ..Strategies::from_config(&config)
/// };
/// let engine = Engine::with_strategies(default_scene(), config, strategies)?;
/// engine.plan_and_commit("move liha x=340mm", 0.0)?;
/// engine.plan_and_commit("move liha/1 z=20mm", 0.0)?;
/// // Over the 1000 µl tip rack: a route with corners, so the smoother is asked.
/// engine.plan_and_commit("move liha/1 x=500mm z=80mm", 0.0)?;
/// assert!(counting.0.load(Ordering::Relaxed) > 0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// A resolver of one's own wraps or replaces the function resolver; a traversal is any
/// `gantry_pathfind::Traversal` (here Dijkstra instead of the default A*):
///
/// ```
/// use std::sync::atomic::{AtomicUsize, Ordering};
/// use std::sync::Arc;
/// use gantry_engine::{Config, Engine, Strategies};
/// use gantry_geometry::default_scene;
/// use gantry_resolve::{CollisionCase, Deck, FunctionResolver, Request, Resolution, ResolveError, Resolver};
///
/// /// Counts the collisions the planner asks about, then lets the function resolver answer.
/// struct Counting(FunctionResolver, AtomicUsize);
/// impl Resolver for Counting {
///     fn resolve(&self, deck: &Deck<'_>, request: &Request, moment: &CollisionCase)
///         -> Result<Resolution, ResolveError> {
///         self.1.fetch_add(1, Ordering::Relaxed);
///         self.0.resolve(deck, request, moment)
///     }
/// }
///
/// let counting = Arc::new(Counting(FunctionResolver::default(), AtomicUsize::new(0)));
/// let strategies = Strategies {
///     resolver: counting.clone(),
///     traversal: Arc::new(gantry_pathfind::Dijkstra),
///     ..Strategies::default()
/// };
/// let engine = Engine::with_strategies(default_scene(), Config::default(), strategies)?;
/// engine.plan_and_commit("move liha x=340mm", 0.0)?;
/// engine.plan_and_commit("move liha/1 z=20mm", 0.0)?;
/// engine.plan_and_commit("move liha/1 x=500mm z=80mm", 0.0)?; // over the 1000 µl tip rack
/// assert!(counting.1.load(Ordering::Relaxed) > 0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// A detector of one's own implements `gantry_detect::DeckDetector`; here a wrapper around the
/// default `SweepPrune` that counts the detection queries a plan makes:
///
/// ```
/// use std::sync::atomic::{AtomicUsize, Ordering};
/// use std::sync::Arc;
/// use gantry_detect::{CollisionDetector, CollisionMoment, DeckDetector, DetectError, OwnMotion, SweepPrune, Window};
/// use gantry_engine::{Config, DetectorFactory, Engine, Strategies};
/// use gantry_geometry::{default_scene, motion::BodyMotion, Aabb, BodyId, ObjectId};
///
/// #[derive(Clone, Debug)]
/// struct Counting(SweepPrune, Arc<AtomicUsize>);
/// impl CollisionDetector for Counting {
///     fn collision_moments_into(&self, body: BodyId, motion: &[OwnMotion], window: Window,
///         out: &mut Vec<CollisionMoment>) -> Result<(), DetectError> {
///         self.1.fetch_add(1, Ordering::Relaxed);
///         self.0.collision_moments_into(body, motion, window, out)
///     }
/// }
/// impl DeckDetector for Counting {
///     fn commit_all(&mut self, m: &[OwnMotion]) -> Result<(), DetectError> { self.0.commit_all(m) }
///     fn update_object(&mut self, o: ObjectId, b: Aabb) -> Result<(), DetectError> { self.0.update_object(o, b) }
///     fn attach_object(&mut self, o: ObjectId, c: BodyId, t: f64) -> Result<(), DetectError> {
///         self.0.attach_object(o, c, t)
///     }
///     fn detach_object(&mut self, o: ObjectId, t: f64) -> Result<Aabb, DetectError> { self.0.detach_object(o, t) }
///     fn object_box_at(&self, o: ObjectId, t: f64) -> Option<Aabb> { self.0.object_box_at(o, t) }
///     fn object_box(&self, o: ObjectId) -> Option<Aabb> { self.0.object_box(o) }
///     fn object_motion(&self, o: ObjectId) -> Option<BodyMotion> { self.0.object_motion(o) }
///     fn carrier_at(&self, o: ObjectId, t: f64) -> Option<BodyId> { self.0.carrier_at(o, t) }
///     fn absolute_motion(&self, b: BodyId) -> Option<&BodyMotion> { self.0.absolute_motion(b) }
///     fn clone_box(&self) -> Box<dyn DeckDetector> { Box::new(self.clone()) }
/// }
///
/// let queries = Arc::new(AtomicUsize::new(0));
/// let counter = Arc::clone(&queries);
/// let strategies = Strategies {
///     detector: DetectorFactory::new(move |scene, state| {
///         Ok(Box::new(Counting(SweepPrune::new(scene, state)?, Arc::clone(&counter))))
///     }),
///     ..Strategies::default()
/// };
/// let engine = Engine::with_strategies(default_scene(), Config::default(), strategies)?;
/// engine.plan_and_commit("move liha x=340mm", 0.0)?;
/// engine.plan_and_commit("move liha/1 z=20mm", 0.0)?;
/// engine.plan_and_commit("move liha/1 x=500mm z=80mm", 0.0)?; // over the 1000 µl tip rack
/// assert!(queries.load(Ordering::Relaxed) > 0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone)]
pub struct Strategies {
    /// Where a straight leg is blocked, the evading points, waits and blocker moves to try
    /// (§2.4.4).
    pub resolver: Arc<dyn Resolver + Send + Sync>,
    /// How a route's corners are smoothed; `None` stops at every corner.
    pub smoother: Option<Arc<dyn Smoother + Send + Sync>>,
    /// How the lazy waypoint map is searched (§4).
    pub traversal: Arc<dyn DynTraversal<Stop<MapPosition>>>,
    /// The collision detector every leg, wait and smoothed route is checked with (§2.3);
    /// `gantry_detect::SweepPrune` by default.
    pub detector: DetectorFactory,
}

impl Strategies {
    /// The strategies `config` names: its traversal, its smoothing, and the function resolver with
    /// its minimal distance, wait slack and division of cost.
    pub fn from_config(config: &Config) -> Strategies {
        Strategies {
            resolver: Arc::new(FunctionResolver::new(ResolveConfig {
                margin: config.min_distance,
                wait_slack: config.wait_slack,
                division: config.division,
            })),
            smoother: config
                .smoothing
                .map(|s| -> Arc<dyn Smoother + Send + Sync> { Arc::from(s.smoother()) }),
            traversal: Arc::new(config.traversal),
            detector: DetectorFactory::sweep_prune(),
        }
    }
}

impl Default for Strategies {
    fn default() -> Self {
        Strategies::from_config(&Config::default())
    }
}

impl fmt::Debug for Strategies {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Strategies")
            .field("traversal", &self.traversal.name())
            .field("smoother", &self.smoother.is_some())
            .field("detector", &self.detector)
            .finish_non_exhaustive()
    }
}
