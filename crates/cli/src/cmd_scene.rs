//! `gantry scene [FILE]`: the bodies with their own axes and merged ranges, and the objects.

use gantry_geometry::{Axis, Scene};

fn n(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn range(r: [f64; 2]) -> String {
    format!("[{}, {}]", n(r[0]), n(r[1]))
}

fn table(rows: &[Vec<String>]) -> String {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..cols)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        let line: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(c, s)| format!("{s:<w$}", w = widths[c]))
            .collect();
        out.push_str(line.join("  ").trim_end());
        out.push('\n');
        if i == 0 {
            let rule: Vec<String> = widths.iter().map(|w| "-".repeat(*w)).collect();
            out.push_str(&rule.join("  "));
            out.push('\n');
        }
    }
    out
}

/// The text (or JSON) `gantry scene` prints.
pub fn render(scene: &Scene, json: bool) -> anyhow::Result<String> {
    if json {
        return Ok(format!("{}\n", serde_json::to_string_pretty(scene)?));
    }
    let mut out = format!(
        "scene: {}\ndeck: {} x {} x {} (x {}, y {}, z {})\n\n",
        scene.name,
        n(scene.deck.max[0] - scene.deck.min[0]),
        n(scene.deck.max[1] - scene.deck.min[1]),
        n(scene.deck.max[2] - scene.deck.min[2]),
        range([scene.deck.min[0], scene.deck.max[0]]),
        range([scene.deck.min[1], scene.deck.max[1]]),
        range([scene.deck.min[2], scene.deck.max[2]]),
    );
    let mut rows = vec![vec![
        "body".to_string(),
        "parent".into(),
        "own axes (range, v_max, a_max)".into(),
        "merged x".into(),
        "merged y".into(),
        "merged z".into(),
        "clearance".into(),
    ]];
    for b in &scene.bodies {
        let own: Vec<String> = Axis::ALL
            .into_iter()
            .filter_map(|a| {
                b.axis(a)
                    .map(|l| format!("{a} {} {} {}", range(l.range), n(l.v_max), n(l.a_max)))
            })
            .collect();
        let parent = b
            .parent
            .map_or("-".to_string(), |p| scene.body(p).id.clone());
        let merged = |a: Axis| range(b.merged_range[a.index()]);
        rows.push(vec![
            format!("{}{}", b.id, if b.gripper { " (gripper)" } else { "" }),
            parent,
            if own.is_empty() {
                "-".into()
            } else {
                own.join("; ")
            },
            merged(Axis::X),
            merged(Axis::Y),
            merged(Axis::Z),
            n(b.clearance),
        ]);
    }
    out.push_str(&table(&rows));
    out.push('\n');
    let mut rows = vec![vec![
        "object".to_string(),
        "min".into(),
        "max".into(),
        "movable".into(),
    ]];
    for o in &scene.objects {
        let p = |v: [f64; 3]| format!("[{}, {}, {}]", n(v[0]), n(v[1]), n(v[2]));
        rows.push(vec![
            o.id.clone(),
            p(o.aabb.min),
            p(o.aabb.max),
            if o.movable { "yes".into() } else { "-".into() },
        ]);
    }
    out.push_str(&table(&rows));
    out.push_str("\nunits: mm, mm/s, mm/s^2\n");
    Ok(out)
}
