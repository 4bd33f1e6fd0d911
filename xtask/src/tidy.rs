//! `cargo xtask tidy`: the crate graph and the public names of the workspace stay as
//! docs/ARCHITECTURE.md ("Crate graph and dependency rules") says. Nothing is compiled: the check
//! reads `cargo metadata --format-version 1 --no-deps` and the library crates' sources, so it takes
//! a fraction of a second (and `cargo xtask test-plan` runs it first, as its `TIDY` row).
//!
//! Two checks:
//!
//! * **Dependency rules** (normal, dev and build dependencies alike — the doc allows no looser
//!   dev-dependencies): every workspace member has a place in [`LAYERS`] or [`TOOLS`]; a crate
//!   depends only on crates of lower layers (none reaches up, none depends on a sibling of its own
//!   layer); the crates of [`APART`] do not depend on what the doc says they know nothing about
//!   (pathfind, spline, dispatch and dsl know no scene; geometry knows no language, detection or
//!   planning); no library depends on the CLI or the web crate ([`APPLICATIONS`]); nothing
//!   depends on a tool.
//! * **One name per concept**: no type, trait or free function name is defined publicly in two
//!   library crates (`Strategy` in pathfind and in spline is two concepts under one name). Names in
//!   [`PENDING_RENAMES`] are reported but do not fail the check until they are renamed; the check
//!   fails when one of them is no longer duplicated (take it off the list then).
//!
//! Every problem is printed as the crate, the rule it breaks and how to fix it.

use crate::root;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};
use serde_json::Value;

/// The layers of docs/ARCHITECTURE.md's crate graph (section "Crate graph and dependency rules"),
/// lowest first: a crate may depend only on crates of lower layers. The test
/// `layers_match_the_architecture_doc` keeps this table and the doc's table equal.
pub const LAYERS: &[&[&str]] = &[
    &["gantry-units"],
    &[
        "gantry-pathfind",
        "gantry-spline",
        "gantry-dsl",
        "gantry-geometry",
    ],
    &["gantry-detect", "gantry-dispatch"],
    &["gantry-resolve"],
    &["gantry-engine"],
    &["gantry-web"],
    &["gantry-cli"],
];

/// Unpublished workspace members above every layer: they may depend on any crate, none on them.
pub const TOOLS: &[&str] = &[
    "xtask",
    "gantry-tests",
    "gantry-benches",
    "gantry-checker",
    "gantry-soak",
    "gantry-throughput",
    "gantry-fuzz",
];

/// The crates that make up a scene (the deck model, detection, resolution, the engine).
const SCENE: &[&str] = &[
    "gantry-geometry",
    "gantry-detect",
    "gantry-resolve",
    "gantry-engine",
];

/// docs/ARCHITECTURE.md's independence invariants: crate, the crates it must not depend on, why.
pub const APART: &[(&str, &[&str], &str)] = &[
    (
        "gantry-pathfind",
        SCENE,
        "pathfind knows no scene: it sees arms only through MapOracle / SearchSpace",
    ),
    (
        "gantry-spline",
        SCENE,
        "spline knows no scene: it smooths points under axis limits",
    ),
    (
        "gantry-dispatch",
        SCENE,
        "dispatch knows no scene: it feeds InterpolationSegments to MotionControllers",
    ),
    (
        "gantry-dsl",
        SCENE,
        "dsl knows no scene: it sees devices only through Catalogue",
    ),
    (
        "gantry-geometry",
        &[
            "gantry-dsl",
            "gantry-detect",
            "gantry-resolve",
            "gantry-pathfind",
            "gantry-engine",
        ],
        "geometry knows nothing about the request language, detection or planning",
    ),
];

/// The programs at the top of the graph: no library depends on them.
pub const APPLICATIONS: &[&str] = &["gantry-cli", "gantry-web"];

/// Names defined publicly in two library crates that are allowed for now (with why), reported but
/// not failing the check; once a name is no longer duplicated the check fails until it is taken
/// off this list, so the list cannot go stale. Empty since issue 13's renames: every name means
/// one thing.
pub const PENDING_RENAMES: &[(&str, &str)] = &[];

/// Which section of a manifest a dependency is declared in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Normal,
    Dev,
    Build,
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Kind::Normal => "depends on",
            Kind::Dev => "has a dev-dependency on",
            Kind::Build => "has a build-dependency on",
        })
    }
}

/// A workspace member as `cargo metadata` describes it.
#[derive(Debug)]
pub struct Package {
    pub name: String,
    /// Has a `lib` target.
    pub lib: bool,
    /// Not `publish = false`.
    pub publishable: bool,
    /// The directory of its `Cargo.toml`.
    pub dir: PathBuf,
    /// Its dependencies on other workspace members.
    pub deps: Vec<(String, Kind)>,
}

impl Package {
    /// A publishable library crate: the ones whose public names are checked.
    pub fn is_library(&self) -> bool {
        self.lib && self.publishable
    }
}

/// One broken rule: which crate, which rule, how to fix it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Violation {
    pub krate: String,
    pub rule: &'static str,
    pub what: String,
    pub fix: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {}\n    rule: {}\n    fix: {}",
            self.krate, self.what, self.rule, self.fix
        )
    }
}

