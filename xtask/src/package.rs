//! `cargo xtask package [--verify]`: every library crate of the workspace is ready for `cargo add`.
//!
//! A library crate is a workspace member with a `lib` target that may be published (no
//! `publish = false`); new ones are picked up from `cargo metadata`, so the check cannot miss them.
//! For each it checks
//!
//! * the manifest: a description that says what the crate does (not a placeholder), `readme`
//!   naming a file that exists, `license`, `repository`, keywords and categories in the forms
//!   crates.io accepts;
//! * the README: a Rust example, compiled and run as a doc test because `src/lib.rs` includes the
//!   README (`#[doc = include_str!("../README.md")] #[cfg(doctest)]`), so the example cannot rot
//!   (the doc tests of `cargo xtask test-plan` run it);
//! * `cargo package --no-verify` of all of them together (dependency order, path dependencies
//!   resolved against the packages made in the same run) — the manifests normalise, every path
//!   dependency carries a version;
//! * each package's file list (`cargo package --list`): the README, `src/lib.rs`, and every file
//!   the sources embed with `include_str!` / `include_bytes!` of a plain string literal (the
//!   default scene of `gantry-geometry`), none of which may lie outside the crate.
//!
//! A crate listed in [`PENDING`] is packaged and its file list checked, but its manifest and README
//! are not required yet; the check fails once it meets them (take it off the list then).
//!
//! `--no-verify` does not compile the packages, so the check takes seconds; `--verify` also runs
//! the full `cargo package`, which builds each package from its `.crate` file alone, as crates.io
//! users will (a minute or two with a warm cache). The xtask test
//! `library_crates_are_ready_for_cargo_add` runs the quick form, so `cargo xtask test-plan` fails
//! when a crate stops being publishable.

use crate::root;
use std::path::{Component, Path, PathBuf};
use std::process::{Command, Output};

use anyhow::{bail, Context, Result};

/// Publishable library crates whose README and metadata are not required yet, with the reason.
pub const PENDING: &[(&str, &str)] = &[(
    "gantry-web",
    "added after issue 13 item 9 named the library crates; it has no README.md, readme, keywords \
     or categories yet",
)];

/// A publishable library crate of the workspace, with the manifest fields the check reads.
#[derive(Debug)]
struct Library {
    name: String,
    /// The directory of its `Cargo.toml`.
    dir: PathBuf,
    description: Option<String>,
    readme: Option<String>,
    license: Option<String>,
    repository: Option<String>,
    keywords: Vec<String>,
    categories: Vec<String>,
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root());
    c
}

/// A target directory of its own, so that the check never waits for the lock of a build that is
/// running it (a test of `cargo test` runs while cargo may hold the workspace's target directory).
fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
        .join("package-check")
}

fn run(mut cmd: Command) -> Result<Output> {
    let shown = format!("{cmd:?}");
    cmd.output().with_context(|| format!("running {shown}"))
}

/// The workspace members that are publishable libraries, in the order `cargo metadata` lists them.
fn libraries() -> Result<Vec<Library>> {
    let mut cmd = cargo();
    cmd.args(["metadata", "--format-version", "1", "--no-deps"]);
    let out = run(cmd)?;
    if !out.status.success() {
        bail!(
            "cargo metadata failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    let members: Vec<&str> = meta["workspace_members"]
        .as_array()
        .map(|m| m.iter().filter_map(|id| id.as_str()).collect())
        .unwrap_or_default();
    let strings = |v: &serde_json::Value| -> Vec<String> {
        v.as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|s| s.as_str().map(str::to_owned))
                    .collect()
            })
            .unwrap_or_default()
    };
    let text = |v: &serde_json::Value| v.as_str().map(str::to_owned);
    let mut libs = Vec::new();
    for p in meta["packages"].as_array().into_iter().flatten() {
        let is_member = p["id"].as_str().is_some_and(|id| members.contains(&id));
        // `publish = false` is an empty registry list; absent means any registry.
        let publishable = !p["publish"].as_array().is_some_and(|r| r.is_empty());
        let is_lib = p["targets"].as_array().into_iter().flatten().any(|t| {
            t["kind"]
                .as_array()
                .into_iter()
                .flatten()
                .any(|k| k == "lib")
        });
        if !(is_member && publishable && is_lib) {
            continue;
        }
        let manifest = PathBuf::from(p["manifest_path"].as_str().unwrap_or_default());
        libs.push(Library {
            name: p["name"].as_str().unwrap_or("?").to_owned(),
            dir: manifest.parent().map(Path::to_path_buf).unwrap_or_default(),
            description: text(&p["description"]),
            readme: text(&p["readme"]),
            license: text(&p["license"]),
            repository: text(&p["repository"]),
            keywords: strings(&p["keywords"]),
            categories: strings(&p["categories"]),
        });
    }
    Ok(libs)
}

