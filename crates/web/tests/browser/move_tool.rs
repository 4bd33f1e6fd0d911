//! The Move Tool in the browser (thesis chapter 6): the devices and objects it lists (§6.2), the
//! completion of commands, device ids, object ids and parameters (§6.2.2), the engine's caret
//! error under the input, and accepted moves with their live status and Continue / Pause / Abort
//! (§6.2.3), checked against what the engine itself says about each move.
//!
//! Expected values come from the scene (which bodies exist, which can grip, which objects can be
//! moved, which axes a body and its ancestors own), from the request the test sends (its target)
//! and from the error message the README documents for the same request on the command line.

use fantoccini::key::Key;
use gantry_engine::{MoveFailure, MoveState, StatementId};
use gantry_geometry::Axis;
use serde_json::Value;

use crate::ensure;
use crate::harness::{Ctx, Fail, Test, R};

/// The page loaded the scene and opened the event stream.
const READY: &str = "document.body.dataset.ready === 'true'";

/// The tests, in order.
pub fn tests() -> Vec<Test> {
    vec![
        Test {
            name: "move_tool_lists_devices_and_objects_next_to_the_viewer",
            run: lists,
        },
        Test {
            name: "move_tool_completes_commands_devices_objects_and_parameters",
            run: completion,
        },
        Test {
            name: "move_tool_shows_the_caret_error_under_the_input",
            run: caret_error,
        },
        Test {
            name: "move_tool_submit_pause_continue_abort_and_done",
            run: control,
        },
    ]
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .map(|s| s.as_str().unwrap_or_default().to_owned())
        .collect()
}

fn lists(ctx: &Ctx) -> R {
    ctx.open("/move", READY)?;
    let scene = ctx.service.live().engine().scene();
    let devices = strings(&ctx.js(
        "return [...document.querySelectorAll('#devices li')].map(li => li.dataset.id)",
        vec![],
    )?);
    let objects = strings(&ctx.js(
        "return [...document.querySelectorAll('#objects li')].map(li => li.dataset.id)",
        vec![],
    )?);
    let want_devices: Vec<String> = scene.bodies.iter().map(|b| b.id.clone()).collect();
    let want_objects: Vec<String> = scene.objects.iter().map(|o| o.id.clone()).collect();
    ensure!(devices == want_devices, "devices listed: {devices:?}");
    ensure!(objects == want_objects, "objects listed: {objects:?}");
    // §6.2.4: the viewer is part of the tool, and draws.
    ensure!(
        ctx.displayed("#viewer canvas")?,
        "no viewer next to the editor"
    );
    ctx.wait_js(
        "window.gantryViewer && gantryViewer.frames > 0 && gantryViewer.state",
        "the viewer to draw the deck",
    )?;
    ctx.no_script_errors()
}

/// The suggestions the popup shows now (empty while it is hidden).
fn suggestions(ctx: &Ctx) -> Result<Vec<String>, Fail> {
    Ok(strings(&ctx.js(
        "const p = document.getElementById('suggest'); if (p.classList.contains('hidden')) return []; return [...p.querySelectorAll('li')].map(li => li.firstChild.textContent)",
        vec![],
    )?))
}

fn input(ctx: &Ctx) -> Result<String, Fail> {
    Ok(ctx
        .js("return document.getElementById('request').value", vec![])?
        .as_str()
        .unwrap_or_default()
        .to_owned())
}

/// Empties the editor and types `text` into it.
fn retype(ctx: &Ctx, text: &str) -> R {
    ctx.js(
        "const i = document.getElementById('request'); i.value = ''; i.focus(); i.dispatchEvent(new Event('input')); return true",
        vec![],
    )?;
    ctx.type_into("#request", text)
}

/// Waits until the popup shows exactly `want` (in any order).
fn wait_suggestions(ctx: &Ctx, want: &[String]) -> R {
    let mut sorted = want.to_vec();
    sorted.sort();
    let list = serde_json::to_string(&sorted).map_err(|e| Fail(e.to_string()))?;
    ctx.wait_js(
        &format!(
            "(() => {{ const p = document.getElementById('suggest'); if (p.classList.contains('hidden')) return false; const got = [...p.querySelectorAll('li')].map(li => li.firstChild.textContent).sort(); return JSON.stringify(got) === JSON.stringify({list}); }})()"
        ),
        &format!("the suggestions {sorted:?} (shown: {:?})", suggestions(ctx)?),
    )
}