/// The workspace members of a `cargo metadata --format-version 1 --no-deps` document, with their
/// dependencies on each other.
pub fn packages(meta: &Value) -> Result<Vec<Package>> {
    let members: BTreeSet<&str> = meta["workspace_members"]
        .as_array()
        .context("cargo metadata without workspace_members")?
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let listed: Vec<&Value> = meta["packages"]
        .as_array()
        .context("cargo metadata without packages")?
        .iter()
        .filter(|p| p["id"].as_str().is_some_and(|id| members.contains(id)))
        .collect();
    let names: BTreeSet<&str> = listed.iter().filter_map(|p| p["name"].as_str()).collect();
    let mut out = Vec::new();
    for p in listed {
        let name = p["name"].as_str().context("a package without a name")?;
        let deps = p["dependencies"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|d| {
                let dep = d["name"].as_str()?;
                names.contains(dep).then(|| {
                    let kind = match d["kind"].as_str() {
                        Some("dev") => Kind::Dev,
                        Some("build") => Kind::Build,
                        _ => Kind::Normal,
                    };
                    (dep.to_owned(), kind)
                })
            })
            .collect();
        let lib = p["targets"].as_array().into_iter().flatten().any(|t| {
            t["kind"]
                .as_array()
                .into_iter()
                .flatten()
                .any(|k| k == "lib")
        });
        let manifest = PathBuf::from(p["manifest_path"].as_str().unwrap_or_default());
        out.push(Package {
            name: name.to_owned(),
            lib,
            // `publish = false` is an empty registry list; absent means any registry.
            publishable: !p["publish"].as_array().is_some_and(|r| r.is_empty()),
            dir: manifest.parent().map(Path::to_path_buf).unwrap_or_default(),
            deps,
        });
    }
    Ok(out)
}

/// The layer of a crate in [`LAYERS`], `None` for tools and unknown crates.
fn layer(name: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&name))
}

const GRAPH_FIX: &str =
    "add it to the crate graph in docs/ARCHITECTURE.md and to LAYERS (or TOOLS) in xtask/src/tidy.rs";

/// The dependency rules of docs/ARCHITECTURE.md applied to the workspace members.
pub fn dependency_violations(packages: &[Package]) -> Vec<Violation> {
    let mut out = Vec::new();
    for p in packages {
        if layer(&p.name).is_none() && !TOOLS.contains(&p.name.as_str()) {
            out.push(Violation {
                krate: p.name.clone(),
                rule: "every crate has its place in the crate graph",
                what: "is not in the crate graph".into(),
                fix: GRAPH_FIX.into(),
            });
        }
    }
    for known in LAYERS.iter().flat_map(|l| l.iter()) {
        if !packages.iter().any(|p| p.name == *known) {
            out.push(Violation {
                krate: (*known).into(),
                rule: "every crate has its place in the crate graph",
                what: "is in the crate graph but not a workspace member".into(),
                fix: "take it off the crate graph in docs/ARCHITECTURE.md and LAYERS in \
                      xtask/src/tidy.rs"
                    .into(),
            });
        }
    }
    for p in packages {
        if TOOLS.contains(&p.name.as_str()) {
            continue;
        }
        for (dep, kind) in &p.deps {
            if let Some(v) = edge_violation(p, dep, *kind) {
                out.push(v);
            }
        }
    }
    out
}

/// The one rule a dependency breaks, the most specific first (a scene crate under spline breaks
/// "knows no scene" and "reaches up"; the first says more).
fn edge_violation(p: &Package, dep: &str, kind: Kind) -> Option<Violation> {
    let name = p.name.as_str();
    let violation = |rule: &'static str, fix: String| Violation {
        krate: name.into(),
        rule,
        what: format!("{kind} {dep}"),
        fix,
    };
    if let Some((_, _, because)) = APART
        .iter()
        .find(|(krate, not, _)| *krate == name && not.contains(&dep))
    {
        return Some(violation(
            because,
            format!(
                "remove {dep} from {name}'s Cargo.toml: reach what {name} needs through a \
                 trait of its own that a crate above implements, or move the code that needs \
                 {dep} up into a crate above both"
            ),
        ));
    }
    if TOOLS.contains(&dep) {
        return Some(violation(
            "tools (xtask, tests, benches) depend on crates, no crate on them",
            format!("remove {dep} from {name}'s Cargo.toml; move what is shared into a library"),
        ));
    }
    if APPLICATIONS.contains(&dep) && p.lib {
        return Some(violation(
            "no library depends on the CLI or the web crate",
            format!(
                "remove {dep} from {name}'s Cargo.toml; move what {name} needs from it down \
                 into a library crate (the engine or below)"
            ),
        ));
    }
    match (layer(name), layer(dep)) {
        (Some(own), Some(theirs)) if theirs >= own => Some(violation(
            if theirs == own {
                "crates of one layer are independent of each other"
            } else {
                "no crate reaches up: a crate depends only on crates of lower layers"
            },
            format!(
                "remove {dep} (layer {theirs}) from {name}'s Cargo.toml (layer {own}); if the \
                 graph itself should change, change docs/ARCHITECTURE.md and LAYERS in \
                 xtask/src/tidy.rs together"
            ),
        )),
        _ => None,
    }
}

