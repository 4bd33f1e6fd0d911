//! Driving the targets on stable: the committed corpus (`fuzz/corpus/<target>/`: hand-written seeds,
//! numbers at every edge, and each finding kept as a `regression-*` input), then inputs generated
//! from it by a seeded mutator — byte flips, cuts, duplications, splices of two entries, and
//! insertions of the tokens each input language is made of (commands, axes, units, separators, NaN,
//! infinities, 1e308, −0, huge and tiny numbers). Not coverage-guided like libFuzzer, but the same
//! target functions, deterministic, and bounded, so the test command runs it on every change.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use crate::Target;

/// A small seeded generator (xorshift64*): the generated inputs are a function of the seed alone.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed` (any value; 0 is mapped to a non-zero state).
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }

    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Numbers at the edges, which the mutator puts in place of numbers and inserts anywhere.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "infinity",
    "1.7976931348623157e308",
    "9007199254740993",
    "0.1",
    "1e3",
    "00",
    ".5",
    "5.",
    "-",
    "+",
    "1_000",
    "0x10",
];

/// Tokens the mutator inserts, per target: what the input language is made of, and edge numbers.
pub fn dictionary(target: Target) -> Vec<&'static str> {
    let words: &[&str] = match target {
        Target::Request => &[
            "move ",
            "take ",
            "free ",
            "liha",
            "liha/1",
            "liha/8",
            "roma",
            "roma/1",
            "mca96",
            "mca96/1",
            "plate_1",
            "site_g23_2",
            " x=",
            " y=",
            " z=",
            " x+=",
            " z-=",
            " z+=-",
            "mm",
            "cm",
            "m",
            "km",
            "um",
            "µm",
            "dm",
            "ml",
            "mm/s",
            "cm/s",
            "mm/s2",
            " speed=",
            " accel=",
            " priority=",
            "; ",
            ",",
            ", ",
            "=",
            " ",
            "\t",
            "\n",
            "#",
            "\u{0}",
            "é",
            "1e308",
            "NaN",
            "-0",
            "inf",
            "932",
            "62.1",
            "346.5",
            "244.2",
            "1077",
        ],
        Target::Scene => &[
            "[[device]]\n",
            "[[object]]\n",
            "id = \"a\"\n",
            "parent = \"a\"\n",
            "mount = [0.0, 0.0, 0.0]\n",
            "box = { min = [0.0, 0.0, 0.0], max = [0.0, 0.0, 0.0] }\n",
            "axes.x = { range = [0.0, 1e308], v_max = 1e308, a_max = 5e-324 }\n",
            "axes.y = { range = [-0.0, 0.0], v_max = 1.0, a_max = 1.0 }\n",
            "home = { x = 0.0 }\n",
            "clearance = 1e308\n",
            "gripper = true\n",
            "movable = true\n",
            "min = [",
            "max = [",
            "deck = { min = [0.0, 0.0, 0.0], max = [1e308, 1e308, 1e308] }\n",
            "nan",
            "inf",
            "-inf",
            "1e308",
            "-0.0",
            "5e-324",
            ", ",
            "]",
            "}",
            "\"",
            "=",
        ],
        Target::Script => &[
            "move liha x=600mm\n",
            "@0.2 ",
            "@1e308 ",
            "@0 ",
            "@-1 ",
            "@1.5ms ",
            "@nan ",
            "@inf ",
            "pause ",
            "resume ",
            "abort ",
            "fault ",
            "wait\n",
            "stall",
            "encoder",
            "drive",
            "drift",
            " x 0.5%",
            " y 30%",
            "liha",
            "roma",
            "roma/1",
            "mca96",
            "liha/3",
            "move roma y=300mm\n",
            "move plate_1, site_g23_2\n",
            "take roma/1 plate_1\n",
            "free roma/1\n",
            "\n",
            "# ",
            " x=",
            " z-=",
            "mm",
            "s",
            "ms",
        ],
        Target::Api => &[
            "POST /api/moves ",
            "GET /api/moves/1",
            "GET /api/moves/2?wait=1",
            "?wait=",
            "POST /api/moves/1/pause",
            "POST /api/moves/1/resume",
            "POST /api/moves/1/abort",
            "POST /api/moves/999999999999999999999/abort",
            "PUT /api/objects/plate_1 ",
            "PUT /api/objects/tips_1 ",
            "POST /api/spline ",
            "GET /api/state",
            "GET /api/paths",
            "GET /api/scene",
            "GET /api/report",
            "GET /api/report/executed",
            "GET /api/nope",
            "DELETE /api/moves",
            "!POST /api/moves ",
            "advance 0.3\n",
            "advance 1e308\n",
            "{\"request\": \"move liha x=600mm\"}",
            "{\"request\": \"move roma y=300mm; move liha x=200mm\"}",
            "{\"request\": \"move plate_1, site_g23_2\"}",
            "{\"request\": 5}",
            "{\"request\": null}",
            "{\"min\": [0, 0, 0], \"max\": [1, 1, 1]}",
            "{\"points\": [[0, 0], [1, 1], [2, 0]]}",
            "{\"points\": [[0, 0], [0, 1]]}",
            "{}",
            "[]",
            "{\"",
            "\"}",
            "\n",
            " ",
            ",",
            ":",
            "[",
            "]",
            "1e999",
            "-1e999",
        ],
    };
    words.iter().chain(NUMBERS).copied().collect()
}