fn completion(ctx: &Ctx) -> R {
    ctx.open("/move", READY)?;
    let scene = ctx.service.live().engine().scene();
    let before = ctx.service.live().moves().len();
    // §6.2.2: commands first.
    retype(ctx, "mo")?;
    wait_suggestions(ctx, &["move".into()])?;
    ctx.keys(&char::from(Key::Tab).to_string())?;
    ensure!(input(ctx)? == "move ", "Tab took `{}`", input(ctx)?);
    // "if move is entered, a list of devices can be selected from a pop-up menu": every device,
    // and every object a gripper can carry, with the comma of `move plate_1, site_g23_2`.
    let mut want: Vec<String> = scene.bodies.iter().map(|b| b.id.clone()).collect();
    want.extend(
        scene
            .objects
            .iter()
            .filter(|o| o.movable)
            .map(|o| format!("{},", o.id)),
    );
    wait_suggestions(ctx, &want)?;
    ctx.type_into("#request", "ro")?;
    let ro: Vec<String> = want
        .iter()
        .filter(|w| w.starts_with("ro"))
        .cloned()
        .collect();
    wait_suggestions(ctx, &ro)?;
    // Arrow keys choose, Enter takes the chosen one (and does not send the request).
    let first = suggestions(ctx)?.first().cloned().unwrap_or_default();
    ctx.keys(&format!(
        "{}{}",
        char::from(Key::Down),
        char::from(Key::Enter)
    ))?;
    ensure!(
        input(ctx)? == format!("move {first} "),
        "after Down, Enter the editor holds `{}`",
        input(ctx)?
    );
    // Parameters: the axes the device can be moved on (its own and its ancestors'), absolute and
    // relative, and the keywords.
    let roma = scene
        .body_id(&first)
        .ok_or_else(|| Fail(format!("no body {first}")))?;
    let mut params = Vec::new();
    for a in Axis::ALL {
        if scene.chain(roma).any(|b| scene.body(b).axis(a).is_some()) {
            for op in ["=", "+=", "-="] {
                params.push(format!("{}{op}", a.name()));
            }
        }
    }
    params.extend(["speed=", "accel=", "priority="].map(String::from));
    wait_suggestions(ctx, &params)?;
    // After a number: its units.
    ctx.type_into("#request", "x=300")?;
    wait_suggestions(
        ctx,
        &["x=300mm", "x=300cm", "x=300um", "x=300m"].map(String::from),
    )?;
    ctx.keys(&char::from(Key::Tab).to_string())?;
    ensure!(
        input(ctx)? == format!("move {first} x=300mm "),
        "the unit was not taken: `{}`",
        input(ctx)?
    );
    // `take` is for grippers, and takes a movable object.
    retype(ctx, "take ")?;
    let grippers: Vec<String> = scene
        .bodies
        .iter()
        .filter(|b| b.gripper)
        .map(|b| b.id.clone())
        .collect();
    wait_suggestions(ctx, &grippers)?;
    ctx.type_into("#request", &format!("{} ", grippers[0]))?;
    let movable: Vec<String> = scene
        .objects
        .iter()
        .filter(|o| o.movable)
        .map(|o| o.id.clone())
        .collect();
    wait_suggestions(ctx, &movable)?;
    // A plate goes to a place that is not itself movable.
    retype(ctx, "move plate_1, site_g23")?;
    let sites: Vec<String> = scene
        .objects
        .iter()
        .filter(|o| !o.movable && o.id.starts_with("site_g23"))
        .map(|o| o.id.clone())
        .collect();
    wait_suggestions(ctx, &sites)?;
    ensure!(
        ctx.service.live().moves().len() == before,
        "completing sent a request"
    );
    ctx.no_script_errors()
}

/// The error box: its message and the caret view's lines.
fn error(ctx: &Ctx) -> Result<(String, Vec<String>), Fail> {
    let v = ctx.js(
        "const e = document.getElementById('error'); return [e.querySelector('.message').textContent, e.querySelector('.caret-view').textContent]",
        vec![],
    )?;
    let message = v[0].as_str().unwrap_or_default().to_owned();
    let caret = v[1]
        .as_str()
        .unwrap_or_default()
        .lines()
        .map(str::to_owned)
        .collect();
    Ok((message, caret))
}