/// A public item a library crate defines.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Item {
    pub name: String,
    /// `struct`, `enum`, `trait`, `type`, `fn`, `union`.
    pub kind: String,
    /// Where users name it: `gantry_spline::route::Strategy`.
    pub path: String,
    /// The file (relative to the crate's directory) and line that define it.
    pub at: String,
}

/// The public items a library crate defines, from its sources (`src`-relative path, text).
///
/// A text scan, not name resolution — enough for rustfmt'ed code and simple on purpose:
/// * items are the column-0 `pub struct|enum|trait|type|fn|union` lines (methods and items of
///   inline `mod x { … }` blocks are indented and not seen; `pub(crate)` is not public);
/// * a file is the module of its path (`a/b.rs`, `a/b/mod.rs` → `a::b`; `#[path]` is not read);
///   a module is public when it is declared `pub mod` in a public module or named by a `pub use`;
/// * an item counts when its module is public or its name is named by one of the crate's
///   `pub use` trees (re-exports of other crates' items define nothing and are not counted);
/// * items and modules under `#[cfg(test)]`, `#[cfg(doctest)]` or `#[doc(hidden)]` are skipped.
pub fn public_items(krate: &str, rel_dir: &str, files: &[(PathBuf, String)]) -> Vec<Item> {
    let module_of = |file: &Path| -> Option<Vec<String>> {
        let mut parts: Vec<String> = file
            .with_extension("")
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        match parts.last().map(String::as_str) {
            Some("lib") if parts.len() == 1 => parts.clear(),
            Some("main") if parts.len() == 1 => return None,
            Some("mod") => {
                parts.pop();
            }
            _ => {}
        }
        (parts.first().map(String::as_str) != Some("bin")).then_some(parts)
    };
    // Module declarations: (parent module, name) → public; `None` for test-only modules.
    let mut declared: BTreeMap<(Vec<String>, String), Option<bool>> = BTreeMap::new();
    // Names a `pub use` re-exports, original → the name it is exported as; those of `lib.rs`.
    let mut reexported: BTreeMap<String, String> = BTreeMap::new();
    let mut at_root: BTreeSet<String> = BTreeSet::new();
    for (file, text) in files {
        let Some(module) = module_of(file) else {
            continue;
        };
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let (public, rest) = match line.strip_prefix("pub mod ") {
                Some(rest) => (true, rest),
                None => match line.strip_prefix("mod ") {
                    Some(rest) => (false, rest),
                    None => continue,
                },
            };
            let name: String = rest.chars().take_while(|c| is_ident(*c)).collect();
            let visible = (!hidden(&lines, i)).then_some(public);
            declared.insert((module.clone(), name), visible);
        }
        for tree in pub_use_trees(text) {
            for (original, public) in use_leaves(&tree) {
                if module.is_empty() {
                    at_root.insert(original.clone());
                }
                reexported.insert(original, public);
            }
        }
    }
    // Whether a module is public (declared `pub mod` all the way down, or re-exported itself);
    // `None` when it is test-only (its items are skipped).
    let module_public = |module: &[String]| -> Option<bool> {
        let mut public = true;
        for i in 0..module.len() {
            let key = (module[..i].to_vec(), module[i].clone());
            let own = declared.get(&key).copied().unwrap_or(Some(false))?;
            public = reexported.contains_key(&module[i]) || (public && own);
        }
        Some(public)
    };
    let ident = krate.replace('-', "_");
    let mut items = Vec::new();
    for (file, text) in files {
        let Some(module) = module_of(file) else {
            continue;
        };
        let Some(public) = module_public(&module) else {
            continue;
        };
        // Users name a re-exported module by where it is re-exported (`engine::script`).
        let shown = module
            .iter()
            .rposition(|m| at_root.contains(m))
            .map_or(&module[..], |j| &module[j..]);
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let Some((kind, own)) = pub_item(line) else {
                continue;
            };
            if hidden(&lines, i) || !(public || reexported.contains_key(&own)) {
                continue;
            }
            let name = reexported.get(&own).cloned().unwrap_or(own.clone());
            let path = if shown.is_empty() || at_root.contains(&own) {
                format!("{ident}::{name}")
            } else {
                format!("{ident}::{}::{name}", shown.join("::"))
            };
            items.push(Item {
                name,
                kind: kind.into(),
                path,
                at: format!("{rel_dir}/src/{}:{}", file.display(), i + 1),
            });
        }
    }
    items
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// `pub struct Name …` at column 0 → (`struct`, `Name`).
fn pub_item(line: &str) -> Option<(&'static str, String)> {
    let mut rest = line.strip_prefix("pub ")?;
    for qualifier in ["const ", "async ", "unsafe ", "extern \"C\" "] {
        if let Some(r) = rest.strip_prefix(qualifier) {
            if r.starts_with("fn ") {
                rest = r;
            }
        }
    }
    for kind in ["struct", "enum", "trait", "type", "fn", "union"] {
        if let Some(r) = rest.strip_prefix(kind).and_then(|r| r.strip_prefix(' ')) {
            let name: String = r.chars().take_while(|c| is_ident(*c)).collect();
            return (!name.is_empty()).then_some((kind, name));
        }
    }
    None
}