/// What is wrong with a crate's manifest and README (empty when nothing is).
fn metadata_problems(lib: &Library) -> Vec<String> {
    let mut problems = Vec::new();
    let mut problem = |p: String| problems.push(format!("{}: {p}", lib.name));
    match &lib.description {
        None => problem("no `description` in Cargo.toml".into()),
        Some(d) if !says_what_it_does(d) => problem(format!(
            "the description {d:?} is a placeholder; say in a sentence what the crate does"
        )),
        Some(_) => {}
    }
    if lib.license.is_none() {
        problem("no `license` (use `license.workspace = true`)".into());
    }
    if lib.repository.is_none() {
        problem("no `repository` (use `repository.workspace = true`)".into());
    }
    if lib.keywords.is_empty() || lib.keywords.len() > 5 {
        problem(format!(
            "crates.io takes 1 to 5 keywords, not {}",
            lib.keywords.len()
        ));
    }
    for k in lib.keywords.iter().filter(|k| !valid_keyword(k)) {
        problem(format!(
            "keyword {k:?}: at most 20 ASCII letters, digits, `-` or `_`, starting with a letter"
        ));
    }
    if lib.categories.is_empty() {
        problem("no `categories` (crates.io slugs such as \"science::robotics\")".into());
    }
    for c in lib.categories.iter().filter(|c| !valid_category_form(c)) {
        problem(format!("category {c:?} is not a crates.io category slug"));
    }
    let Some(readme) = &lib.readme else {
        problem("no `readme = \"README.md\"` in Cargo.toml".into());
        return problems;
    };
    let text = match std::fs::read_to_string(lib.dir.join(readme)) {
        Ok(t) => t,
        Err(e) => {
            problem(format!("cannot read its readme {readme}: {e}"));
            return problems;
        }
    };
    if !text.contains("```rust") {
        problem(format!("{readme} has no ```rust example"));
    }
    let lib_rs = std::fs::read_to_string(lib.dir.join("src/lib.rs")).unwrap_or_default();
    if !lib_rs.contains(&format!("include_str!(\"../{readme}\")")) {
        problem(format!(
            "src/lib.rs does not include {readme} as a doc test; add at its end:\n  \
             #[doc = include_str!(\"../{readme}\")]\n  #[cfg(doctest)]\n  pub struct ReadmeDoctests;"
        ));
    }
    problems
}

/// A description says what the crate does: a phrase of several words, not `gantry: name`.
fn says_what_it_does(description: &str) -> bool {
    description.split_whitespace().count() >= 8
}

fn valid_keyword(k: &str) -> bool {
    k.len() <= 20
        && k.starts_with(|c: char| c.is_ascii_alphabetic())
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// `slug` or `slug::subslug`, lower-case letters and `-` (whether crates.io knows the slug is
/// checked when publishing; the list is <https://crates.io/category_slugs>).
fn valid_category_form(c: &str) -> bool {
    let slug = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_lowercase() || c == '-');
    let mut parts = c.split("::");
    let first = parts.next().is_some_and(slug);
    let rest: Vec<&str> = parts.collect();
    first && rest.len() <= 1 && rest.iter().all(|s| slug(s))
}

/// The string literals given to `include_str!` / `include_bytes!` in a source file.
fn embedded_literals(source: &str) -> Vec<String> {
    let mut found = Vec::new();
    for mac in ["include_str!(\"", "include_bytes!(\""] {
        let mut rest = source;
        while let Some(i) = rest.find(mac) {
            rest = &rest[i + mac.len()..];
            if let Some(end) = rest.find('"') {
                found.push(rest[..end].to_owned());
            }
        }
    }
    found
}

/// `base/relative` with `.` and `..` resolved lexically, relative to `root`; `None` when it leaves
/// `root`.
fn within(root: &Path, base: &Path, relative: &str) -> Option<PathBuf> {
    let full = base.join(relative);
    let rel = full.strip_prefix(root).ok()?;
    let mut out = PathBuf::new();
    for c in rel.components() {
        match c {
            Component::Normal(p) => out.push(p),
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    return None;
                }
            }
            Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    Some(out)
}