fn caret_error(ctx: &Ctx) -> R {
    ctx.open("/move", READY)?;
    let before = ctx.service.live().moves().len();
    for (request, message, token) in [
        (
            "move liha/1 x=5ml",
            "`x` needs a length such as `mm` or `cm`, but `ml` is a volume",
            "5ml",
        ),
        (
            "move lihaa x=1mm",
            "unknown device `lihaa`; did you mean `liha`?",
            "lihaa",
        ),
    ] {
        retype(ctx, &format!("{request}{}", char::from(Key::Enter)))?;
        ctx.wait_js(
            "!document.getElementById('error').classList.contains('hidden')",
            &format!("the error for `{request}`"),
        )?;
        let (shown, caret) = error(ctx)?;
        ensure!(shown == message, "the message for `{request}` is `{shown}`");
        let column = request.find(token).unwrap_or(0);
        let want = vec![
            request.to_owned(),
            format!("{}{}", " ".repeat(column), "^".repeat(token.len())),
        ];
        ensure!(
            caret == want,
            "the caret for `{request}` is drawn as {caret:?}"
        );
    }
    ensure!(
        ctx.service.live().moves().len() == before,
        "a refused request became a move"
    );
    // Typing again clears the message.
    ctx.type_into("#request", "x")?;
    ctx.wait_js(
        "document.getElementById('error').classList.contains('hidden')",
        "the error to go away when the request is edited",
    )?;
    ctx.no_script_errors()
}

/// roma's absolute x now, from the engine.
fn roma_x(ctx: &Ctx) -> f64 {
    ctx.service
        .live()
        .view()
        .bodies
        .iter()
        .find(|b| b.id == "roma")
        .map_or(f64::NAN, |b| b.origin[0])
}

/// The newest move's id in the tool's table.
fn newest_row(ctx: &Ctx) -> Result<u64, Fail> {
    ctx.js(
        "const r = document.querySelector('#moves tr[data-id]'); return r ? Number(r.dataset.id) : -1",
        vec![],
    )?
    .as_u64()
    .ok_or_else(|| Fail("no move in the table".into()))
}

fn wait_row_state(ctx: &Ctx, id: u64, state: &str) -> R {
    ctx.wait_js(
        &format!(
            "document.querySelector('#moves tr[data-id=\"{id}\"]')?.dataset.state === '{state}'"
        ),
        &format!("move #{id} to be shown {state}"),
    )
}

fn engine_state(ctx: &Ctx, id: u64) -> Option<MoveState> {
    ctx.service
        .live()
        .handle(StatementId(id))
        .map(|h| h.status().state)
}

fn button_enabled(ctx: &Ctx, id: u64, act: &str) -> Result<bool, Fail> {
    Ok(ctx
        .js(
            &format!("return !document.querySelector('#moves tr[data-id=\"{id}\"] button[data-act=\"{act}\"]').disabled"),
            vec![],
        )?
        .as_bool()
        .unwrap_or(false))
}

