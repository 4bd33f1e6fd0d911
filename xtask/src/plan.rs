//! `cargo xtask test-plan`: build every test target once, run each test binary, the doc tests and the
//! benches in test mode, map test names to thesis test ids, and write the chapter-10 style report.
//!
//! Test names carry their thesis ids (`uc_t02_km_conversions` → UC-T02, `lmt_t05_01_goal_b` →
//! LMT-T05-01, `csi_p_t08_…` → CSI-P-T08). An id passes when every test carrying it passes; an id of
//! the thesis plan without any test is reported as "Not implemented" (not a failure: later issues add
//! them). An id whose tests were all ignored is "Skipped" with the reason the test binary printed
//! (the browser tests, BC-T01 … BC-T13, say so and name the install command where Chromium is
//! missing). Notes come from the `[notes]` table of each crate's `test-plan.toml`.
//!
//! Workspace checks that are no tests run first and get a row each under "Workspace checks":
//! `TIDY` is `cargo xtask tidy` (crate graph and duplicated public names, no compile); a failing
//! check fails the test plan like a failing test.

use crate::root;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{bail, Context, Result};

/// The thesis plan (chapter 9) in report order: group title, ids.
fn thesis_plan() -> Vec<(&'static str, Vec<String>)> {
    let range = |prefix: &str, n: u32| {
        (1..=n)
            .map(|i| format!("{prefix}-T{i:02}"))
            .collect::<Vec<_>>()
    };
    let mut lmt: Vec<String> = ["LMT-T01", "LMT-T02", "LMT-T03", "LMT-T04"]
        .map(String::from)
        .to_vec();
    lmt.extend((1..=6).map(|i| format!("LMT-T05-{i:02}")));
    lmt.extend(["LMT-T06", "LMT-T07", "LMT-T08", "LMT-T09", "LMT-P-T10"].map(String::from));
    let mut csi = range("CSI", 7);
    csi.extend(["CSI-P-T08", "CSI-P-T09"].map(String::from));
    vec![
        ("Logical Map Traversal Test Results (§9.1.1)", lmt),
        (
            "Collision Resolution Test Results (§9.1.2)",
            range("CR", 31),
        ),
        ("Cubic Spline Interpolation Test Results (§9.1.3)", csi),
        ("Unit Conversion Tests (§9.2)", range("UC", 5)),
        ("Spline Tool Browser Compatibility (§9.3)", range("BC", 13)),
        ("Parser Tests (§9.4)", range("P", 3)),
    ]
}

/// The thesis id a test function name carries, if any.
fn thesis_id(test_name: &str) -> Option<String> {
    let last = test_name.rsplit("::").next()?;
    let mut parts = last.split('_');
    let group = parts.next()?;
    let group = match group {
        "lmt" | "cr" | "csi" | "uc" | "p" | "bc" => group.to_ascii_uppercase(),
        _ => return None,
    };
    let mut next = parts.next()?;
    let perf = next == "p";
    if perf {
        next = parts.next()?;
    }
    let num = next.strip_prefix('t')?;
    if num.len() != 2 || !num.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let mut id = format!("{group}-{}T{num}", if perf { "P-" } else { "" });
    if let Some(sub) = parts.next() {
        if sub.len() == 2 && sub.bytes().all(|b| b.is_ascii_digit()) {
            id.push('-');
            id.push_str(sub);
        }
    }
    Some(id)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    Ok,
    Failed,
    Ignored,
}

#[derive(Debug)]
struct TestRun {
    /// Package the test belongs to.
    package: String,
    /// Full test name as libtest prints it.
    name: String,
    outcome: Outcome,
    /// Why it was ignored, when the binary said (`test x ... ignored, <reason>`).
    reason: Option<String>,
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root());
    proptest_seed(&mut c);
    c
}

/// Property tests draw their cases from one fixed seed in the test plan, so a run is reproducible
/// and CI cannot turn red by the luck of the draw; set `PROPTEST_RNG_SEED` yourself to explore
/// other cases (`PROPTEST_RNG_SEED=7 cargo xtask test-plan`).
fn proptest_seed(cmd: &mut Command) {
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        cmd.env("PROPTEST_RNG_SEED", "20091213");
    }
}