/// Whether the attributes right above line `i` keep the item out of the public API.
fn hidden(lines: &[&str], i: usize) -> bool {
    lines[..i]
        .iter()
        .rev()
        .take_while(|l| l.starts_with('#') || l.starts_with("//"))
        .any(|l| {
            let l = l.replace(' ', "");
            l.starts_with("#[")
                && ["cfg(test)", "cfg(doctest)", "doc(hidden)"]
                    .iter()
                    .any(|a| l.contains(a))
        })
}

/// The use trees of a file's column-0 `pub use …;` statements (`a::{b::C, D as E}`), which may
/// span lines.
fn pub_use_trees(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        if current.is_none() {
            if let Some(rest) = line.strip_prefix("pub use ") {
                current = Some(String::new());
                push_use_text(&mut current, &mut out, rest);
            }
        } else {
            push_use_text(&mut current, &mut out, line);
        }
    }
    out
}

fn push_use_text(current: &mut Option<String>, out: &mut Vec<String>, text: &str) {
    let text = text.split("//").next().unwrap_or_default();
    let tree = current.as_mut().expect("inside a pub use");
    match text.split_once(';') {
        Some((last, _)) => {
            tree.push_str(last);
            out.push(current.take().expect("inside a pub use"));
        }
        None => tree.push_str(text),
    }
}

/// The names a use tree re-exports, as (original, exported as): `a::{b::C, D as E, f}` → (C, C),
/// (D, E), (f, f). Globs and `self` name nothing here.
fn use_leaves(tree: &str) -> Vec<(String, String)> {
    let mut tokens: Vec<String> = Vec::new();
    let mut word = String::new();
    for c in tree.chars().chain([' ']) {
        if is_ident(c) {
            word.push(c);
            continue;
        }
        if !word.is_empty() {
            tokens.push(std::mem::take(&mut word));
        }
        if !c.is_whitespace() {
            tokens.push(c.to_string());
        }
    }
    let token = |i: usize| tokens.get(i).map(String::as_str);
    let mut leaves = Vec::new();
    for (i, t) in tokens.iter().enumerate() {
        let alias = i > 0 && token(i - 1) == Some("as");
        if !t.starts_with(is_ident) || t == "as" || t == "self" || alias {
            continue;
        }
        match token(i + 1) {
            Some(":") => {}
            Some("as") => {
                if let Some(public) = token(i + 2) {
                    leaves.push((t.clone(), public.to_owned()));
                }
            }
            _ => leaves.push((t.clone(), t.clone())),
        }
    }
    leaves
}

/// A name defined publicly in more than one library crate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Duplicate {
    pub name: String,
    /// One item per crate (the first it defines), in crate order.
    pub items: Vec<(String, Item)>,
}

impl Duplicate {
    /// The violation it is while it is not on [`PENDING_RENAMES`].
    pub fn violation(&self) -> Violation {
        let crates: Vec<&str> = self.items.iter().map(|(c, _)| c.as_str()).collect();
        let places: Vec<String> = self
            .items
            .iter()
            .map(|(_, i)| format!("{} {} ({})", i.kind, i.path, i.at))
            .collect();
        Violation {
            krate: crates.join(", "),
            rule: "one name per concept: no name is defined publicly in two library crates",
            what: format!("`{}` is defined in each: {}", self.name, places.join("; ")),
            fix: "rename all but one after what each is (if they are one concept, define it once \
                  in the lowest crate and use it from there)"
                .into(),
        }
    }
}

/// The names defined publicly in two or more crates, given each crate's public items.
pub fn duplicates(items: &[(String, Vec<Item>)]) -> Vec<Duplicate> {
    let mut by_name: BTreeMap<&str, Vec<(String, Item)>> = BTreeMap::new();
    for (krate, its) in items {
        for item in its {
            let entry = by_name.entry(item.name.as_str()).or_default();
            if !entry.iter().any(|(c, _)| c == krate) {
                entry.push((krate.clone(), item.clone()));
            }
        }
    }
    by_name
        .into_iter()
        .filter(|(_, defs)| defs.len() > 1)
        .map(|(name, items)| Duplicate {
            name: name.to_owned(),
            items,
        })
        .collect()
}

/// The result of the whole check.
#[derive(Debug, Default)]
pub struct Tidy {
    /// Broken rules (dependency rules, duplicated names not on [`PENDING_RENAMES`], stale entries).
    pub violations: Vec<Violation>,
    /// Duplicated names on [`PENDING_RENAMES`]: reported, not failing.
    pub pending: Vec<Duplicate>,
}

