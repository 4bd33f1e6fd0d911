//! Scene loading: the issue's reference file, the embedded default deck, and every validation error.

use gantry_geometry::{default_scene, load_scene_str, Axis, SceneError};

const TWO_ARMS: &str = r#"
name = "two arms"
deck = { min = [0.0, 0.0, 0.0], max = [1500.0, 700.0, 800.0] }   # every body stays inside

[[object]]                     # passive, static box (absolute)
id = "tiprack"
min = [400.0, 100.0, 0.0]
max = [520.0, 300.0, 120.0]

[[device]]                     # a body; `parent` absent = rides the deck frame
id = "liha"
mount = [0.0, 0.0, 600.0]      # its origin when its own axes are 0, relative to the parent's origin
box = { min = [0.0, 0.0, 0.0], max = [120.0, 700.0, 150.0] }   # relative to its own origin
clearance = 2.0                # safety margin added on every side (optional, default 0)
axes.x = { range = [0.0, 1300.0], v_max = 800.0, a_max = 2000.0 }
home = { x = 100.0 }           # start value of each own axis (default: range min)

[[device]]
id = "liha/1"                  # a pipetting channel hanging from the arm
parent = "liha"
mount = [60.0, 0.0, -590.0]
box = { min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 150.0] }
axes.y = { range = [50.0, 650.0], v_max = 400.0, a_max = 1500.0 }
axes.z = { range = [0.0, 590.0], v_max = 300.0, a_max = 1500.0 }
home = { y = 150.0, z = 50.0 }
"#;

#[test]
fn reference_file_loads_with_merged_ranges() {
    let scene = load_scene_str(TWO_ARMS, "two-arms.toml").expect("reference scene loads");
    let ch = scene.body_id("liha/1").unwrap();
    let b = scene.body(ch);
    // Independent arithmetic: liha mount x 0 + range [0, 1300] + channel mount x 60.
    assert_eq!(b.merged_range[Axis::X.index()], [60.0, 1360.0]);
    // y: channel's own range only (liha has no y): mount 0 + [50, 650].
    assert_eq!(b.merged_range[Axis::Y.index()], [50.0, 650.0]);
    // z: liha mount 600 + channel mount -590 + [0, 590].
    assert_eq!(b.merged_range[Axis::Z.index()], [10.0, 600.0]);
    let origin = scene.absolute_origin(ch, &scene.home_state());
    assert_eq!(origin, [160.0, 150.0, 60.0]);
    assert_eq!(
        scene.owners(ch, Axis::X),
        vec![scene.body_id("liha").unwrap()]
    );
    assert!(scene.related(ch, scene.body_id("liha").unwrap()));
}

#[test]
fn default_scene_is_an_evo150_with_three_arms_and_carriers() {
    let scene = default_scene();
    for arm in ["liha", "roma", "mca96"] {
        let id = scene
            .body_id(arm)
            .unwrap_or_else(|| panic!("{arm} missing"));
        assert!(
            scene.body(id).axis(Axis::X).is_some(),
            "{arm} rides the x rail"
        );
    }
    for ch in 1..=8 {
        let id = scene.body_id(&format!("liha/{ch}")).unwrap();
        let b = scene.body(id);
        assert!(b.axis(Axis::Y).is_some() && b.axis(Axis::Z).is_some());
    }
    let carriers = scene.objects.iter().filter(|o| o.id.contains("_g")).count();
    assert!(carriers >= 8, "{carriers} carriers");
    assert!(scene.objects.iter().any(|o| o.id.starts_with("tips")));
    assert!(scene.objects.iter().any(|o| o.id.starts_with("trough")));
    assert!(scene.objects.iter().any(|o| o.movable));
}

fn err(text: &str) -> (usize, String) {
    match load_scene_str(text, "bad.toml") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => (e.line().unwrap_or(0), e.to_string()),
    }
}

const DECK: &str = "deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 1000.0, 1000.0] }\n";

fn dev(id: &str, extra: &str) -> String {
    format!("[[device]]\nid = \"{id}\"\nbox = {{ min = [0.0, 0.0, 0.0], max = [10.0, 10.0, 10.0] }}\n{extra}\n")
}