/// Parses libtest's `test NAME ... ok|FAILED|ignored[, reason]` lines.
fn parse_line(line: &str) -> Option<(String, Outcome, Option<String>)> {
    let rest = line.strip_prefix("test ")?;
    let (name, result) = rest.split_once(" ... ")?;
    let (outcome, reason) = match result.trim() {
        "ok" => (Outcome::Ok, None),
        "FAILED" => (Outcome::Failed, None),
        r if r.starts_with("ignored") => (
            Outcome::Ignored,
            r.strip_prefix("ignored, ")
                .map(|why| why.trim().to_owned())
                .filter(|why| !why.is_empty()),
        ),
        _ => return None,
    };
    Some((name.trim().to_owned(), outcome, reason))
}

struct Binary {
    package: String,
    target: String,
    executable: PathBuf,
    manifest_dir: PathBuf,
}

/// Builds every test target of the workspace once and lists the test executables.
fn build_tests() -> Result<Vec<Binary>> {
    eprintln!("test-plan: building all test targets (cargo test --workspace --no-run)");
    let out = cargo()
        .args([
            "test",
            "--workspace",
            "--no-run",
            "--message-format=json-render-diagnostics",
        ])
        .stderr(Stdio::inherit())
        .output()
        .context("running cargo")?;
    if !out.status.success() {
        bail!("the tests do not build (see the compiler output above)");
    }
    let mut bins = Vec::new();
    for line in out.stdout.split(|b| *b == b'\n') {
        let Ok(v) = serde_json::from_slice::<serde_json::Value>(line) else {
            continue;
        };
        if v["reason"] != "compiler-artifact" || v["profile"]["test"] != true {
            continue;
        }
        let Some(exe) = v["executable"].as_str() else {
            continue;
        };
        let manifest = PathBuf::from(v["manifest_path"].as_str().unwrap_or_default());
        let package = v["package_id"]
            .as_str()
            .and_then(package_name)
            .unwrap_or_else(|| "?".into());
        bins.push(Binary {
            package,
            target: v["target"]["name"].as_str().unwrap_or("?").to_owned(),
            executable: PathBuf::from(exe),
            manifest_dir: manifest
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_else(root),
        });
    }
    bins.sort_by(|a, b| (&a.package, &a.target).cmp(&(&b.package, &b.target)));
    Ok(bins)
}

/// Package name from a cargo package id (`path+file:///…/crates/dsl#gantry-dsl@0.1.0` or the older
/// `gantry-dsl 0.1.0 (path+file://…)` form).
fn package_name(id: &str) -> Option<String> {
    if let Some((_, tail)) = id.rsplit_once('#') {
        let name = tail.split('@').next()?;
        if name.chars().next()?.is_ascii_digit() {
            // `…/crates/dsl#0.1.0`: the package name is the folder name.
            return id.rsplit_once('#')?.0.rsplit('/').next().map(str::to_owned);
        }
        return Some(name.to_owned());
    }
    id.split(' ').next().map(str::to_owned)
}

/// Runs a command, echoing nothing but collecting the test lines; returns the exit success and the
/// lines of output (for failure details).
fn run_collect(mut cmd: Command, label: &str) -> Result<(bool, Vec<String>)> {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {label}"))?;
    let stderr = child.stderr.take().expect("piped");
    let err_thread = std::thread::spawn(move || {
        BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
            .collect::<Vec<_>>()
    });
    let mut lines: Vec<String> = BufReader::new(child.stdout.take().expect("piped"))
        .lines()
        .map_while(Result::ok)
        .collect();
    lines.extend(err_thread.join().unwrap_or_default());
    let ok = child.wait()?.success();
    Ok((ok, lines))
}