/// Splits the duplicates into violations and pending renames, and reports [`PENDING_RENAMES`]
/// entries that are no longer duplicated.
pub fn judge_duplicates(found: Vec<Duplicate>, pending: &[(&str, &str)], tidy: &mut Tidy) {
    for (name, _) in pending {
        if !found.iter().any(|d| d.name == *name) {
            tidy.violations.push(Violation {
                krate: "xtask".into(),
                rule: "PENDING_RENAMES lists only names that are still duplicated",
                what: format!("`{name}` is no longer defined publicly in two library crates"),
                fix: format!("take `{name}` off PENDING_RENAMES in xtask/src/tidy.rs"),
            });
        }
    }
    for d in found {
        if pending.iter().any(|(n, _)| *n == d.name) {
            tidy.pending.push(d);
        } else {
            tidy.violations.push(d.violation());
        }
    }
}

fn metadata() -> Result<Value> {
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .current_dir(root())
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .output()
        .context("running cargo metadata")?;
    if !out.status.success() {
        bail!(
            "cargo metadata failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(serde_json::from_slice(&out.stdout)?)
}

/// The `.rs` files under `dir`, relative to it, with their text, in path order.
fn sources(dir: &Path) -> Result<Vec<(PathBuf, String)>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).with_context(|| format!("reading {}", d.display()))? {
            let path = e?.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&path)
                    .with_context(|| format!("reading {}", path.display()))?;
                let rel = path.strip_prefix(dir).unwrap_or(&path).to_path_buf();
                out.push((rel, text));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Runs both checks on the workspace.
pub fn check() -> Result<Tidy> {
    let packages = packages(&metadata()?)?;
    let mut tidy = Tidy {
        violations: dependency_violations(&packages),
        ..Tidy::default()
    };
    let root = root();
    let mut items = Vec::new();
    for p in packages.iter().filter(|p| p.is_library()) {
        let rel = p.dir.strip_prefix(&root).unwrap_or(&p.dir);
        let files = sources(&p.dir.join("src"))?;
        items.push((
            p.name.clone(),
            public_items(&p.name, &rel.display().to_string(), &files),
        ));
    }
    judge_duplicates(duplicates(&items), PENDING_RENAMES, &mut tidy);
    Ok(tidy)
}

/// `cargo xtask tidy`.
pub fn run(args: &[String]) -> Result<bool> {
    if let Some(a) = args.first() {
        bail!("unknown option `{a}`; tidy takes none");
    }
    let tidy = check()?;
    for d in &tidy.pending {
        let why = PENDING_RENAMES
            .iter()
            .find(|(n, _)| *n == d.name)
            .map_or("", |(_, why)| why);
        let places: Vec<&str> = d.items.iter().map(|(_, i)| i.path.as_str()).collect();
        println!(
            "tidy: pending rename ({why}): `{}` in {}",
            d.name,
            places.join(" and ")
        );
    }
    for v in &tidy.violations {
        eprintln!("tidy: {v}");
    }
    if tidy.violations.is_empty() {
        let pending = match tidy.pending.len() {
            0 => String::new(),
            n => format!(" beyond the {n} pending renames"),
        };
        println!(
            "tidy: the crate graph follows docs/ARCHITECTURE.md; no duplicated public names{pending}"
        );
    } else {
        eprintln!("tidy: {} problems", tidy.violations.len());
    }
    Ok(tidy.violations.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `cargo metadata --no-deps` document of the given members: (name, publishable, lib,
    /// [(dependency, kind)]), plus one crates.io dependency each (which the rules ignore).
    fn metadata_of(members: &[Member]) -> Value {
        let packages: Vec<Value> = members
            .iter()
            .map(|(name, publish, lib, deps)| {
                let mut d: Vec<Value> = deps
                    .iter()
                    .map(|(dep, kind)| {
                        serde_json::json!({
                            "name": dep,
                            "kind": if kind.is_empty() { Value::Null } else { (*kind).into() },
                            "path": format!("/w/{dep}"),
                        })
                    })
                    .collect();
                d.push(serde_json::json!({"name": "serde", "kind": null, "source": "registry"}));
                serde_json::json!({
                    "name": name,
                    "id": format!("path+file:///w/{name}#0.1.0"),
                    "manifest_path": format!("/w/{name}/Cargo.toml"),
                    "publish": if *publish { Value::Null } else { serde_json::json!([]) },
                    "targets": [{"kind": [if *lib { "lib" } else { "bin" }], "name": name}],
                    "dependencies": d,
                })
            })
            .collect();
        let ids: Vec<String> = members
            .iter()
            .map(|(n, ..)| format!("path+file:///w/{n}#0.1.0"))
            .collect();
        serde_json::json!({"packages": packages, "workspace_members": ids})
    }

    type Member = (
        &'static str,
        bool,
        bool,
        &'static [(&'static str, &'static str)],
    );

    /// The workspace as it should be (the real graph of today, written out by hand).
    const GOOD: &[Member] = &[
        ("gantry-units", true, true, &[]),
        ("gantry-pathfind", true, true, &[]),
        ("gantry-spline", true, true, &[]),
        ("gantry-dsl", true, true, &[("gantry-units", "")]),
        ("gantry-geometry", true, true, &[("gantry-units", "")]),
        ("gantry-dispatch", true, true, &[("gantry-spline", "")]),
        ("gantry-detect", true, true, &[("gantry-geometry", "")]),
        (
            "gantry-resolve",
            true,
            true,
            &[("gantry-detect", ""), ("gantry-geometry", "")],
        ),
        (
            "gantry-engine",
            true,
            true,
            &[
                ("gantry-dsl", ""),
                ("gantry-resolve", ""),
                ("gantry-dispatch", ""),
            ],
        ),
        ("gantry-web", true, true, &[("gantry-engine", "")]),
        (
            "gantry-cli",
            true,
            false,
            &[("gantry-web", ""), ("gantry-engine", "")],
        ),
        ("xtask", false, false, &[]),
        (
            "gantry-tests",
            false,
            true,
            &[("gantry-engine", "dev"), ("gantry-cli", "dev")],
        ),
        ("gantry-benches", false, true, &[("gantry-detect", "dev")]),
    ];

    /// The violations of `GOOD` with one member replaced: (crate, rule, what).
    fn violations_with(replaced: Member) -> Vec<(String, &'static str, String)> {
        let mut members: Vec<Member> = GOOD.to_vec();
        match members.iter_mut().find(|m| m.0 == replaced.0) {
            Some(m) => *m = replaced,
            None => members.push(replaced),
        }
        let packages = packages(&metadata_of(&members)).expect("metadata");
        dependency_violations(&packages)
            .into_iter()
            .map(|v| (v.krate, v.rule, v.what))
            .collect()
    }

    fn one(krate: &str, rule: &'static str, what: &str) -> Vec<(String, &'static str, String)> {
        vec![(krate.into(), rule, what.into())]
    }

    #[test]
    fn metadata_is_read_into_workspace_dependencies() {
        let packages = packages(&metadata_of(GOOD)).expect("metadata");
        assert_eq!(packages.len(), 14);
        let resolve = &packages[7];
        assert_eq!(resolve.name, "gantry-resolve");
        assert_eq!(
            resolve.deps,
            [
                ("gantry-detect".to_string(), Kind::Normal),
                ("gantry-geometry".to_string(), Kind::Normal)
            ]
        );
        assert!(resolve.is_library());
        let tests = &packages[12];
        assert!(tests.lib && !tests.publishable && !tests.is_library());
        assert_eq!(tests.deps[0], ("gantry-engine".to_string(), Kind::Dev));
        assert!(!packages[10].lib, "gantry-cli has only a bin target");
        assert_eq!(packages[0].dir, PathBuf::from("/w/gantry-units"));
    }

    #[test]
    fn the_intended_graph_passes() {
        assert_eq!(violations_with(GOOD[0]), []);
    }

    #[test]
    fn a_search_crate_that_knows_the_scene_fails() {
        assert_eq!(
            violations_with(("gantry-pathfind", true, true, &[("gantry-geometry", "")])),
            one(
                "gantry-pathfind",
                "pathfind knows no scene: it sees arms only through MapOracle / SearchSpace",
                "depends on gantry-geometry"
            )
        );
        assert_eq!(
            violations_with((
                "gantry-dispatch",
                true,
                true,
                &[("gantry-spline", ""), ("gantry-engine", "dev")]
            )),
            one(
                "gantry-dispatch",
                "dispatch knows no scene: it feeds InterpolationSegments to MotionControllers",
                "has a dev-dependency on gantry-engine"
            )
        );
        assert_eq!(
            violations_with(("gantry-dsl", true, true, &[("gantry-detect", "build")])),
            one(
                "gantry-dsl",
                "dsl knows no scene: it sees devices only through Catalogue",
                "has a build-dependency on gantry-detect"
            )
        );
    }

    #[test]
    fn a_library_on_the_cli_or_the_web_crate_fails() {
        assert_eq!(
            violations_with((
                "gantry-engine",
                true,
                true,
                &[("gantry-dsl", ""), ("gantry-web", "dev")]
            )),
            one(
                "gantry-engine",
                "no library depends on the CLI or the web crate",
                "has a dev-dependency on gantry-web"
            )
        );
        assert_eq!(
            violations_with((
                "gantry-web",
                true,
                true,
                &[("gantry-engine", ""), ("gantry-cli", "")]
            )),
            one(
                "gantry-web",
                "no library depends on the CLI or the web crate",
                "depends on gantry-cli"
            )
        );
    }

    #[test]
    fn a_crate_reaching_up_or_sideways_fails() {
        assert_eq!(
            violations_with(("gantry-detect", true, true, &[("gantry-resolve", "dev")])),
            one(
                "gantry-detect",
                "no crate reaches up: a crate depends only on crates of lower layers",
                "has a dev-dependency on gantry-resolve"
            )
        );
        assert_eq!(
            violations_with(("gantry-spline", true, true, &[("gantry-pathfind", "")])),
            one(
                "gantry-spline",
                "crates of one layer are independent of each other",
                "depends on gantry-pathfind"
            )
        );
    }

    #[test]
    fn a_dependency_on_a_tool_fails() {
        assert_eq!(
            violations_with(("gantry-spline", true, true, &[("gantry-benches", "dev")])),
            one(
                "gantry-spline",
                "tools (xtask, tests, benches) depend on crates, no crate on them",
                "has a dev-dependency on gantry-benches"
            )
        );
    }

    #[test]
    fn a_crate_missing_from_the_graph_fails() {
        assert_eq!(
            violations_with(("gantry-vision", true, true, &[("gantry-units", "")])),
            one(
                "gantry-vision",
                "every crate has its place in the crate graph",
                "is not in the crate graph"
            )
        );
        let mut members: Vec<Member> = GOOD.to_vec();
        members.retain(|m| m.0 != "gantry-web");
        let cli = members
            .iter_mut()
            .find(|m| m.0 == "gantry-cli")
            .expect("cli");
        cli.3 = &[("gantry-engine", "")];
        let packages = packages(&metadata_of(&members)).expect("metadata");
        let v = dependency_violations(&packages);
        assert_eq!(v.len(), 1, "{v:?}");
        assert_eq!(
            (v[0].krate.as_str(), v[0].what.as_str()),
            (
                "gantry-web",
                "is in the crate graph but not a workspace member"
            )
        );
    }

    #[test]
    fn violations_say_crate_rule_and_fix() {
        let mut members: Vec<Member> = GOOD.to_vec();
        members[2].3 = &[("gantry-detect", "")];
        let packages = packages(&metadata_of(&members)).expect("metadata");
        let v = dependency_violations(&packages);
        assert_eq!(v.len(), 1, "{v:?}");
        let text = v[0].to_string();
        assert_eq!(
            text,
            "gantry-spline: depends on gantry-detect\n    \
             rule: spline knows no scene: it smooths points under axis limits\n    \
             fix: remove gantry-detect from gantry-spline's Cargo.toml: reach what gantry-spline \
             needs through a trait of its own that a crate above implements, or move the code \
             that needs gantry-detect up into a crate above both"
        );
    }

    fn files(list: &[(&str, &str)]) -> Vec<(PathBuf, String)> {
        list.iter()
            .map(|(p, t)| (PathBuf::from(p), (*t).to_owned()))
            .collect()
    }

    fn names(items: &[Item]) -> Vec<(&str, &str, &str)> {
        items
            .iter()
            .map(|i| (i.name.as_str(), i.path.as_str(), i.at.as_str()))
            .collect()
    }

    #[test]
    fn public_items_are_those_users_can_name() {
        let lib = "//! A crate.\n\
                   pub mod route;\n\
                   mod hidden;\n\
                   mod inner;\n\
                   #[cfg(test)]\n\
                   mod tests;\n\
                   pub use inner::{\n    deep::Exported,\n    Shown as Renamed,\n};\n\
                   pub use gantry_units::Axis; // another crate's item\n\
                   pub fn top() {}\n\
                   pub(crate) fn internal() {}\n\
                   #[cfg(doctest)]\n\
                   pub struct ReadmeDoctests;\n";
        let route = "/// Doc.\n\
                     #[derive(Debug)]\n\
                     pub enum Strategy { A }\n\
                     impl Strategy {\n    pub fn new() -> Self { Strategy::A }\n}\n\
                     pub const fn limit() -> u32 { 1 }\n\
                     #[doc(hidden)]\n\
                     pub fn secret() {}\n";
        let inner = "pub mod deep;\npub struct Shown;\npub struct NotReexported;\n";
        let deep = "pub trait Exported {}\npub type Other = u8;\n";
        let hidden = "pub struct Private;\n";
        let tests = "pub fn helper() {}\n";
        let src = files(&[
            ("lib.rs", lib),
            ("route.rs", route),
            ("inner/mod.rs", inner),
            ("inner/deep.rs", deep),
            ("hidden.rs", hidden),
            ("tests.rs", tests),
        ]);
        let items = public_items("gantry-x", "crates/x", &src);
        assert_eq!(
            names(&items),
            [
                ("top", "gantry_x::top", "crates/x/src/lib.rs:12"),
                (
                    "Strategy",
                    "gantry_x::route::Strategy",
                    "crates/x/src/route.rs:3"
                ),
                ("limit", "gantry_x::route::limit", "crates/x/src/route.rs:7"),
                (
                    "Renamed",
                    "gantry_x::Renamed",
                    "crates/x/src/inner/mod.rs:2"
                ),
                (
                    "Exported",
                    "gantry_x::Exported",
                    "crates/x/src/inner/deep.rs:1"
                ),
            ]
        );
        assert_eq!(items[1].kind, "enum");
        assert_eq!(items[2].kind, "fn");
    }

    #[test]
    fn a_reexported_module_is_public_where_it_is_reexported() {
        let src = files(&[
            ("lib.rs", "mod live;\npub use live::script;\n"),
            ("live/mod.rs", "pub mod script;\npub struct Inside;\n"),
            ("live/script.rs", "pub fn parse() {}\n"),
        ]);
        assert_eq!(
            names(&public_items("gantry-engine", "crates/engine", &src)),
            [(
                "parse",
                "gantry_engine::script::parse",
                "crates/engine/src/live/script.rs:1"
            )]
        );
    }

    #[test]
    fn use_trees_name_their_leaves() {
        let pairs = |v: &[(&str, &str)]| -> Vec<(String, String)> {
            v.iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect()
        };
        assert_eq!(
            use_leaves("a::{b::C, D as E, f, g::*, self}"),
            pairs(&[("C", "C"), ("D", "E"), ("f", "f")])
        );
        assert_eq!(use_leaves("live::script"), pairs(&[("script", "script")]));
        assert_eq!(
            pub_use_trees("pub use a::B;\n  pub use x::Y;\npub use c::{\n    D,\n}; // x\n"),
            ["a::B", "c::{    D,}"]
        );
    }

    #[test]
    fn a_name_in_two_crates_is_a_duplicate_with_both_paths() {
        let item = |name: &str, path: &str, at: &str| Item {
            name: name.into(),
            kind: "enum".into(),
            path: path.into(),
            at: at.into(),
        };
        let items = vec![
            (
                "gantry-pathfind".to_string(),
                vec![
                    item("ResolveConfig", "gantry_pathfind::ResolveConfig", "p.rs:3"),
                    item("Route", "gantry_pathfind::Route", "p.rs:9"),
                ],
            ),
            (
                "gantry-spline".to_string(),
                vec![
                    item(
                        "ResolveConfig",
                        "gantry_spline::route::ResolveConfig",
                        "s.rs:5",
                    ),
                    item(
                        "ResolveConfig",
                        "gantry_spline::other::ResolveConfig",
                        "s.rs:50",
                    ),
                ],
            ),
            (
                "gantry-units".to_string(),
                vec![item("Length", "gantry_units::Length", "u.rs:1")],
            ),
        ];
        let found = duplicates(&items);
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].name, "ResolveConfig");
        let v = found[0].violation();
        assert_eq!(v.krate, "gantry-pathfind, gantry-spline");
        assert_eq!(
            v.what,
            "`ResolveConfig` is defined in each: enum gantry_pathfind::ResolveConfig (p.rs:3); \
             enum gantry_spline::route::ResolveConfig (s.rs:5)"
        );

        // On a pending list it is pending, not a violation; another entry that is no longer
        // duplicated is stale.
        let pending = [
            ("ResolveConfig", "a rename under way"),
            ("Gone", "renamed already"),
        ];
        let mut tidy = Tidy::default();
        judge_duplicates(found, &pending, &mut tidy);
        assert_eq!(tidy.pending.len(), 1);
        assert_eq!(tidy.violations.len(), 1);
        assert!(tidy
            .violations
            .iter()
            .all(|v| v.rule == "PENDING_RENAMES lists only names that are still duplicated"));
    }

    #[test]
    fn a_duplicate_off_the_list_fails() {
        let item = |krate: &str| Item {
            name: "Route".into(),
            kind: "struct".into(),
            path: format!("{krate}::Route"),
            at: String::new(),
        };
        let items = vec![
            ("a".to_string(), vec![item("a")]),
            ("b".to_string(), vec![item("b")]),
        ];
        let mut tidy = Tidy::default();
        judge_duplicates(duplicates(&items), PENDING_RENAMES, &mut tidy);
        assert!(tidy.pending.is_empty());
        assert!(tidy
            .violations
            .iter()
            .any(|v| v.what.starts_with("`Route`")));
    }

    /// The workspace itself follows the rules; every name on PENDING_RENAMES is still duplicated
    /// (the check reports a stale entry as a violation).
    #[test]
    fn the_workspace_is_tidy() {
        let tidy = check().expect("cargo metadata runs");
        let shown: Vec<String> = tidy.violations.iter().map(|v| v.to_string()).collect();
        assert!(tidy.violations.is_empty(), "{}", shown.join("\n"));
        for (name, _) in PENDING_RENAMES {
            assert!(
                tidy.pending.iter().any(|d| d.name == *name),
                "`{name}` is no longer duplicated: take it off PENDING_RENAMES"
            );
        }
    }

    /// The layer table of docs/ARCHITECTURE.md ("| 0 | `units`, `pathfind`, `spline` | …") is
    /// [`LAYERS`].
    #[test]
    fn layers_match_the_architecture_doc() {
        let doc = std::fs::read_to_string(root().join("docs/ARCHITECTURE.md")).expect("the doc");
        let section = doc
            .split("## Crate graph and dependency rules")
            .nth(1)
            .expect("the doc has the section");
        let mut layers: Vec<Vec<String>> = Vec::new();
        for line in section.lines().take_while(|l| !l.starts_with("## ")) {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let Some(Ok(n)) = cells.get(1).map(|c| c.parse::<usize>()) else {
                continue;
            };
            assert_eq!(n, layers.len(), "layers in order: {line}");
            layers.push(
                cells[2]
                    .split(',')
                    .map(|c| format!("gantry-{}", c.trim().trim_matches('`')))
                    .collect(),
            );
        }
        let table: Vec<Vec<String>> = LAYERS
            .iter()
            .map(|l| l.iter().map(|c| c.to_string()).collect())
            .collect();
        assert_eq!(layers, table);
    }
}