fn rust_sources(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry?.path();
        if path.is_dir() {
            rust_sources(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    Ok(())
}

/// The files the published crate must hold, relative to its directory, or a problem.
fn required_files(lib: &Library) -> Result<Vec<std::result::Result<String, String>>> {
    let mut required = vec![Ok("src/lib.rs".to_owned())];
    if let Some(readme) = &lib.readme {
        required.push(Ok(readme.clone()));
    }
    let mut sources = Vec::new();
    rust_sources(&lib.dir.join("src"), &mut sources)?;
    sources.sort();
    for file in sources {
        let text = std::fs::read_to_string(&file)?;
        let base = file.parent().unwrap_or(&lib.dir);
        for literal in embedded_literals(&text) {
            let shown = file.strip_prefix(&lib.dir).unwrap_or(&file).display();
            required.push(match within(&lib.dir, base, &literal) {
                Some(p) => Ok(p.to_string_lossy().replace('\\', "/")),
                None => Err(format!(
                    "{}: {shown} embeds {literal:?}, which lies outside the crate; a published \
                     crate cannot contain it (move the file into the crate)",
                    lib.name
                )),
            });
        }
    }
    Ok(required)
}

/// Where cargo unpacks registry crates: `$CARGO_HOME/registry/src`.
fn unpacked_sources_root() -> Option<PathBuf> {
    std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cargo")))
        .map(|home| home.join("registry").join("src"))
}

/// The unpacked-source directories of local registries (named `-<hash>`, crates.io's are
/// `index.crates.io-<hash>`) that hold nothing but packages of these libraries.
fn local_unpacked_sources(libs: &[Library]) -> Vec<PathBuf> {
    let Some(root) = unpacked_sources_root() else {
        return Vec::new();
    };
    let ours = |name: &str| {
        libs.iter()
            .any(|l| name.starts_with(&format!("{}-", l.name)))
    };
    let Ok(entries) = std::fs::read_dir(root) else {
        return Vec::new();
    };
    entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|d| {
            d.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('-'))
        })
        .filter(|d| {
            std::fs::read_dir(d).is_ok_and(|mut e| {
                e.all(|e| e.is_ok_and(|e| ours(&e.file_name().to_string_lossy())))
            })
        })
        .collect()
}

/// `cargo package` of every library together; offline first (no index update), and online only
/// if the offline run fails (a cold registry cache).
///
/// Verification builds each package against the others through a temporary local registry, whose
/// crates cargo unpacks into `$CARGO_HOME/registry/src/-<hash of its path>/` and, like every
/// registry crate, never unpacks or rebuilds again for the same name and version (`.cargo-ok`, and
/// registry fingerprints ignore file times). A second run would build against the sources and
/// artifacts of the first, so a verifying run first cleans these packages' artifacts from its
/// target directory and removes the unpacked directories it created when it ends.
fn package_all(libs: &[Library], verify: bool) -> Result<Option<String>> {
    let before = if verify {
        let mut clean = cargo();
        clean.arg("clean").arg("--target-dir").arg(target_dir());
        for l in libs {
            clean.args(["-p", &l.name]);
        }
        let out = run(clean)?;
        if !out.status.success() {
            bail!(
                "cargo clean failed:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        local_unpacked_sources(libs)
    } else {
        Vec::new()
    };
    let attempt = |offline: bool| -> Result<Output> {
        let mut cmd = cargo();
        cmd.arg("package").arg("--allow-dirty").arg("--target-dir");
        cmd.arg(target_dir());
        if !verify {
            cmd.arg("--no-verify");
        }
        if offline {
            cmd.arg("--offline");
        }
        for l in libs {
            cmd.args(["-p", &l.name]);
        }
        run(cmd)
    };
    let mut out = attempt(true)?;
    if !out.status.success() {
        out = attempt(false)?;
    }
    if verify {
        for dir in local_unpacked_sources(libs) {
            if !before.contains(&dir) {
                std::fs::remove_dir_all(&dir)
                    .with_context(|| format!("removing {}", dir.display()))?;
            }
        }
    }
    Ok((!out.status.success()).then(|| {
        format!(
            "`cargo package{} --allow-dirty -p …` failed:\n{}",
            if verify { "" } else { " --no-verify" },
            String::from_utf8_lossy(&out.stderr)
        )
    }))
}

fn package_list(lib: &Library) -> Result<std::result::Result<Vec<String>, String>> {
    let mut cmd = cargo();
    cmd.args(["package", "--list", "--allow-dirty", "-p", &lib.name]);
    let out = run(cmd)?;
    Ok(if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(str::to_owned)
            .collect())
    } else {
        Err(format!(
            "{}: `cargo package --list` failed:\n{}",
            lib.name,
            String::from_utf8_lossy(&out.stderr)
        ))
    })
}

/// What [`check`] found.
#[derive(Debug)]
pub struct Checked {
    /// Every problem (empty: every library crate is ready for `cargo add`).
    pub problems: Vec<String>,
    /// The library crates checked, pending ones included.
    pub crates: Vec<String>,
    /// What the pending crates still lack.
    pub pending: Vec<String>,
}