pub fn run(args: &[String]) -> Result<bool> {
    let skip_benches = args.iter().any(|a| a == "--skip-benches");
    if let Some(a) = args.iter().find(|a| *a != "--skip-benches") {
        bail!("unknown option `{a}`; test-plan takes only --skip-benches");
    }
    let started = std::time::Instant::now();
    // The tidy check first: it compiles nothing and answers in a fraction of a second.
    eprintln!("test-plan: cargo xtask tidy (crate graph, duplicated public names)");
    let tidy = crate::tidy::check()?;
    for v in &tidy.violations {
        eprintln!("    {v}");
    }
    let checks = vec![Check {
        id: "TIDY",
        note: format!(
            "`cargo xtask tidy`: the crate dependency rules of docs/ARCHITECTURE.md and one \
             public name per concept ({} pending renames)",
            tidy.pending.len()
        ),
        problems: tidy.violations.len(),
    }];
    let bins = build_tests()?;
    let mut runs: Vec<TestRun> = Vec::new();
    let mut failures: Vec<String> = checks
        .iter()
        .filter(|c| c.problems > 0)
        .map(|c| format!("{} ({} problems)", c.id, c.problems))
        .collect();
    let total = bins.len();
    for (i, b) in bins.iter().enumerate() {
        let mut cmd = Command::new(&b.executable);
        proptest_seed(&mut cmd);
        cmd.current_dir(&b.manifest_dir)
            .env("CARGO_MANIFEST_DIR", &b.manifest_dir)
            .args(["--color", "never", "--test-threads", "2"]);
        let (ok, lines) = run_collect(cmd, &b.executable.display().to_string())?;
        let before = runs.len();
        for l in &lines {
            if let Some((name, outcome, reason)) = parse_line(l) {
                runs.push(TestRun {
                    package: b.package.clone(),
                    name,
                    outcome,
                    reason,
                });
            }
        }
        let passed = runs[before..]
            .iter()
            .filter(|r| r.outcome == Outcome::Ok)
            .count();
        let failed = runs[before..]
            .iter()
            .filter(|r| r.outcome == Outcome::Failed)
            .count();
        eprintln!(
            "test-plan: [{}/{total}] {} ({}): {passed} passed, {failed} failed",
            i + 1,
            b.package,
            b.target
        );
        if !ok {
            failures.push(format!("{} ({})", b.package, b.target));
            if failed == 0 {
                // The binary failed without a failing test line (crash, abort): show its output.
                for l in lines.iter().rev().take(30).rev() {
                    eprintln!("    {l}");
                }
            }
            // The first few panic locations (proptest shrinking repeats them many times), and
            // after a custom harness' `---- name ----` the reason it printed below it (the
            // browser tests fail with a message, not a panic).
            let mut shown: Vec<&String> = Vec::new();
            for (k, l) in lines.iter().enumerate() {
                if !(l.contains("panicked") || l.starts_with("---- ")) {
                    continue;
                }
                if shown.len() < 8 && !shown.contains(&l) {
                    eprintln!("    {l}");
                    shown.push(l);
                    if l.starts_with("---- ") && l.ends_with(" ----") {
                        for why in lines[k + 1..].iter().take_while(|w| !w.is_empty()).take(4) {
                            eprintln!("      {why}");
                        }
                    }
                }
            }
        }
    }

    eprintln!("test-plan: doc tests (cargo test --workspace --doc)");
    let mut doc = cargo();
    doc.args([
        "test",
        "--workspace",
        "--doc",
        "--color",
        "never",
        "--",
        "--color",
        "never",
    ]);
    let (doc_ok, lines) = run_collect(doc, "cargo test --doc")?;
    let mut package = String::from("?");
    for l in &lines {
        if let Some(p) = l.trim().strip_prefix("Doc-tests ") {
            package = p.replace('_', "-");
        } else if let Some((name, outcome, reason)) = parse_line(l) {
            runs.push(TestRun {
                package: package.clone(),
                name: format!("doc: {name}"),
                outcome,
                reason,
            });
        }
    }
    if !doc_ok {
        failures.push("doc tests".into());
        for l in lines
            .iter()
            .filter(|l| l.contains("panicked") || l.starts_with("error"))
        {
            eprintln!("    {l}");
        }
    }

    let benches_ok = if skip_benches {
        None
    } else {
        eprintln!("test-plan: benches in test mode (cargo test --benches -p gantry-benches)");
        let mut b = cargo();
        b.args([
            "test",
            "--benches",
            "-p",
            "gantry-benches",
            "--color",
            "never",
        ]);
        let (ok, lines) = run_collect(b, "cargo test --benches")?;
        if !ok {
            failures.push("benches (cargo test --benches)".into());
            for l in lines.iter().rev().take(20).rev() {
                eprintln!("    {l}");
            }
        }
        Some(ok)
    };

    let notes = read_notes()?;
    let report = render(&runs, &checks, &notes, &failures, benches_ok)?;
    let dir = root().join("target").join("test-plan");
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("report.md");
    std::fs::write(&path, &report.text)?;

    let passed = runs.iter().filter(|r| r.outcome == Outcome::Ok).count();
    let failed = runs.iter().filter(|r| r.outcome == Outcome::Failed).count();
    let ignored = runs
        .iter()
        .filter(|r| r.outcome == Outcome::Ignored)
        .count();
    let mut out = std::io::stdout().lock();
    writeln!(out, "\ntest plan (thesis chapter 9):")?;
    for (group, s, f, n, k) in &report.groups {
        let skipped = if *k > 0 {
            format!(", {k} skipped")
        } else {
            String::new()
        };
        writeln!(
            out,
            "  {group}: {s} success, {f} failure, {n} not implemented{skipped}"
        )?;
    }
    for (id, why) in &report.skipped {
        writeln!(out, "  skipped {id}: {why}")?;
    }
    for f in &failures {
        writeln!(out, "  FAILED: {f}")?;
    }
    writeln!(out, "report: {}", path.display())?;
    writeln!(out, "time: {:.0} s", started.elapsed().as_secs_f64())?;
    writeln!(out, "{passed} passed, {failed} failed, {ignored} skipped")?;
    Ok(failures.is_empty() && failed == 0)
}

