//! The examples of README.md, docs/request-language.md and docs/scene-format.md about wells and tips
//! (issue 17), run: the README's tip protocol plans and executes on the default deck, every error
//! row of the request language's tables is the error the engine gives, and the scene format's
//! opening grids load with the centres worked out by hand; the README's MCA96 tip protocol plans and
//! executes on `scenes/evo150-mca96.toml`, whose bare head is the scene format's example.

use gantry_engine::{Config, Engine};
use gantry_geometry::{default_scene, load_scene_str, OpeningIndex};

use crate::checker::assert_valid;
use crate::scenarios::report_json;
use crate::twin::Twin;

const README: &str = include_str!("../../README.md");
const LANGUAGE: &str = include_str!("../../docs/request-language.md");
const SCENE_FORMAT: &str = include_str!("../../docs/scene-format.md");

/// The fenced block (without its fences) that follows the first line containing `marker`.
fn block_after<'a>(doc: &'a str, marker: &str, fence: &str) -> &'a str {
    let from = doc.find(marker).unwrap_or_else(|| panic!("no {marker:?}"));
    let rest = &doc[from..];
    let open = rest.find(fence).expect("a block") + fence.len();
    let body = &rest[open..];
    &body[..body.find("```").expect("closed")]
}

/// The `| `request` | error |` rows of the table after `marker`.
fn error_rows<'a>(doc: &'a str, marker: &str) -> Vec<(&'a str, &'a str)> {
    let from = doc.find(marker).unwrap_or_else(|| panic!("no {marker:?}"));
    doc[from..]
        .lines()
        .skip_while(|l| !l.starts_with("| request"))
        .skip(2)
        .take_while(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split(" | ").collect();
            let request = cells[0].trim_start_matches("| `").trim_end_matches('`');
            let error = cells[1].trim_end_matches(" |");
            (request, error)
        })
        .collect()
}

#[test]
fn the_readme_tip_protocol_runs_on_the_default_deck() {
    let e = Twin::new(default_scene());
    let block = block_after(README, "Tips: on the default deck", "```text\n");
    let mut n = 0;
    for line in block.lines() {
        let request = line.split('#').next().unwrap().trim();
        if request.is_empty() {
            continue;
        }
        let plan = e
            .plan(request)
            .unwrap_or_else(|err| panic!("{request}: {err}"));
        assert_valid(&report_json(&plan));
        e.commit(&plan).unwrap();
        n += 1;
    }
    assert_eq!(n, 4);
}

#[test]
fn the_error_tables_of_the_request_language_are_what_the_engine_says() {
    let engine = Engine::new(default_scene(), Config::default()).unwrap();
    let rows = error_rows(LANGUAGE, "Those of wells:");
    assert_eq!(rows.len(), 11);
    for (request, error) in rows {
        let err = engine.plan(request).unwrap_err().to_string();
        // The table abbreviates with `…`: each part is in the message, in order.
        let mut at = 0;
        for part in error.split(" … ") {
            let part = part.trim_matches('…').trim();
            let found = err[at..].find(part);
            assert!(found.is_some(), "{request}: {part:?} not in {err}");
            at += found.unwrap() + part.len();
        }
    }
    let tipped = Engine::new(default_scene(), Config::default()).unwrap();
    tipped
        .plan_and_commit("take liha/1 tips200_1:A1", 0.0)
        .unwrap();
    let rows = error_rows(LANGUAGE, "Those of tips");
    assert_eq!(rows.len(), 6);
    for (request, error) in rows {
        let err = tipped.plan(request).unwrap_err().to_string();
        assert!(err.contains(error), "{request}: {error:?} not in {err}");
    }
    // Every request of the statements table parses.
    let from = LANGUAGE.find("## Statements").unwrap();
    for line in LANGUAGE[from..]
        .lines()
        .skip(4)
        .take_while(|l| l.starts_with("| `"))
    {
        let request = line.split('`').nth(1).unwrap();
        gantry_dsl::parse(request).unwrap_or_else(|e| panic!("{request}: {e}"));
    }
}

#[test]
fn the_scene_formats_opening_grids_load_with_their_hand_computed_centres() {
    for (marker, id, a1) in [
        // plate_1: A1 14.38 right of x 493.12, 11.24 in front of y 344.69.
        (
            "Labware a channel pipettes into",
            "plate_1",
            [507.5, 333.45],
        ),
        // tips200_1: A1 12.2 right of x 201.3, 13.2 in front of y 354.2.
        ("A tip rack is an object", "tips200_1", [213.5, 341.0]),
    ] {
        let object = block_after(SCENE_FORMAT, marker, "```toml\n");
        let text = format!(
            "name = \"doc\"\ndeck = {{ min = [0.0, -30.0, 0.0], max = [1315.0, 780.0, 765.0] }}\n{object}"
        );
        let scene = load_scene_str(&text, "doc.toml").unwrap_or_else(|e| panic!("{id}: {e}"));
        let o = &scene.objects[scene.object_id(id).expect("object").index()];
        let grid = o.openings.expect("openings");
        let c = grid.centre(&o.aabb, OpeningIndex { row: 0, column: 0 });
        for a in 0..2 {
            assert!((c[a] - a1[a]).abs() < 1e-9, "{id}: {c:?}");
        }
    }
}

