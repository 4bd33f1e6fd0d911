//! `gantry`: the command-line program. Bad input (a request, a scene file, spline points) prints the
//! reason on stderr and exits with code 2; other failures exit with 1.

mod cmd_plan;
mod cmd_scene;
mod cmd_serve;
mod cmd_spline;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use gantry_dsl::{Action, MoveRequest, RequestConfig};
use gantry_engine::{parse_request, SceneCatalogue};
use gantry_geometry::{default_scene, load_scene, Axis, Scene};

/// Plans and runs collision-free parallel moves for the arms of a liquid-handling deck.
#[derive(Parser)]
#[command(name = "gantry", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and resolve a move request against a scene (home state) and print the requests.
    Parse {
        /// Scene file (TOML); the embedded EVO 150 deck when absent.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// The request, e.g. "move liha/1 x=300mm z+=2cm; move roma y=120mm".
        request: String,
    },
    /// Print a scene's bodies (own axes, merged ranges) and objects.
    Scene {
        /// Scene file (TOML); the embedded EVO 150 deck when absent.
        file: Option<PathBuf>,
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Plan a request from the scene's home state at t = 0 without executing it.
    Plan {
        /// Scene file (TOML); the embedded EVO 150 deck when absent.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Print the trajectory report (docs/trajectory-format.md) instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        strategies: StrategyArgs,
        /// The request, e.g. "move liha/1 x=760mm z=30mm".
        request: String,
    },
    /// Execute a script on simulated controllers through the live path and print what ran: one
    /// request per line, `@1.5` runs a line at clock time 1.5 s, `pause|resume|abort DEVICE` and
    /// `fault DEVICE stall|encoder|drive` act on the device's current move, `fault DEVICE drift
    /// [AXIS] [SHARE%]` makes an axis fall short of its command from its next standstill, `wait`
    /// waits for everything before it, `#` starts a comment. Exit code 3 when a line could not be carried
    /// out when its time came (the run goes on).
    Run {
        /// Scene file (TOML); the embedded EVO 150 deck when absent.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Print the report of what ran (docs/trajectory-format.md) instead of the summary.
        #[arg(long)]
        json: bool,
        /// Run in real time sped up by this factor instead of in virtual time.
        #[arg(long)]
        speed: Option<f64>,
        #[command(flatten)]
        strategies: StrategyArgs,
        /// The script file.
        script: PathBuf,
    },
    /// Run a built-in protocol on the default deck in real time and show the devices live.
    Demo {
        /// Time scale: 2 runs twice as fast as real time.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
    },
    /// Serve the engine on simulated controllers: the JSON API (docs/api.md), its event stream and
    /// the thesis' tools in the browser (Object Viewer, Move Tool, Spline Tool).
    Serve {
        /// Scene file (TOML); the embedded EVO 150 deck when absent.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Address to listen on; only loopback unless --allow-remote is given.
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: std::net::SocketAddr,
        /// Time scale of the simulated controllers: 2 runs twice as fast as real time.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Allow an address other than loopback (anyone who reaches it can move the arms).
        #[arg(long)]
        allow_remote: bool,
    },
    /// Print the natural cubic spline through points "x,y x,y ...".
    Spline {
        /// The points, e.g. "1,5 2,3 3,3 4,6 5,9 6,6" (a first x may be negative: "-5,3 0,1").
        #[arg(allow_hyphen_values = true)]
        points: String,
        /// Print JSON with full f64 precision.
        #[arg(long)]
        json: bool,
    },
}

/// How `plan` and `run` search and smooth (engine `Config::traversal` and `Config::smoothing`).
#[derive(clap::Args, Clone, Copy, Debug)]
struct StrategyArgs {
    /// The search over the waypoint map.
    #[arg(long, value_enum, default_value_t = Search::Astar)]
    search: Search,
    /// How route corners are rounded.
    #[arg(long, value_enum, default_value_t = Smoothing::Spline)]
    smoothing: Smoothing,
}