/// Checks every publishable library crate; `verify` runs the full `cargo package` (builds).
pub fn check(verify: bool) -> Result<Checked> {
    let libs = libraries()?;
    if libs.is_empty() {
        bail!("cargo metadata lists no publishable library crate");
    }
    let mut problems = Vec::new();
    let mut pending = Vec::new();
    for lib in &libs {
        let found = metadata_problems(lib);
        match PENDING.iter().find(|(name, _)| *name == lib.name) {
            None => problems.extend(found),
            Some(_) if found.is_empty() => problems.push(format!(
                "{} is ready now: take it off PENDING in xtask/src/package.rs",
                lib.name
            )),
            Some((_, why)) => pending.push(format!("{} ({why}): {}", lib.name, found.len())),
        }
    }
    for (name, _) in PENDING {
        if !libs.iter().any(|l| l.name == *name) {
            problems.push(format!(
                "PENDING in xtask/src/package.rs names {name}, which is no publishable library crate"
            ));
        }
    }
    if let Some(p) = package_all(&libs, verify)? {
        problems.push(p);
    }
    for lib in &libs {
        let files = match package_list(lib)? {
            Ok(f) => f,
            Err(p) => {
                problems.push(p);
                continue;
            }
        };
        for required in required_files(lib)? {
            match required {
                Ok(f) if files.contains(&f) => {}
                Ok(f) => problems.push(format!(
                    "{}: the package lacks {f}; add it to `include` in Cargo.toml",
                    lib.name
                )),
                Err(p) => problems.push(p),
            }
        }
    }
    Ok(Checked {
        problems,
        crates: libs.into_iter().map(|l| l.name).collect(),
        pending,
    })
}

/// `cargo xtask package [--verify]`.
pub fn run_task(args: &[String]) -> Result<bool> {
    let verify = args.iter().any(|a| a == "--verify");
    if let Some(a) = args.iter().find(|a| *a != "--verify") {
        bail!("unknown option `{a}`; package takes only --verify");
    }
    let Checked {
        problems,
        crates,
        pending,
    } = check(verify)?;
    for p in &pending {
        eprintln!("package: pending, not required yet: {p} problems");
    }
    for p in &problems {
        eprintln!("package: {p}");
    }
    if problems.is_empty() {
        let ready: Vec<&String> = crates
            .iter()
            .filter(|c| !PENDING.iter().any(|(p, _)| p == c))
            .collect();
        println!(
            "package: {} library crates ready for `cargo add`{}: {}",
            ready.len(),
            if verify {
                " (each built from its .crate)"
            } else {
                ""
            },
            ready
                .iter()
                .map(|c| c.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(problems.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every library crate is packageable and documented (`cargo package --no-verify`: no compile).
    #[test]
    fn library_crates_are_ready_for_cargo_add() {
        let checked = check(false).expect("cargo runs");
        assert!(
            checked.problems.is_empty(),
            "library crates not ready for `cargo add` (see xtask/src/package.rs):\n{}",
            checked.problems.join("\n")
        );
        for name in ["gantry-units", "gantry-geometry", "gantry-engine"] {
            assert!(checked.crates.iter().any(|c| c == name), "{checked:?}");
        }
    }

    #[test]
    fn embedded_files_are_found() {
        let src = r#"pub const S: &str = include_str!("../scenes/evo150.toml");
            #[doc = include_str!("../README.md")] static B: &[u8] = include_bytes!("data/x.bin");"#;
        assert_eq!(
            embedded_literals(src),
            ["../scenes/evo150.toml", "../README.md", "data/x.bin"]
        );
    }

    #[test]
    fn embedded_paths_stay_inside_the_crate() {
        let krate = Path::new("/w/crates/geometry");
        let src = krate.join("src");
        assert_eq!(
            within(krate, &src, "../scenes/evo150.toml"),
            Some(PathBuf::from("scenes/evo150.toml"))
        );
        assert_eq!(
            within(krate, &src.join("live"), "./x.txt"),
            Some(PathBuf::from("src/live/x.txt"))
        );
        assert_eq!(within(krate, &src, "../../cli/src/main.rs"), None);
    }

    #[test]
    fn manifest_field_forms() {
        assert!(!says_what_it_does("gantry: pathfind"));
        assert!(says_what_it_does(
            "Exact collision detection over time between moving boxes"
        ));
        assert!(valid_keyword("lab-automation"));
        assert!(!valid_keyword("motion planning"));
        assert!(!valid_keyword("collision-avoidance-x"));
        assert!(valid_category_form("science::robotics"));
        assert!(valid_category_form("algorithms"));
        assert!(!valid_category_form("Science"));
        assert!(!valid_category_form("a::b::c"));
    }
}