#[test]
fn the_scene_formats_tip_grid_is_the_default_deck_s_mca96_tips() {
    // The block hangs from `mca96/1`: give it a housing to hang from, at the deck's mounts.
    let block = block_after(SCENE_FORMAT, "### Tip grids", "```toml\n");
    let text = format!(
        "name = \"doc\"\ndeck = {{ min = [0.0, -30.0, 0.0], max = [1315.0, 780.0, 765.0] }}\n[[device]]\nid = \"mca96/1\"\nmount = [600.0, 300.0, 0.0]\nbox = {{ min = [-75.0, -55.0, 47.5], max = [75.0, 55.0, 330.0] }}\naxes.z = {{ range = [40.0, 250.0], v_max = 100.0, a_max = 1000.0 }}\nhome = {{ z = 250.0 }}\n{block}"
    );
    let doc = load_scene_str(&text, "doc.toml").unwrap_or_else(|e| panic!("{e}"));
    let deck = default_scene();
    let body = |s: &gantry_geometry::Scene| s.body(s.body_id("mca96/1/tips").unwrap()).clone();
    let (d, want) = (body(&doc), body(&deck));
    assert_eq!((d.shape, d.tip_grid), (want.shape, want.tip_grid));
}

fn mca_deck() -> gantry_geometry::Scene {
    let rel = "scenes/evo150-mca96.toml";
    let text = std::fs::read_to_string(gantry_throughput::root().join(rel)).expect("deck file");
    load_scene_str(&text, rel).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

#[test]
fn the_readme_mca96_tip_protocol_runs_on_the_mca96_deck() {
    let e = Twin::new(mca_deck());
    let block = block_after(README, "MCA96 tips: the default deck", "```text\n");
    let mut n = 0;
    for line in block.lines() {
        let request = line.split('#').next().unwrap().trim();
        if request.is_empty() {
            continue;
        }
        let plan = e
            .plan(request)
            .unwrap_or_else(|err| panic!("{request}: {err}"));
        assert_valid(&report_json(&plan));
        e.commit(&plan).unwrap();
        n += 1;
    }
    assert_eq!(n, 8);
    // The take emptied mca_tips_1: the drop the comment names as the alternative is accepted now.
    let plan = e.plan("take mca96/1 mca_tips_2").expect("a full rack");
    e.commit(&plan).unwrap();
    let plan = e.plan("free mca96/1 mca_tips_1").expect("an empty rack");
    assert_valid(&report_json(&plan));
    e.commit(&plan).unwrap();
}

#[test]
fn the_scene_formats_bare_head_is_the_mca96_deck_s() {
    // The block hangs from `mca96/1`: give it a housing to hang from (the MCA96 deck's, from 11).
    let block = block_after(
        SCENE_FORMAT,
        "A head whose tips are taken and dropped",
        "```toml\n",
    );
    let text = format!(
        "name = \"doc\"\ndeck = {{ min = [0.0, -30.0, 0.0], max = [1315.0, 780.0, 765.0] }}\n[[device]]\nid = \"mca96/1\"\nmount = [600.0, 300.0, 0.0]\nbox = {{ min = [-75.0, -55.0, 11.0], max = [75.0, 55.0, 330.0] }}\naxes.z = {{ range = [40.0, 250.0], v_max = 100.0, a_max = 1000.0 }}\nhome = {{ z = 250.0 }}\n{block}"
    );
    let doc = load_scene_str(&text, "doc.toml").unwrap_or_else(|e| panic!("{e}"));
    let deck = mca_deck();
    let body = |s: &gantry_geometry::Scene| s.body(s.body_id("mca96/1/tips").unwrap()).clone();
    let (d, want) = (body(&doc), body(&deck));
    assert_eq!((d.shape, d.tip_grid), (want.shape, want.tip_grid));
    assert!(d.tip_grid.is_some_and(|g| g.takes_tips));
}

#[test]
fn the_request_languages_head_tip_errors_are_what_the_engine_says() {
    let tipped = Engine::new(mca_deck(), Config::default()).unwrap();
    tipped
        .plan_and_commit("take mca96/1 mca_tips_1", 0.0)
        .unwrap();
    let rows = error_rows(LANGUAGE, "Those of a head's tips");
    assert_eq!(rows.len(), 4);
    for (request, error) in rows {
        let err = tipped.plan(request).unwrap_err().to_string();
        assert!(err.contains(error), "{request}: {error:?} not in {err}");
    }
    tipped.plan_and_commit("move mca96/1 z=160mm", 0.0).unwrap();
    tipped
        .plan_and_commit("free mca96/1 mca_waste_1", 0.0)
        .unwrap();
    for (request, error) in [
        (
            "take mca96/1 mca_tips_1",
            "`mca_tips_1` is not full: 96\nof its spots are empty",
        ),
        ("free mca96/1 mca_waste_1", "`mca96/1` has no tip to drop"),
    ] {
        let err = tipped.plan(request).unwrap_err().to_string();
        assert!(LANGUAGE.contains(error), "{error:?} not in the docs");
        assert!(
            err.contains(&error.replace('\n', " ")),
            "{request}: {error:?} not in {err}"
        );
    }
}