/// The search strategies (thesis chapter 4).
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Search {
    /// Dijkstra's algorithm.
    Dijkstra,
    /// A* with the time-optimal lower bound (the default).
    Astar,
    /// Iterative deepening A*.
    Idastar,
    /// Fringe search.
    Fringe,
}

/// The smoothing strategies (thesis §2.4.7).
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Smoothing {
    /// Natural cubic splines through the corners (the default).
    Spline,
    /// Sinus edges at the corners.
    Sinus,
    /// Sharp corners: the arm stops at every corner.
    Sharp,
}

impl StrategyArgs {
    fn config(self) -> gantry_engine::Config {
        use gantry_pathfind::SearchStrategy as Strategy;
        use gantry_spline::{SmoothingConfig, SmoothingStrategy as Smoother};
        let traversal = match self.search {
            Search::Dijkstra => Strategy::Dijkstra,
            Search::Astar => Strategy::AStar,
            Search::Idastar => Strategy::IdaStar,
            Search::Fringe => Strategy::Fringe,
        };
        let strategy = match self.smoothing {
            Smoothing::Spline => Smoother::NaturalSpline,
            Smoothing::Sinus => Smoother::SinusEdges,
            Smoothing::Sharp => Smoother::SharpCorners,
        };
        gantry_engine::Config {
            traversal,
            smoothing: Some(SmoothingConfig {
                strategy,
                ..SmoothingConfig::default()
            }),
            ..gantry_engine::Config::default()
        }
    }
}