fn read_notes() -> Result<BTreeMap<String, String>> {
    #[derive(serde::Deserialize)]
    struct File {
        #[serde(default)]
        notes: BTreeMap<String, String>,
    }
    let mut notes = BTreeMap::new();
    let mut files = vec![root().join("tests").join("test-plan.toml")];
    for e in std::fs::read_dir(root().join("crates"))? {
        files.push(e?.path().join("test-plan.toml"));
    }
    files.sort();
    for f in files.into_iter().filter(|f| f.exists()) {
        let text = std::fs::read_to_string(&f)?;
        let file: File =
            toml::from_str(&text).with_context(|| format!("reading {}", f.display()))?;
        notes.extend(file.notes);
    }
    Ok(notes)
}

/// A workspace check that is no test binary (`cargo xtask tidy`), one row of the report.
struct Check {
    id: &'static str,
    note: String,
    /// How many problems it found (0: success).
    problems: usize,
}

struct Report {
    text: String,
    /// Per thesis group: title, successes, failures, not implemented, skipped.
    groups: Vec<(String, usize, usize, usize, usize)>,
    /// Skipped ids with the reason their tests gave.
    skipped: Vec<(String, String)>,
}

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(root())
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn render(
    runs: &[TestRun],
    checks: &[Check],
    notes: &BTreeMap<String, String>,
    failures: &[String],
    benches_ok: Option<bool>,
) -> Result<Report> {
    let mut by_id: BTreeMap<String, Vec<&TestRun>> = BTreeMap::new();
    for r in runs {
        if let Some(id) = thesis_id(&r.name) {
            by_id.entry(id).or_default().push(r);
        }
    }
    let date = git(&["log", "-1", "--format=%cd", "--date=format:%d.%m.%Y"]).unwrap_or_default();
    let today = Command::new("date")
        .arg("+%d.%m.%Y")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or(date);
    let mut rev = git(&["rev-parse", "--short", "HEAD"]).unwrap_or_else(|| "unknown".into());
    if git(&["status", "--porcelain"]).is_some_and(|s| !s.is_empty()) {
        rev.push_str(" (with uncommitted changes)");
    }
    let mut t = String::new();
    t.push_str(&format!("# Test Report {today}\n\n| | |\n|---|---|\n| Date | {today} |\n| Tester | cargo xtask test-plan |\n| Code Revision | {rev} |\n\n"));
    t.push_str("For detailed test descriptions refer to chapter 9 of the thesis (`../shared/spec/3d-robotic-engine-thesis.txt`).\n");
    let mut groups = Vec::new();
    let mut skipped = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for (title, ids) in thesis_plan() {
        t.push_str(&format!(
            "\n## {title}\n\n| Test | Notes | Result |\n|---|---|---|\n"
        ));
        let (mut s, mut f, mut n, mut k) = (0, 0, 0, 0);
        for id in ids {
            seen.insert(id.clone());
            let result = match by_id.get(&id) {
                None => {
                    n += 1;
                    "Not implemented".to_string()
                }
                Some(tests) if tests.iter().any(|r| r.outcome == Outcome::Failed) => {
                    f += 1;
                    let bad: Vec<&str> = tests
                        .iter()
                        .filter(|r| r.outcome == Outcome::Failed)
                        .map(|r| r.name.as_str())
                        .collect();
                    format!("Failure ({})", bad.join(", "))
                }
                Some(tests) if tests.iter().all(|r| r.outcome == Outcome::Ignored) => {
                    k += 1;
                    let why = tests
                        .iter()
                        .find_map(|r| r.reason.clone())
                        .unwrap_or_else(|| "ignored".to_string());
                    skipped.push((id.clone(), why.clone()));
                    format!("Skipped: {}", why.replace('|', "\\|"))
                }
                Some(tests) => {
                    s += 1;
                    if tests.len() > 1 {
                        format!("Success ({} tests)", tests.len())
                    } else {
                        "Success".to_string()
                    }
                }
            };
            let note = notes
                .get(&id)
                .map(|n| n.replace('|', "\\|"))
                .unwrap_or_default();
            t.push_str(&format!("| {id} | {note} | {result} |\n"));
        }
        groups.push((title.to_string(), s, f, n, k));
    }
    let extra: Vec<&String> = by_id.keys().filter(|id| !seen.contains(*id)).collect();
    if !extra.is_empty() {
        t.push_str("\n## Ids not in the thesis plan\n\n| Test | Notes | Result |\n|---|---|---|\n");
        for id in extra {
            let ok = by_id[id].iter().all(|r| r.outcome != Outcome::Failed);
            let note = notes.get(id).cloned().unwrap_or_default();
            t.push_str(&format!(
                "| {id} | {note} | {} |\n",
                if ok { "Success" } else { "Failure" }
            ));
        }
    }
    if !checks.is_empty() {
        t.push_str("\n## Workspace checks\n\n| Check | Notes | Result |\n|---|---|---|\n");
        for c in checks {
            let result = match c.problems {
                0 => "Success".to_string(),
                n => format!("Failure ({n} problems)"),
            };
            t.push_str(&format!(
                "| {} | {} | {result} |\n",
                c.id,
                c.note.replace('|', "\\|")
            ));
        }
    }
    t.push_str("\n## Own tests (all other tests, per crate)\n\n| Crate | Passed | Failed | Ignored |\n|---|---|---|---|\n");
    let mut per: BTreeMap<&str, [usize; 3]> = BTreeMap::new();
    for r in runs {
        let e = per.entry(r.package.as_str()).or_default();
        e[match r.outcome {
            Outcome::Ok => 0,
            Outcome::Failed => 1,
            Outcome::Ignored => 2,
        }] += 1;
    }
    for (p, [a, b, c]) in &per {
        t.push_str(&format!("| {p} | {a} | {b} | {c} |\n"));
    }
    if let Some(ok) = benches_ok {
        t.push_str(&format!(
            "\nBenches run once in test mode (`cargo test --benches`): {}\n",
            if ok { "Success" } else { "Failure" }
        ));
    }
    let failed: Vec<&TestRun> = runs
        .iter()
        .filter(|r| r.outcome == Outcome::Failed)
        .collect();
    if !failed.is_empty() || !failures.is_empty() {
        t.push_str("\n## Failures\n\n");
        for r in failed {
            t.push_str(&format!("- {} `{}`\n", r.package, r.name));
        }
        for f in failures {
            t.push_str(&format!("- run failed: {f}\n"));
        }
    }
    Ok(Report {
        text: t,
        groups,
        skipped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_from_test_names() {
        assert_eq!(
            thesis_id("uc_t02_km_conversions").as_deref(),
            Some("UC-T02")
        );
        assert_eq!(
            thesis_id("tests::lmt_t05_01_goal_b_astar").as_deref(),
            Some("LMT-T05-01")
        );
        assert_eq!(
            thesis_id("lmt_p_t10_random_graphs").as_deref(),
            Some("LMT-P-T10")
        );
        assert_eq!(
            thesis_id("csi_p_t08_random_float").as_deref(),
            Some("CSI-P-T08")
        );
        assert_eq!(thesis_id("p_t01_absolute_values").as_deref(), Some("P-T01"));
        assert_eq!(
            thesis_id("cr_t17_intersection_north_east").as_deref(),
            Some("CR-T17")
        );
        assert_eq!(thesis_id("cr_t05"), Some("CR-T05".into()));
        assert_eq!(thesis_id("parse_error"), None);
        assert_eq!(thesis_id("p_tiny"), None);
        assert_eq!(thesis_id("crate_t01"), None);
    }

    #[test]
    fn libtest_lines() {
        assert_eq!(
            parse_line("test foo::bar ... ok"),
            Some(("foo::bar".into(), Outcome::Ok, None))
        );
        assert_eq!(
            parse_line("test src/lib.rs - (line 5) ... FAILED"),
            Some(("src/lib.rs - (line 5)".into(), Outcome::Failed, None))
        );
        assert_eq!(
            parse_line("test x ... ignored, needs a browser ... (apt-get install -y chromium)"),
            Some((
                "x".into(),
                Outcome::Ignored,
                Some("needs a browser ... (apt-get install -y chromium)".into())
            ))
        );
        assert_eq!(
            parse_line("test y ... ignored"),
            Some(("y".into(), Outcome::Ignored, None))
        );
        assert_eq!(parse_line("test result: ok. 3 passed"), None);
    }

    #[test]
    fn ids_whose_tests_were_all_ignored_are_skipped_with_the_reason() {
        let run = |name: &str, outcome, reason: Option<&str>| TestRun {
            package: "gantry-web".into(),
            name: name.into(),
            outcome,
            reason: reason.map(String::from),
        };
        let why =
            "Chromium was not found (install it: apt-get install -y chromium chromium-driver)";
        let runs = vec![
            run("bc_t01_sample", Outcome::Ignored, Some(why)),
            run("bc_t03_enter", Outcome::Ignored, Some(why)),
            run("bc_t03_storage", Outcome::Ignored, None),
            run("bc_t02_sample", Outcome::Ok, None),
        ];
        let report = render(&runs, &[], &BTreeMap::new(), &[], None).expect("report");
        assert!(report
            .text
            .contains(&format!("| BC-T01 |  | Skipped: {why} |")));
        assert!(report
            .text
            .contains(&format!("| BC-T03 |  | Skipped: {why} |")));
        assert!(report.text.contains("| BC-T02 |  | Success |"));
        let bc = report
            .groups
            .iter()
            .find(|g| g.0.starts_with("Spline Tool"))
            .expect("the BC group");
        // 13 ids: BC-T02 passed, BC-T01 and BC-T03 skipped, the other ten have no test here.
        assert_eq!((bc.1, bc.2, bc.3, bc.4), (1, 0, 10, 2));
        assert_eq!(report.skipped.len(), 2);
    }

    #[test]
    fn workspace_checks_are_rows_of_the_report() {
        let checks = [
            Check {
                id: "TIDY",
                note: "crate graph | names".into(),
                problems: 0,
            },
            Check {
                id: "OTHER",
                note: "n".into(),
                problems: 2,
            },
        ];
        let report = render(&[], &checks, &BTreeMap::new(), &[], None).expect("report");
        assert!(report
            .text
            .contains("| TIDY | crate graph \\| names | Success |\n"));
        assert!(report
            .text
            .contains("| OTHER | n | Failure (2 problems) |\n"));
    }

    #[test]
    fn package_names_from_ids() {
        assert_eq!(
            package_name("path+file:///w/crates/dsl#gantry-dsl@0.1.0").as_deref(),
            Some("gantry-dsl")
        );
        assert_eq!(
            package_name("path+file:///w/xtask#0.0.0").as_deref(),
            Some("xtask")
        );
        assert_eq!(
            package_name("gantry-dsl 0.1.0 (path+file:///w)").as_deref(),
            Some("gantry-dsl")
        );
    }
}