/// The committed corpus directory of a target.
pub fn corpus_dir(target: Target) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(target.name())
}

/// The committed corpus of a target, sorted by file name.
pub fn corpus(target: Target) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(corpus_dir(target)) {
        for e in entries.flatten() {
            let path = e.path();
            if path.is_file() {
                if let Ok(bytes) = std::fs::read(&path) {
                    let name = e.file_name().to_string_lossy().into_owned();
                    out.push((name, bytes));
                }
            }
        }
    }
    out.sort();
    out
}

/// One generated input: a corpus entry with one to four mutations.
pub fn mutate(rng: &mut Rng, dict: &[&str], corpus: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut data = if corpus.is_empty() {
        Vec::new()
    } else {
        corpus[rng.below(corpus.len())].1.clone()
    };
    for _ in 0..1 + rng.below(4) {
        let at = if data.is_empty() {
            0
        } else {
            rng.below(data.len() + 1)
        };
        match rng.below(8) {
            0 if !data.is_empty() => {
                let i = rng.below(data.len());
                data[i] ^= 1 << rng.below(8);
            }
            1 if !data.is_empty() => {
                let end = (at + 1 + rng.below(16)).min(data.len());
                data.drain(at.min(end)..end);
            }
            2 if !data.is_empty() => {
                let end = (at + 1 + rng.below(32)).min(data.len());
                let piece = data[at.min(end)..end].to_vec();
                data.splice(at..at, piece);
            }
            3 if corpus.len() > 1 => {
                let other = &corpus[rng.below(corpus.len())].1;
                let from = rng.below(other.len() + 1);
                data.truncate(at);
                data.extend_from_slice(&other[from..]);
            }
            4 => {
                // Replace a run of digits with an edge number.
                if let Some(start) = (at..data.len()).find(|&i| data[i].is_ascii_digit()) {
                    let end = (start..data.len())
                        .find(|&i| !(data[i].is_ascii_digit() || data[i] == b'.'))
                        .unwrap_or(data.len());
                    let n = NUMBERS[rng.below(NUMBERS.len())];
                    data.splice(start..end, n.bytes());
                }
            }
            _ if !dict.is_empty() => {
                let token = dict[rng.below(dict.len())];
                data.splice(at..at, token.bytes());
            }
            _ => {}
        }
    }
    data.truncate(crate::MAX_INPUT);
    data
}

/// What a drive did.
#[derive(Clone, Debug, Default)]
pub struct Drive {
    /// Corpus inputs run.
    pub corpus: usize,
    /// Generated inputs run.
    pub generated: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// Runs a target on its whole corpus, then on `generated` inputs from `seed`. A panic of the target
/// propagates (it is the finding), after the failing input has been printed to stderr with its
/// origin, so it can be added to the corpus as a `regression-*` file.
pub fn drive(target: Target, generated: usize, seed: u64) -> Drive {
    let start = Instant::now();
    let corpus = corpus(target);
    for (name, data) in &corpus {
        run_one(target, &format!("corpus/{}/{name}", target.name()), data);
    }
    let mut rng = Rng::new(seed);
    let dict = dictionary(target);
    for k in 0..generated {
        let data = mutate(&mut rng, &dict, &corpus);
        run_one(
            target,
            &format!("generated input {k} of seed {seed}"),
            &data,
        );
    }
    Drive {
        corpus: corpus.len(),
        generated,
        seconds: start.elapsed().as_secs_f64(),
    }
}

fn run_one(target: Target, origin: &str, data: &[u8]) {
    struct Report<'a>(&'a str, &'a [u8], Target);
    impl Drop for Report<'_> {
        fn drop(&mut self) {
            if std::thread::panicking() {
                eprintln!(
                    "fuzz target `{}` failed on {}: {:?}",
                    self.2.name(),
                    self.0,
                    String::from_utf8_lossy(self.1)
                );
            }
        }
    }
    let _report = Report(origin, data, target);
    target.run(data);
}

/// `main` of a fuzz target built on stable: `[FILE…] [--generate N] [--seed S]`; without files it
/// runs the committed corpus.
pub fn main(target: Target) -> ExitCode {
    let mut files = Vec::new();
    let (mut generate, mut seed) = (0usize, 1u64);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |what: &str| -> Option<u64> {
            let v = args.next()?.parse().ok();
            if v.is_none() {
                eprintln!("{what} needs a whole number");
            }
            v
        };
        match a.as_str() {
            "--generate" => match value("--generate") {
                Some(n) => generate = n as usize,
                None => return ExitCode::from(2),
            },
            "--seed" => match value("--seed") {
                Some(s) => seed = s,
                None => return ExitCode::from(2),
            },
            _ => files.push(a),
        }
    }
    if !files.is_empty() {
        for f in &files {
            match std::fs::read(f) {
                Ok(data) => run_one(target, f, &data),
                Err(e) => {
                    eprintln!("{f}: {e}");
                    return ExitCode::from(2);
                }
            }
        }
        println!("{}: {} file(s) ok", target.name(), files.len());
        return ExitCode::SUCCESS;
    }
    let d = drive(target, generate, seed);
    println!(
        "{}: {} corpus + {} generated inputs (seed {seed}) ok in {:.1} s ({:.0} execs/s)",
        target.name(),
        d.corpus,
        d.generated,
        d.seconds,
        (d.corpus + d.generated) as f64 / d.seconds.max(1e-9)
    );
    ExitCode::SUCCESS
}