fn control(ctx: &Ctx) -> R {
    ctx.open("/move", READY)?;
    let from = roma_x(ctx);
    let target = if from > 700.0 { 350.0 } else { 1000.0 };
    // Slow, so there is time to pause it on its way.
    let request = format!("move roma x={target}mm speed=80mm/s");
    let before = newest_row(ctx).ok();
    retype(ctx, &format!("{request}{}", char::from(Key::Enter)))?;
    ctx.wait_js(
        &format!("document.querySelector('#moves tr[data-id]')?.querySelector('.req').textContent === '{request}'"),
        "the accepted move in the list",
    )?;
    let id = newest_row(ctx)?;
    ensure!(Some(id) != before, "no new row for `{request}`");
    wait_row_state(ctx, id, "running")?;
    ensure!(
        engine_state(ctx, id) == Some(MoveState::Running),
        "the page says running, the engine {:?}",
        engine_state(ctx, id)
    );
    ensure!(
        !button_enabled(ctx, id, "resume")? && button_enabled(ctx, id, "pause")?,
        "a running move offers Continue or no Pause"
    );

    // Pause: the page and the engine agree, and roma comes to rest short of its target.
    ctx.click(&format!(
        "#moves tr[data-id=\"{id}\"] button[data-act=\"pause\"]"
    ))?;
    wait_row_state(ctx, id, "paused")?;
    ensure!(
        engine_state(ctx, id) == Some(MoveState::Paused),
        "the page says paused, the engine {:?}",
        engine_state(ctx, id)
    );
    ctx.wait_for("roma to come to rest after the pause", || {
        ctx.service
            .live()
            .view()
            .bodies
            .iter()
            .any(|b| b.id == "roma" && !b.moving)
    })?;
    let rest = roma_x(ctx);
    ensure!(
        (rest - from).abs() > 1.0 && (rest - target).abs() > 1.0,
        "paused roma rests at x = {rest}, not between {from} and {target}"
    );
    ensure!(
        button_enabled(ctx, id, "resume")? && !button_enabled(ctx, id, "pause")?,
        "a paused move offers no Continue"
    );

    // Continue: it runs again from where it stopped.
    ctx.click(&format!(
        "#moves tr[data-id=\"{id}\"] button[data-act=\"resume\"]"
    ))?;
    wait_row_state(ctx, id, "running")?;
    ctx.wait_for("roma to move again", || {
        ctx.service
            .live()
            .view()
            .bodies
            .iter()
            .any(|b| b.id == "roma" && b.moving)
    })?;

    // Abort: it ends, and the row says where roma came to rest.
    ctx.click(&format!(
        "#moves tr[data-id=\"{id}\"] button[data-act=\"abort\"]"
    ))?;
    wait_row_state(ctx, id, "aborted")?;
    let outcome = ctx
        .service
        .live()
        .handle(StatementId(id))
        .and_then(|h| h.try_outcome());
    ensure!(
        matches!(outcome, Some(Err(MoveFailure::Aborted { .. }))),
        "the engine says {outcome:?}"
    );
    ensure!(
        ["resume", "pause", "abort"]
            .iter()
            .all(|a| !button_enabled(ctx, id, a).unwrap_or(true)),
        "an aborted move still offers a control"
    );
    let time = ctx.text(&format!("#moves tr[data-id=\"{id}\"] td.time"))?;
    ensure!(time.contains(" at ("), "the aborted row shows `{time}`");

    // A move that runs to its end is shown done, at its target.
    retype(
        ctx,
        &format!("move mca96 y=300mm{}", char::from(Key::Enter)),
    )?;
    ctx.wait_js(
        "document.querySelector('#moves tr[data-id]')?.querySelector('.req').textContent === 'move mca96 y=300mm'",
        "the second move in the list",
    )?;
    let done = newest_row(ctx)?;
    wait_row_state(ctx, done, "done")?;
    let at = ctx
        .service
        .live()
        .handle(StatementId(done))
        .and_then(|h| h.try_outcome())
        .and_then(Result::ok)
        .map(|d| d.position);
    ensure!(
        at.is_some_and(|p| (p[1] - 300.0).abs() < 1e-6),
        "mca96 ended at {at:?}, not at y = 300"
    );

    // For the README: a slow move under way (its planned path in the viewer) above the others.
    // To the far end of roma's x range and slow, so that it runs for seconds whatever the earlier
    // steps left roma at: at 150 mm/s from near 400 it ran for 1.1 s, and the page went from
    // waiting to done between two looks (the test failed about 1 run in 10).
    let back = if roma_x(ctx) > 660.0 { 300.0 } else { 1050.0 };
    retype(
        ctx,
        &format!(
            "move roma x={back}mm y=500mm speed=60mm/s{}",
            char::from(Key::Enter)
        ),
    )?;
    let running = newest_row(ctx)?;
    wait_row_state(ctx, running, "running")?;
    ctx.wait_js(
        "gantryViewer.paths.some(p => p.body === 'roma')",
        "roma's planned path in the viewer",
    )?;
    retype(ctx, "move ")?;
    ctx.wait_js(
        "!document.getElementById('suggest').classList.contains('hidden')",
        "the device suggestions",
    )?;
    ctx.screenshot("move-tool", 900)?;
    ctx.no_script_errors()
}