#[test]
fn unknown_parent_names_line_key_and_suggestion() {
    let text = format!(
        "{DECK}{}{}",
        dev("arm", ""),
        dev("arm/1", "parent = \"amr\"")
    );
    let (line, msg) = err(&text);
    assert_eq!(line, 9, "{msg}");
    assert!(msg.contains("bad.toml:9:"), "{msg}");
    assert!(
        msg.contains("device[1].parent") && msg.contains("did you mean `arm`"),
        "{msg}"
    );
}

#[test]
fn parent_cycle_is_reported() {
    let text = format!(
        "{DECK}{}{}",
        dev("a", "parent = \"b\"\nmount = [100.0, 0.0, 0.0]"),
        dev("b", "parent = \"a\"")
    );
    let (_, msg) = err(&text);
    assert!(msg.contains("cycle"), "{msg}");
}

#[test]
fn duplicate_ids_point_at_the_first_definition() {
    let text = format!(
        "{DECK}{}{}",
        dev("arm", ""),
        dev("arm", "mount = [100.0, 0.0, 0.0]")
    );
    let (line, msg) = err(&text);
    assert_eq!(line, 7);
    assert!(
        msg.contains("duplicate id `arm` (first defined on line 3)"),
        "{msg}"
    );
}

#[test]
fn empty_and_inverted_ranges() {
    let (_, msg) = err(&format!(
        "{DECK}{}",
        dev(
            "a",
            "axes.x = { range = [5.0, 1.0], v_max = 1.0, a_max = 1.0 }"
        )
    ));
    assert!(
        msg.contains("device[0].axes.x.range") && msg.contains("inverted"),
        "{msg}"
    );
    let (_, msg) = err(&format!(
        "{DECK}{}",
        dev(
            "a",
            "axes.x = { range = [5.0, 5.0], v_max = 1.0, a_max = 1.0 }"
        )
    ));
    assert!(msg.contains("empty"), "{msg}");
}

#[test]
fn non_positive_limits() {
    for (k, v) in [("v_max", "0.0"), ("a_max", "-3.0")] {
        let other = if k == "v_max" { "a_max" } else { "v_max" };
        let axis = format!("axes.x = {{ range = [0.0, 5.0], {k} = {v}, {other} = 1.0 }}");
        let (_, msg) = err(&format!("{DECK}{}", dev("a", &axis)));
        assert!(
            msg.contains(&format!("device[0].axes.x.{k}")) && msg.contains("> 0"),
            "{msg}"
        );
    }
}

/// Numbers at the edges (issue 16): magnitudes beyond `MAX_COORDINATE` and limits so small that
/// crossing the range takes longer than `MAX_TRAVERSE_SECONDS` are refused with the key; the bounds
/// themselves load.
#[test]
fn huge_coordinates_and_endless_crossings_are_refused() {
    let big = "deck = { min = [0.0, 0.0, 0.0], max = [1e308, 1000.0, 1000.0] }\n";
    let (_, msg) = err(&format!("{big}{}", dev("a", "")));
    assert!(msg.contains("`deck`") && msg.contains("within"), "{msg}");
    let (_, msg) = err(&format!("{DECK}{}", dev("a", "mount = [-1e10, 0.0, 0.0]")));
    assert!(
        msg.contains("device[0].mount") && msg.contains("within"),
        "{msg}"
    );
    let (_, msg) = err(&format!("{DECK}{}", dev("a", "clearance = 1e300")));
    assert!(msg.contains("device[0].clearance"), "{msg}");
    let (_, msg) = err(&format!(
        "{DECK}{}",
        dev(
            "a",
            "axes.x = { range = [0.0, 1e308], v_max = 1.0, a_max = 1.0 }"
        )
    ));
    assert!(
        msg.contains("device[0].axes.x.range") && msg.contains("within"),
        "{msg}"
    );
    // 1000 mm at 1e-3 mm/s: 1e6 s plus the ramp, just over the limit.
    let (_, msg) = err(&format!(
        "{DECK}{}",
        dev(
            "a",
            "axes.x = { range = [0.0, 1000.0], v_max = 1e-3, a_max = 1.0 }"
        )
    ));
    assert!(
        msg.contains("device[0].axes.x") && msg.contains("takes"),
        "{msg}"
    );
    // A triangle profile: 2·sqrt(1000 / 1e-9) = 2e6 s.
    let (_, msg) = err(&format!(
        "{DECK}{}",
        dev(
            "a",
            "axes.x = { range = [0.0, 1000.0], v_max = 1.0, a_max = 1e-9 }"
        )
    ));
    assert!(msg.contains("takes"), "{msg}");
    // At the bounds: a deck of ±1e9 and a crossing of 1000 s load.
    let edge = "deck = { min = [-1e9, 0.0, 0.0], max = [1e9, 1000.0, 1000.0] }\n";
    let ok = format!(
        "{edge}{}",
        dev(
            "a",
            "axes.x = { range = [0.0, 990.0], v_max = 1.0, a_max = 1e308 }"
        )
    );
    if let Err(e) = load_scene_str(&ok, "ok.toml") {
        panic!("a scene at the bounds is refused: {e}");
    }
}