/// Bad input: printed as is, exit code 2.
struct BadInput(String);

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(out) => {
            print!("{out}");
            ExitCode::SUCCESS
        }
        Err(Failure::Partial(out)) => {
            print!("{out}");
            ExitCode::from(3)
        }
        Err(Failure::BadInput(BadInput(msg))) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
        Err(Failure::Other(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

pub(crate) enum Failure {
    BadInput(BadInput),
    /// The command ran, but not everything it was asked could be done: print, exit code 3.
    Partial(String),
    Other(anyhow::Error),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

pub(crate) fn bad(msg: impl ToString) -> Failure {
    Failure::BadInput(BadInput(msg.to_string()))
}

fn scene_from(path: Option<&PathBuf>) -> Result<Scene, Failure> {
    match path {
        None => Ok(default_scene()),
        Some(p) => load_scene(p).map_err(bad),
    }
}

fn run(cli: Cli) -> Result<String, Failure> {
    match cli.command {
        Command::Parse {
            scene,
            json,
            request,
        } => {
            let scene = scene_from(scene.as_ref())?;
            let state = scene.home_state();
            let catalogue = SceneCatalogue::new(&scene, &state);
            let requests =
                parse_request(&request, &catalogue, &RequestConfig::default()).map_err(bad)?;
            Ok(render_requests(&scene, &request, &requests, json)?)
        }
        Command::Scene { file, json } => {
            let scene = scene_from(file.as_ref())?;
            Ok(cmd_scene::render(&scene, json)?)
        }
        Command::Spline { points, json } => cmd_spline::run(&points, json).map_err(bad),
        Command::Plan {
            scene,
            json,
            strategies,
            request,
        } => cmd_plan::plan(
            scene_from(scene.as_ref())?,
            strategies.config(),
            &request,
            json,
        ),
        Command::Serve {
            scene,
            addr,
            speed,
            allow_remote,
        } => cmd_serve::serve(scene_from(scene.as_ref())?, addr, speed, allow_remote),
        Command::Demo { speed } => cmd_plan::demo(default_scene(), speed),
        Command::Run {
            scene,
            json,
            speed,
            strategies,
            script,
        } => {
            let text = std::fs::read_to_string(&script)
                .map_err(|e| bad(format!("cannot read script {}: {e}", script.display())))?;
            cmd_plan::run(
                scene_from(scene.as_ref())?,
                strategies.config(),
                &script.display().to_string(),
                &text,
                json,
                speed,
            )
        }
    }
}

fn render_requests(
    scene: &Scene,
    text: &str,
    requests: &[MoveRequest],
    json: bool,
) -> anyhow::Result<String> {
    let body = |h: gantry_dsl::BodyHandle| scene.body(SceneCatalogue::body_id(h)).id.clone();
    let object = |h: gantry_dsl::ObjectHandle| {
        scene.objects[SceneCatalogue::object_id(h).index()]
            .id
            .clone()
    };
    if json {
        let items: Vec<serde_json::Value> = requests
            .iter()
            .map(|r| {
                let mut v = match &r.action {
                    Action::Move { body: b, targets } => {
                        let t: serde_json::Map<String, serde_json::Value> = Axis::ALL
                            .into_iter()
                            .filter_map(|a| targets[a.index()].map(|v| (a.name().to_owned(), v.into())))
                            .collect();
                        serde_json::json!({"action": "move", "device": body(*b), "targets": t})
                    }
                    Action::Take { body: b, object: o } => {
                        serde_json::json!({"action": "take", "device": body(*b), "object": object(*o)})
                    }
                    Action::Free { body: b, object: o } => {
                        serde_json::json!({"action": "free", "device": body(*b), "object": o.map(object)})
                    }
                    Action::TakeTip { body: b, object: o, spot } => serde_json::json!({
                        "action": "take_tip", "device": body(*b), "object": object(*o), "spot": spot_name(*spot)
                    }),
                    Action::DropTip { body: b, object: o, spot } => serde_json::json!({
                        "action": "drop_tip", "device": body(*b), "object": object(*o), "spot": spot_name(*spot)
                    }),
                    Action::Transfer { object: o, destination } => serde_json::json!({
                        "action": "transfer", "object": object(*o), "destination": object(*destination)
                    }),
                };
                v["speed"] = r.speed.into();
                v["accel"] = r.accel.into();
                v["priority"] = r.priority.into();
                v["text"] = text[r.span].into();
                v
            })
            .collect();
        let out = serde_json::json!({ "unit": "mm", "group": items });
        return Ok(format!("{}\n", serde_json::to_string_pretty(&out)?));
    }
    let mut out = String::new();
    if requests.len() > 1 {
        out.push_str(&format!(
            "one group of {} statements, started together:\n",
            requests.len()
        ));
    }
    for r in requests {
        let line = match &r.action {
            Action::Move { body: b, targets } => {
                let t: Vec<String> = Axis::ALL
                    .into_iter()
                    .filter_map(|a| {
                        targets[a.index()].map(|v| format!("{a} = {} mm", cmd_plan::n(v)))
                    })
                    .collect();
                format!("move {}: {}", body(*b), t.join(", "))
            }
            Action::Take { body: b, object: o } => {
                format!("take {}: grip {}", body(*b), object(*o))
            }
            Action::Free { body: b, object: o } => match o {
                Some(o) => format!("free {}: release {}", body(*b), object(*o)),
                None => format!("free {}: release what it holds", body(*b)),
            },
            Action::TakeTip {
                body: b,
                object: o,
                spot,
            } => format!(
                "take {}: the tip in {}:{}",
                body(*b),
                object(*o),
                spot_name(*spot)
            ),
            Action::DropTip {
                body: b,
                object: o,
                spot,
            } => format!(
                "free {}: drop its tip into {}:{}",
                body(*b),
                object(*o),
                spot_name(*spot)
            ),
            Action::Transfer {
                object: o,
                destination,
            } => format!(
                "transfer {} to {} (device chosen by the engine)",
                object(*o),
                object(*destination)
            ),
        };
        let mut extra = vec![format!("priority {}", r.priority)];
        if let Some(s) = r.speed {
            extra.push(format!("speed {} mm/s", cmd_plan::n(s)));
        }
        if let Some(a) = r.accel {
            extra.push(format!("accel {} mm/s^2", cmd_plan::n(a)));
        }
        out.push_str(&format!("{line}  ({})\n", extra.join(", ")));
    }
    Ok(out)
}

/// A spot's name (`A1`) from its row and column (0-based).
fn spot_name(spot: [u32; 2]) -> String {
    gantry_geometry::OpeningIndex {
        row: spot[0],
        column: spot[1],
    }
    .name()
}
