//! Loading and validating scene files (TOML; format in `docs/scene-format.md`).
//!
//! The file is read into span-carrying raw structs first, so every validation error can name the file,
//! line, column and key that is wrong, and say how to fix it. Nothing in here panics on any input.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
use std::path::Path;

use gantry_units::suggest::did_you_mean;
use gantry_units::Axis;
use serde::Deserialize;
use toml::Spanned;

use crate::{
    Aabb, AxisLimits, Body, BodyId, LabwareHeights, Object, OpeningGrid, Scene, MAX_OPENING_ROWS,
};

/// The embedded default scene: a Tecan Freedom EVO 150 style deck (see the comments in the file).
pub const DEFAULT_SCENE_TOML: &str = include_str!("../scenes/evo150.toml");

/// The embedded default scene, loaded.
pub fn default_scene() -> Scene {
    // The embedded file is checked by a unit test; failing here would be a build defect.
    load_scene_str(DEFAULT_SCENE_TOML, "<default evo150 scene>")
        .unwrap_or_else(|e| unreachable!("embedded default scene is invalid: {e}"))
}

/// Why a scene file could not be loaded.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file {file}: {source}")]
    Io {
        /// The path given.
        file: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The text is not valid TOML or does not have the scene's shape.
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// File name as given.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the TOML reader said.
        message: String,
    },
    /// The file parsed but a value is not acceptable.
    #[error("{file}:{line}:{column}: `{key}`: {problem}")]
    Invalid {
        /// File name as given.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Dotted key path, e.g. `device[2].axes.x.range`.
        key: String,
        /// What is wrong and how to fix it.
        problem: String,
    },
}

impl SceneError {
    /// The line of the offending input, when known.
    pub fn line(&self) -> Option<usize> {
        match self {
            SceneError::Io { .. } => None,
            SceneError::Syntax { line, .. } | SceneError::Invalid { line, .. } => Some(*line),
        }
    }
}

/// Reads and validates a scene file.
pub fn load_scene(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
        file: file.clone(),
        source,
    })?;
    load_scene_str(&text, &file)
}

/// Parses and validates scene text; `file` is used in error messages only.
pub fn load_scene_str(text: &str, file: &str) -> Result<Scene, SceneError> {
    let ctx = Ctx { text, file };
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
        SceneError::Syntax {
            file: file.to_owned(),
            line,
            column,
            message: e.message().trim_end().to_owned(),
        }
    })?;
    build(&ctx, raw)
}

struct Ctx<'a> {
    text: &'a str,
    file: &'a str,
}