#[test]
fn home_outside_range_or_on_missing_axis() {
    let (_, msg) = err(&format!(
        "{DECK}{}",
        dev(
            "a",
            "axes.x = { range = [0.0, 5.0], v_max = 1.0, a_max = 1.0 }\nhome = { x = 7.0 }"
        )
    ));
    assert!(
        msg.contains("device[0].home.x") && msg.contains("outside the axis range [0, 5]"),
        "{msg}"
    );
    let (_, msg) = err(&format!("{DECK}{}", dev("a", "home = { y = 1.0 }")));
    assert!(msg.contains("no own y axis"), "{msg}");
}

#[test]
fn bodies_outside_the_deck_or_overlapping() {
    let (_, msg) = err(&format!("{DECK}{}", dev("a", "mount = [995.0, 0.0, 0.0]")));
    assert!(msg.contains("not inside the deck"), "{msg}");
    let (_, msg) = err(&format!(
        "{DECK}{}{}",
        dev("a", ""),
        dev("b", "mount = [5.0, 5.0, 5.0]")
    ));
    assert!(msg.contains("overlaps device `a`"), "{msg}");
    let obj = "[[object]]\nid = \"rack\"\nmin = [5.0, 5.0, 0.0]\nmax = [50.0, 50.0, 50.0]\n";
    let (_, msg) = err(&format!("{DECK}{obj}{}", dev("a", "")));
    assert!(msg.contains("overlaps object `rack`"), "{msg}");
}

#[test]
fn exactly_bordering_bodies_are_fine() {
    let text = format!(
        "{DECK}{}{}",
        dev("a", ""),
        dev("b", "mount = [10.0, 0.0, 0.0]")
    );
    load_scene_str(&text, "ok.toml").expect("bordering boxes do not overlap");
}

#[test]
fn syntax_errors_and_unknown_keys_name_the_line() {
    let (line, msg) = err(&format!("{DECK}[[device]]\nid = \"a\"\nbox = {{ min = [0,0,0], max = [1,1,1] }}\ncolour = \"red\"\n"));
    assert_eq!(line, 5, "{msg}");
    assert!(msg.contains("colour"), "{msg}");
    let (line, _) = err("deck = { min = [0.0, 0.0, 0.0], max = [1.0, 1.0\n");
    assert_eq!(line, 1);
    assert!(matches!(
        load_scene_str("", "empty.toml"),
        Err(SceneError::Syntax { .. })
    ));
}

#[test]
fn unknown_axis_names_the_key() {
    let (_, msg) = err(&format!(
        "{DECK}{}",
        dev(
            "a",
            "axes.r = { range = [0.0, 5.0], v_max = 1.0, a_max = 1.0 }"
        )
    ));
    assert!(
        msg.contains("device[0].axes.r") && msg.contains("use x, y or z"),
        "{msg}"
    );
}

mod no_panic {
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn arbitrary_text_never_panics(s in "\\PC{0,200}") {
            let _ = gantry_geometry::load_scene_str(&s, "fuzz.toml");
        }

        #[test]
        fn mutated_reference_never_panics(cut in 0usize..1200, ins in "[\\[\\]{}=\".,0-9a-z\\n -]{0,8}") {
            let base = super::TWO_ARMS;
            let cut = cut.min(base.len());
            let cut = (0..=cut).rev().find(|&i| base.is_char_boundary(i)).unwrap_or(0);
            let text = format!("{}{}{}", &base[..cut], ins, &base[cut..]);
            let _ = gantry_geometry::load_scene_str(&text, "fuzz.toml");
        }
    }
}