impl Ctx<'_> {
    fn err(
        &self,
        span: Range<usize>,
        key: impl Into<String>,
        problem: impl fmt::Display,
    ) -> SceneError {
        let (line, column) = line_col(self.text, span.start);
        SceneError::Invalid {
            file: self.file.to_owned(),
            line,
            column,
            key: key.into(),
            problem: problem.to_string(),
        }
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    name: Option<String>,
    deck: Spanned<RawBox>,
    #[serde(default)]
    object: Vec<Spanned<RawObject>>,
    #[serde(default)]
    device: Vec<Spanned<RawDevice>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBox {
    min: [f64; 3],
    max: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    id: Spanned<String>,
    min: [f64; 3],
    max: [f64; 3],
    #[serde(default)]
    movable: bool,
    openings: Option<Spanned<RawOpenings>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOpenings {
    rows: Spanned<i64>,
    columns: Spanned<i64>,
    pitch: Spanned<[f64; 2]>,
    first: Spanned<[f64; 2]>,
    footprint: Spanned<[f64; 2]>,
    bottom: Spanned<f64>,
    start: Option<Spanned<f64>>,
    dispense: Option<Spanned<f64>>,
    travel: Option<Spanned<f64>>,
    tip: Option<Spanned<RawTip>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTip {
    length: f64,
    fitting_depth: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDevice {
    id: Spanned<String>,
    parent: Option<Spanned<String>>,
    #[serde(default)]
    mount: [f64; 3],
    #[serde(rename = "box")]
    shape: Spanned<RawBox>,
    clearance: Option<Spanned<f64>>,
    #[serde(default)]
    axes: BTreeMap<Spanned<String>, Spanned<RawAxis>>,
    #[serde(default)]
    home: BTreeMap<Spanned<String>, Spanned<f64>>,
    #[serde(default)]
    gripper: bool,
    #[serde(default)]
    channel: bool,
    tip_grid: Option<Spanned<RawTipGrid>>,
    max_spacing: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTipGrid {
    rows: Spanned<i64>,
    columns: Spanned<i64>,
    pitch: Spanned<[f64; 2]>,
    first: Spanned<[f64; 2]>,
    footprint: Spanned<[f64; 2]>,
    #[serde(default)]
    takes_tips: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAxis {
    range: Spanned<[f64; 2]>,
    v_max: Spanned<f64>,
    a_max: Spanned<f64>,
}

/// The largest coordinate, range end or clearance a scene may give (1e9 scene units, 1000 km in mm):
/// far beyond any deck, and small enough that `f64` keeps sub-nanometre resolution (an ulp at 1e9 is
/// 1.2e-7) and every difference of two coordinates is exact to well under the checkers' 1e-6.
pub const MAX_COORDINATE: f64 = 1e9;

/// The longest time an axis may take to cross its whole range at its limits (1e6 s, 11.6 days): a
/// limit so small that a move takes longer would put the timeline where `f64` seconds no longer
/// resolve the nanoseconds the planner counts in.
pub const MAX_TRAVERSE_SECONDS: f64 = 1e6;

fn too_large(v: f64) -> bool {
    v.abs() > MAX_COORDINATE
}

/// Time to cross `d` from rest to rest under `v_max`, `a_max` (trapezoid or triangle profile).
fn traverse_seconds(d: f64, v_max: f64, a_max: f64) -> f64 {
    if d >= v_max * v_max / a_max {
        d / v_max + v_max / a_max
    } else {
        2.0 * (d / a_max).sqrt()
    }
}

fn check_box(ctx: &Ctx, b: &Spanned<RawBox>, key: &str) -> Result<Aabb, SceneError> {
    let raw = b.get_ref();
    let aabb = Aabb {
        min: raw.min,
        max: raw.max,
    };
    if !aabb.min.iter().chain(&aabb.max).all(|v| v.is_finite()) {
        return Err(ctx.err(b.span(), key, "every coordinate must be a finite number"));
    }
    if aabb.min.iter().chain(&aabb.max).any(|v| too_large(*v)) {
        return Err(ctx.err(
            b.span(),
            key,
            format!("every coordinate must lie within ±{MAX_COORDINATE:e}"),
        ));
    }
    if let Some(a) = Axis::ALL
        .into_iter()
        .find(|a| aabb.min[a.index()] > aabb.max[a.index()])
    {
        return Err(ctx.err(
            b.span(),
            key,
            format!(
                "min {a} = {} is above max {a} = {}; swap them so min <= max",
                aabb.min[a.index()],
                aabb.max[a.index()]
            ),
        ));
    }
    Ok(aabb)
}

fn build(ctx: &Ctx, raw: RawScene) -> Result<Scene, SceneError> {
    let deck = check_box(ctx, &raw.deck, "deck")?;

    let mut objects = Vec::with_capacity(raw.object.len());
    let mut object_ids: BTreeMap<String, Range<usize>> = BTreeMap::new();
    for (i, o) in raw.object.iter().enumerate() {
        let key = format!("object[{i}]");
        let ro = o.get_ref();
        let id = ro.id.get_ref().clone();
        check_id(ctx, &ro.id, &format!("{key}.id"))?;
        if let Some(first) = object_ids.get(&id) {
            let (l, _) = line_col(ctx.text, first.start);
            return Err(ctx.err(
                ro.id.span(),
                format!("{key}.id"),
                format!("duplicate id `{id}` (first defined on line {l}); ids must be unique"),
            ));
        }
        object_ids.insert(id.clone(), ro.id.span());
        let aabb = check_box(
            ctx,
            &Spanned::new(
                o.span(),
                RawBox {
                    min: ro.min,
                    max: ro.max,
                },
            ),
            &key,
        )?;
        let openings = match &ro.openings {
            Some(g) => Some(check_openings(ctx, g, &aabb, &format!("{key}.openings"))?),
            None => None,
        };
        objects.push(Object {
            id,
            aabb,
            movable: ro.movable,
            openings,
        });
    }

    // Devices: ids first, so parents can be referenced in any order.
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    for (i, d) in raw.device.iter().enumerate() {
        let rd = d.get_ref();
        let id = rd.id.get_ref();
        check_id(ctx, &rd.id, &format!("device[{i}].id"))?;
        if let Some(&j) = index.get(id) {
            let (l, _) = line_col(ctx.text, raw.device[j].get_ref().id.span().start);
            return Err(ctx.err(
                rd.id.span(),
                format!("device[{i}].id"),
                format!("duplicate id `{id}` (first defined on line {l}); ids must be unique"),
            ));
        }
        if object_ids.contains_key(id) {
            return Err(ctx.err(rd.id.span(), format!("device[{i}].id"), format!("`{id}` is already the id of an object; devices and objects share one namespace")));
        }
        index.insert(id.clone(), i);
    }
    let mut parent_of: Vec<Option<usize>> = Vec::with_capacity(raw.device.len());
    for (i, d) in raw.device.iter().enumerate() {
        let rd = d.get_ref();
        parent_of.push(match &rd.parent {
            None => None,
            Some(p) => match index.get(p.get_ref()) {
                Some(&j) => Some(j),
                None => {
                    let hint = did_you_mean(p.get_ref(), index.keys().map(String::as_str))
                        .map(|s| format!("; did you mean `{s}`?"))
                        .unwrap_or_else(|| "; define that device or remove `parent`".into());
                    return Err(ctx.err(
                        p.span(),
                        format!("device[{i}].parent"),
                        format!("unknown parent `{}`{hint}", p.get_ref()),
                    ));
                }
            },
        });
    }
    // Parents-first order (and cycle detection) by depth-first walk.
    let n = raw.device.len();
    let mut order = Vec::with_capacity(n);
    let mut mark = vec![0u8; n]; // 0 new, 1 on stack, 2 done
    for start in 0..n {
        let mut path = Vec::new();
        let mut cur = Some(start);
        while let Some(c) = cur {
            match mark[c] {
                2 => break,
                1 => {
                    let cycle: Vec<&str> = path
                        .iter()
                        .skip_while(|&&p| p != c)
                        .map(|&p: &usize| raw.device[p].get_ref().id.get_ref().as_str())
                        .collect();
                    let rd = raw.device[c].get_ref();
                    let span = rd.parent.as_ref().map_or(rd.id.span(), |p| p.span());
                    return Err(ctx.err(
                        span,
                        format!("device[{c}].parent"),
                        format!(
                            "parent chain forms a cycle ({} -> {}); a device cannot ride on itself",
                            cycle.join(" -> "),
                            cycle[0]
                        ),
                    ));
                }
                _ => {
                    mark[c] = 1;
                    path.push(c);
                    cur = parent_of[c];
                }
            }
        }
        for &p in path.iter().rev() {
            mark[p] = 2;
            order.push(p);
        }
    }
    let mut new_index = vec![0usize; n];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new;
    }

    let mut bodies = Vec::with_capacity(n);
    for &old in &order {
        let d = &raw.device[old];
        let rd = d.get_ref();
        let key = format!("device[{old}]");
        if !rd.mount.iter().all(|v| v.is_finite()) {
            return Err(ctx.err(
                d.span(),
                format!("{key}.mount"),
                "every coordinate must be a finite number",
            ));
        }
        if rd.mount.iter().any(|v| too_large(*v)) {
            return Err(ctx.err(
                d.span(),
                format!("{key}.mount"),
                format!("every coordinate must lie within ±{MAX_COORDINATE:e}"),
            ));
        }
        let shape = check_box(ctx, &rd.shape, &format!("{key}.box"))?;
        let clearance = match &rd.clearance {
            None => 0.0,
            Some(c) => {
                let v = *c.get_ref();
                if !(v.is_finite() && v >= 0.0 && !too_large(v)) {
                    return Err(ctx.err(
                        c.span(),
                        format!("{key}.clearance"),
                        format!("clearance {v} must be a number in [0, {MAX_COORDINATE:e}]"),
                    ));
                }
                v
            }
        };
        let mut axes: [Option<AxisLimits>; 3] = [None; 3];
        for (name, ax) in &rd.axes {
            let akey = format!("{key}.axes.{}", name.get_ref());
            let axis: Axis = name
                .get_ref()
                .parse()
                .map_err(|e| ctx.err(name.span(), &akey, e))?;
            let ra = ax.get_ref();
            let [lo, hi] = *ra.range.get_ref();
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(ctx.err(
                    ra.range.span(),
                    format!("{akey}.range"),
                    "range ends must be finite numbers",
                ));
            }
            if too_large(lo) || too_large(hi) {
                return Err(ctx.err(
                    ra.range.span(),
                    format!("{akey}.range"),
                    format!("range ends must lie within ±{MAX_COORDINATE:e}"),
                ));
            }
            if lo > hi {
                return Err(ctx.err(
                    ra.range.span(),
                    format!("{akey}.range"),
                    format!("range [{lo}, {hi}] is inverted; write it as [min, max]"),
                ));
            }
            if lo == hi {
                return Err(ctx.err(ra.range.span(), format!("{akey}.range"), format!("range [{lo}, {hi}] is empty; an axis that cannot move should be left out (use `mount` for a fixed offset)")));
            }
            for (what, v) in [("v_max", &ra.v_max), ("a_max", &ra.a_max)] {
                let x = *v.get_ref();
                if !(x.is_finite() && x > 0.0) {
                    return Err(ctx.err(
                        v.span(),
                        format!("{akey}.{what}"),
                        format!("{what} = {x} must be a finite number > 0"),
                    ));
                }
            }
            let (v_max, a_max) = (*ra.v_max.get_ref(), *ra.a_max.get_ref());
            let crossing = traverse_seconds(hi - lo, v_max, a_max);
            if crossing.is_nan() || crossing > MAX_TRAVERSE_SECONDS {
                return Err(ctx.err(
                    ax.span(),
                    &akey,
                    format!("crossing the range [{lo}, {hi}] at v_max = {v_max}, a_max = {a_max} takes {crossing:e} s, more than {MAX_TRAVERSE_SECONDS:e} s; raise v_max or a_max"),
                ));
            }
            axes[axis.index()] = Some(AxisLimits {
                range: [lo, hi],
                v_max: *ra.v_max.get_ref(),
                a_max: *ra.a_max.get_ref(),
            });
        }
        let mut home = [0.0; 3];
        for a in Axis::ALL {
            if let Some(l) = axes[a.index()] {
                home[a.index()] = l.range[0];
            }
        }
        for (name, v) in &rd.home {
            let hkey = format!("{key}.home.{}", name.get_ref());
            let axis: Axis = name
                .get_ref()
                .parse()
                .map_err(|e| ctx.err(name.span(), &hkey, e))?;
            let x = *v.get_ref();
            let Some(l) = axes[axis.index()] else {
                return Err(ctx.err(
                    name.span(),
                    &hkey,
                    format!(
                        "`{}` has no own {axis} axis; add `axes.{axis}` or remove this home value",
                        rd.id.get_ref()
                    ),
                ));
            };
            if !(x.is_finite() && l.range[0] <= x && x <= l.range[1]) {
                return Err(ctx.err(
                    v.span(),
                    &hkey,
                    format!(
                        "home {axis} = {x} is outside the axis range [{}, {}]",
                        l.range[0], l.range[1]
                    ),
                ));
            }
            home[axis.index()] = x;
        }
        let tip_grid = match &rd.tip_grid {
            None => None,
            Some(g) => {
                if rd.channel {
                    return Err(ctx.err(
                        g.span(),
                        format!("{key}.tip_grid"),
                        "a body is either a channel (`channel = true`) or a head with a tip grid, not both",
                    ));
                }
                Some(check_tip_grid(ctx, g, &shape, &format!("{key}.tip_grid"))?)
            }
        };
        let max_spacing = match &rd.max_spacing {
            None => None,
            Some(v) => {
                let x = *v.get_ref();
                if !(x.is_finite() && x > 0.0 && !too_large(x)) {
                    return Err(ctx.err(
                        v.span(),
                        format!("{key}.max_spacing"),
                        format!("max_spacing = {x} must be a finite distance > 0 within {MAX_COORDINATE:e}"),
                    ));
                }
                Some(x)
            }
        };
        bodies.push(Body {
            id: rd.id.get_ref().clone(),
            parent: parent_of[old].map(|p| BodyId(new_index[p] as u32)),
            mount: rd.mount,
            shape,
            clearance,
            axes,
            home,
            gripper: rd.gripper,
            channel: rd.channel,
            tip_grid,
            max_spacing,
            merged_range: [[0.0; 2]; 3],
        });
    }

    let mut scene = Scene {
        name: raw.name.unwrap_or_else(|| "unnamed scene".into()),
        deck,
        objects,
        bodies,
    };
    scene.compute_merged_ranges();

    // Placement at home: inside the deck, no overlaps with objects or unrelated bodies.
    let state = scene.home_state();
    let device_span = |b: BodyId| raw.device[order[b.index()]].get_ref().id.span();
    let device_key = |b: BodyId| format!("device[{}]", order[b.index()]);
    for b in scene.body_ids() {
        let body = scene.body(b);
        let placed = body.shape.translated(scene.absolute_origin(b, &state));
        if !scene.deck.contains(&placed) {
            return Err(ctx.err(device_span(b), device_key(b), format!("`{}` at home occupies {} which is not inside the deck {}; change its mount, box or home", body.id, fmt_box(&placed), fmt_box(&scene.deck))));
        }
        let vol = scene.volume(b, &state);
        for o in &scene.objects {
            if vol.overlaps(&o.aabb) {
                return Err(ctx.err(device_span(b), device_key(b), format!("`{}` at home (with clearance {}) overlaps object `{}`; change its home or mount", body.id, body.clearance, o.id)));
            }
        }
        for other in scene.body_ids().filter(|o| *o < b) {
            if !scene.related(b, other) && vol.overlaps(&scene.volume(other, &state)) {
                return Err(ctx.err(device_span(b), device_key(b), format!("`{}` at home overlaps device `{}` (clearances included); move one of their homes apart", body.id, scene.body(other).id)));
            }
        }
    }
    Ok(scene)
}

/// Validates an object's opening grid against its box `aabb` (format: `docs/scene-format.md`).
fn check_openings(
    ctx: &Ctx,
    g: &Spanned<RawOpenings>,
    aabb: &Aabb,
    key: &str,
) -> Result<OpeningGrid, SceneError> {
    let r = g.get_ref();
    let count = |v: &Spanned<i64>, what: &str, max: i64| grid_count(ctx, key, v, what, max);
    let rows = count(&r.rows, "rows", i64::from(MAX_OPENING_ROWS))?;
    let columns = count(&r.columns, "columns", 100_000)?;
    let pair = |v: &Spanned<[f64; 2]>,
                what: &str,
                positive: bool|
     -> Result<[f64; 2], SceneError> {
        let p = *v.get_ref();
        let ok = p
            .iter()
            .all(|x| x.is_finite() && !too_large(*x) && (!positive || *x > 0.0) && *x >= 0.0);
        if ok {
            Ok(p)
        } else {
            let want = if positive { "> 0" } else { ">= 0" };
            Err(ctx.err(
                v.span(),
                format!("{key}.{what}"),
                format!("both values must be finite numbers {want} and within ±{MAX_COORDINATE:e}"),
            ))
        }
    };
    let pitch = pair(&r.pitch, "pitch", true)?;
    let first = pair(&r.first, "first", false)?;
    let footprint = pair(&r.footprint, "footprint", true)?;
    footprint_fits(ctx, key, &r.footprint, [columns, rows], pitch, "openings")?;
    let height = aabb.max[2] - aabb.min[2];
    let z = |v: &Spanned<f64>, what: &str, lo: f64| -> Result<f64, SceneError> {
        let h = *v.get_ref();
        if h.is_finite() && !too_large(h) && h >= lo {
            Ok(h)
        } else {
            Err(ctx.err(
                v.span(),
                format!("{key}.{what}"),
                format!("{what} = {h} must be a finite height >= {lo} above the object's bottom (min z)"),
            ))
        }
    };
    let bottom = z(&r.bottom, "bottom", 0.0)?;
    if bottom >= height {
        return Err(ctx.err(
            r.bottom.span(),
            format!("{key}.bottom"),
            format!("bottom = {bottom} is not below the object's top (its height is {height}); heights are measured from the object's min z"),
        ));
    }
    let named = |v: &Option<Spanned<f64>>, what: &str| -> Result<Option<f64>, SceneError> {
        v.as_ref().map(|v| z(v, what, bottom)).transpose()
    };
    let grid = OpeningGrid {
        rows,
        columns,
        pitch,
        first,
        footprint,
        bottom,
        heights: LabwareHeights {
            start: named(&r.start, "start")?,
            dispense: named(&r.dispense, "dispense")?,
            travel: named(&r.travel, "travel")?,
        },
        tip: match &r.tip {
            None => None,
            Some(t) => {
                let v = t.get_ref();
                let ok = |x: f64| x.is_finite() && !too_large(x) && x >= 0.0;
                if !(ok(v.length) && ok(v.fitting_depth) && v.fitting_depth < v.length) {
                    return Err(ctx.err(
                        t.span(),
                        format!("{key}.tip"),
                        format!(
                            "length = {} and fitting_depth = {} must be finite, >= 0, the fitting depth shorter than the tip",
                            v.length, v.fitting_depth
                        ),
                    ));
                }
                Some(crate::TipSpec {
                    length: v.length,
                    fitting_depth: v.fitting_depth,
                })
            }
        },
    };
    // The outermost openings' footprints stay within the object's footprint (they may touch its edge).
    let corners = [
        grid.opening_box(aabb, crate::OpeningIndex { row: 0, column: 0 }),
        grid.opening_box(
            aabb,
            crate::OpeningIndex {
                row: rows - 1,
                column: columns - 1,
            },
        ),
    ];
    let eps = 1e-9 * (1.0 + aabb.max[0].abs().max(aabb.max[1].abs()));
    for b in corners {
        for (i, axis) in ["x", "y"].into_iter().enumerate() {
            if b.min[i] < aabb.min[i] - eps || b.max[i] > aabb.max[i] + eps {
                return Err(ctx.err(
                    g.span(),
                    key,
                    format!(
                        "the grid reaches {axis} = [{}, {}], outside the object's {axis} = [{}, {}]; check rows, columns, pitch, first and footprint",
                        b.min[i], b.max[i], aabb.min[i], aabb.max[i]
                    ),
                ));
            }
        }
    }
    Ok(grid)
}

/// The finite pair `v` (both `> 0` when `positive`, else any sign) within ±[`MAX_COORDINATE`].
fn finite_pair(
    ctx: &Ctx,
    v: &Spanned<[f64; 2]>,
    key: &str,
    positive: bool,
) -> Result<[f64; 2], SceneError> {
    let p = *v.get_ref();
    if p.iter()
        .all(|x| x.is_finite() && !too_large(*x) && (!positive || *x > 0.0))
    {
        Ok(p)
    } else {
        let want = if positive { " > 0" } else { "" };
        Err(ctx.err(
            v.span(),
            key,
            format!("both values must be finite numbers{want} within ±{MAX_COORDINATE:e}"),
        ))
    }
}

/// A grid's row or column count: a whole number in `[1, max]`, else an error at `v` naming
/// `key.what` (shared by opening grids and tip grids).
fn grid_count(
    ctx: &Ctx,
    key: &str,
    v: &Spanned<i64>,
    what: &str,
    max: i64,
) -> Result<u32, SceneError> {
    let n = *v.get_ref();
    if (1..=max).contains(&n) {
        Ok(n as u32)
    } else {
        Err(ctx.err(
            v.span(),
            format!("{key}.{what}"),
            format!("{what} = {n} must be a whole number in [1, {max}]"),
        ))
    }
}

/// A grid's footprint is no larger than its pitch on an axis with more than one cell
/// (`[columns, rows]` along x and y), or neighbouring `cells` would overlap.
fn footprint_fits(
    ctx: &Ctx,
    key: &str,
    footprint: &Spanned<[f64; 2]>,
    [columns, rows]: [u32; 2],
    pitch: [f64; 2],
    cells: &str,
) -> Result<(), SceneError> {
    let f = *footprint.get_ref();
    for (i, (axis, n)) in [("x", columns), ("y", rows)].into_iter().enumerate() {
        if n > 1 && f[i] > pitch[i] {
            return Err(ctx.err(
                footprint.span(),
                format!("{key}.footprint"),
                format!(
                    "the footprint's {axis} size {} is larger than the pitch {}; neighbouring {cells} would overlap",
                    f[i], pitch[i]
                ),
            ));
        }
    }
    Ok(())
}

/// Validates a head's tip grid against its box `shape` (format: `docs/scene-format.md`, Tip grids):
/// the box must be, on x and y, exactly the block the tips span.
fn check_tip_grid(
    ctx: &Ctx,
    g: &Spanned<RawTipGrid>,
    shape: &Aabb,
    key: &str,
) -> Result<crate::TipGrid, SceneError> {
    let r = g.get_ref();
    let count = |v: &Spanned<i64>, what: &str, max: i64| grid_count(ctx, key, v, what, max);
    let rows = count(&r.rows, "rows", i64::from(MAX_OPENING_ROWS))?;
    let columns = count(&r.columns, "columns", 1000)?;
    let pitch = finite_pair(ctx, &r.pitch, &format!("{key}.pitch"), true)?;
    let first = finite_pair(ctx, &r.first, &format!("{key}.first"), false)?;
    let footprint = finite_pair(ctx, &r.footprint, &format!("{key}.footprint"), true)?;
    footprint_fits(ctx, key, &r.footprint, [columns, rows], pitch, "tips")?;
    let grid = crate::TipGrid {
        rows,
        columns,
        pitch,
        first,
        footprint,
        takes_tips: r.takes_tips,
    };
    let [lo, hi] = grid.block();
    let eps = 1e-6;
    for (i, axis) in ["x", "y"].into_iter().enumerate() {
        if (lo[i] - shape.min[i]).abs() > eps || (hi[i] - shape.max[i]).abs() > eps {
            return Err(ctx.err(
                g.span(),
                key,
                format!(
                    "the tips span {axis} = [{}, {}] but the box is {axis} = [{}, {}]; a body with a tip grid is the block of its tips (put the head's housing in a parent body)",
                    lo[i], hi[i], shape.min[i], shape.max[i]
                ),
            ));
        }
    }
    Ok(grid)
}

fn fmt_box(b: &Aabb) -> String {
    format!(
        "[{}, {}, {}]..[{}, {}, {}]",
        b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]
    )
}

fn check_id(ctx: &Ctx, id: &Spanned<String>, key: &str) -> Result<(), SceneError> {
    let s = id.get_ref();
    let ok = !s.is_empty()
        && s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/' || c == '-');
    if ok {
        Ok(())
    } else {
        Err(ctx.err(id.span(), key, format!("`{s}` is not a valid id: start with a letter, then letters, digits, `_`, `-` or `/`")))
    }
}
