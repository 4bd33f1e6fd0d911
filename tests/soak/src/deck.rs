//! Random decks (thesis §2.1: one to ten root arms on one x rail, sub-devices and channels, static
//! boxes, movable objects), written as scene files and loaded through the ordinary loader, so every
//! deck the soak runs is one a user could have written.
//!
//! Layout, in mm: arm `k` parks at x = 200 + 240 k under the rail at z 420..460 and spans the deck
//! in y; its range reaches past its neighbours' homes (so requests push them along the rail). Below
//! it hang, at random, nothing, one to four pipetting channels (own y and z, siblings on one beam) or
//! a gripper chain (a y carriage and a hand with own z, `gripper = true`). Static boxes stand on the
//! floor at most 100 high, below every raised tool; plates (movable) rest on flat sites on the floor
//! in a lane kept free of boxes.

use std::fmt::Write as _;

use crate::rng::Rng;

/// Height of the tallest static box; raised tools stay above it.
pub const BOX_TOP: f64 = 100.0;
/// Arms' spacing at home along the rail.
const SLOT: f64 = 240.0;
/// The plate lane: y range kept free of static boxes.
const LANE: [f64; 2] = [380.0, 500.0];

/// An own axis of a device, as requests may address it.
#[derive(Clone, Debug)]
pub struct AxisRange {
    /// `x`, `y` or `z`.
    pub name: char,
    /// Own-axis range (for these decks equal to the absolute reach: mounts are chosen so).
    pub range: [f64; 2],
    /// The home value.
    pub home: f64,
}

/// A device requests may address.
#[derive(Clone, Debug)]
pub struct Device {
    /// Its id.
    pub id: String,
    /// Axes a request may set on it (its own, plus x of its arm for a sub-device).
    pub axes: Vec<AxisRange>,
    /// Whether it can take plates.
    pub gripper: bool,
}

/// A generated deck: the scene file and what requests can name.
#[derive(Clone, Debug)]
pub struct Deck {
    /// The scene file.
    pub toml: String,
    /// Root arms, then their sub-devices.
    pub devices: Vec<Device>,
    /// Ids of the root arms (what faults are injected into, besides sub-devices).
    pub arms: Vec<String>,
    /// Movable plates.
    pub plates: Vec<String>,
    /// Flat sites plates can be put on.
    pub sites: Vec<String>,
    /// Number of static boxes.
    pub boxes: usize,
}

impl Deck {
    /// A random deck with at most `max_arms` arms and at most `max_boxes` static boxes.
    pub fn random(rng: &mut Rng, max_arms: usize, max_boxes: usize) -> Deck {
        let arms = rng.int(1, max_arms.clamp(1, 10));
        let width = SLOT * arms as f64 + 160.0;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "name = \"soak\"\ndeck = {{ min = [0.0, 0.0, 0.0], max = [{width:.1}, 600.0, 500.0] }}"
        );
        let mut devices = Vec::new();
        let mut arm_ids = Vec::new();
        let mut arm_x = Vec::new();
        let mut grippers = Vec::new();
        for k in 0..arms {
            let id = format!("arm{k}");
            let home = 200.0 + SLOT * k as f64;
            let hw = rng.range(25.0, 60.0).round();
            let clearance = *rng.pick(&[0.0, 0.5, 2.0]);
            let reach = rng.range(100.0, 420.0).round();
            let lo = (home - reach).max(hw + clearance + 1.0);
            let hi = (home + reach).min(width - hw - clearance - 1.0);
            let (v, a) = (
                rng.range(300.0, 1200.0).round(),
                rng.range(800.0, 3000.0).round(),
            );
            let _ = writeln!(
                s,
                "\n[[device]]\nid = \"{id}\"\nmount = [0.0, 0.0, 420.0]\n\
                 box = {{ min = [-{hw:.1}, 0.0, 0.0], max = [{hw:.1}, 600.0, 40.0] }}\n\
                 clearance = {clearance:.1}\n\
                 axes.x = {{ range = [{lo:.1}, {hi:.1}], v_max = {v:.1}, a_max = {a:.1} }}\n\
                 home = {{ x = {home:.1} }}"
            );
            let x = AxisRange {
                name: 'x',
                range: [lo, hi],
                home,
            };
            arm_x.push(x.clone());
            devices.push(Device {
                id: id.clone(),
                axes: vec![x.clone()],
                gripper: false,
            });
            match rng.int(0, 6) {
                0 => {}
                1 | 2 => {
                    let hand = format!("{id}/g/1");
                    sub_gripper(&mut s, rng, &id, &x, &mut devices);
                    grippers.push(hand);
                }
                _ => {
                    let n = rng.int(1, 4);
                    sub_channels(&mut s, rng, &id, n, &x, &mut devices);
                }
            }
            arm_ids.push(id);
        }

        // Plates on flat sites in the lane, only where some gripper can get (every arm's x range).
        let mut plates = Vec::new();
        let mut sites = Vec::new();
        let mut keep_out: Vec<[f64; 4]> = Vec::new();
        if !grippers.is_empty() {
            let n_sites = rng.int(2, (2 * arms).min(8));
            let mut x0 = 40.0;
            for j in 0..n_sites {
                x0 += rng.range(0.0, 120.0);
                if x0 + 90.0 > width - 40.0 {
                    break;
                }
                let y0 = rng.range(LANE[0], LANE[1] - 90.0).round();
                let id = format!("site{j}");
                let _ = writeln!(
                    s,
                    "\n[[object]]\nid = \"{id}\"\nmin = [{x0:.1}, {y0:.1}, 0.0]\nmax = [{:.1}, {:.1}, 0.0]",
                    x0 + 90.0,
                    y0 + 90.0
                );
                keep_out.push([x0, y0, x0 + 90.0, y0 + 90.0]);
                if rng.chance(0.5) {
                    let p = format!("plate{}", plates.len());
                    let _ = writeln!(
                        s,
                        "\n[[object]]\nid = \"{p}\"\nmin = [{:.1}, {:.1}, 0.0]\nmax = [{:.1}, {:.1}, 15.0]\nmovable = true",
                        x0 + 5.0,
                        y0 + 5.0,
                        x0 + 85.0,
                        y0 + 85.0
                    );
                    plates.push(p);
                }
                sites.push(id);
                x0 += 100.0;
            }
        }

        // Static boxes: mostly a few, sometimes hundreds.
        let boxes = if rng.chance(0.25) {
            rng.int(0, max_boxes)
        } else {
            rng.int(0, max_boxes.min(30))
        };
        for b in 0..boxes {
            let (w, d, h) = (
                rng.range(5.0, 60.0).round(),
                rng.range(5.0, 80.0).round(),
                rng.range(5.0, BOX_TOP).round(),
            );
            let x0 = rng.range(0.0, width - w).round();
            let y0 = rng.range(0.0, 600.0 - d).round();
            let crosses_lane = y0 < LANE[1] && y0 + d > LANE[0];
            let on_site = keep_out
                .iter()
                .any(|k| x0 < k[2] && x0 + w > k[0] && y0 < k[3] && y0 + d > k[1]);
            if crosses_lane || on_site {
                continue;
            }
            let _ = writeln!(
                s,
                "\n[[object]]\nid = \"box{b}\"\nmin = [{x0:.1}, {y0:.1}, 0.0]\nmax = [{:.1}, {:.1}, {h:.1}]",
                x0 + w,
                y0 + d
            );
        }
        Deck {
            toml: s,
            devices,
            arms: arm_ids,
            plates,
            sites,
            boxes,
        }
    }
}

/// One to four channels on one beam: own y (each keeps room for its neighbours) and z (raised at
/// home above every box); absolute y and z equal the own values (mount 0 on y, −420 on z).
fn sub_channels(
    s: &mut String,
    rng: &mut Rng,
    arm: &str,
    n: usize,
    x: &AxisRange,
    devices: &mut Vec<Device>,
) {
    let clearance = *rng.pick(&[0.0, 0.5]);
    let (v, a) = (
        rng.range(150.0, 500.0).round(),
        rng.range(800.0, 2500.0).round(),
    );
    for j in 1..=n {
        let id = format!("{arm}/{j}");
        let pitch = 12.0;
        let lo = 20.0 + pitch * (j - 1) as f64;
        let hi = 580.0 - pitch * (n - j) as f64;
        let home = 60.0 + 90.0 * (j - 1) as f64;
        let _ = writeln!(
            s,
            "\n[[device]]\nid = \"{id}\"\nparent = \"{arm}\"\nmount = [0.0, 0.0, -420.0]\n\
             box = {{ min = [-4.5, -4.5, 0.0], max = [4.5, 4.5, 300.0] }}\nclearance = {clearance:.1}\n\
             axes.y = {{ range = [{lo:.1}, {hi:.1}], v_max = {v:.1}, a_max = {a:.1} }}\n\
             axes.z = {{ range = [0.0, 110.0], v_max = {v:.1}, a_max = {a:.1} }}\n\
             home = {{ y = {home:.1}, z = 110.0 }}"
        );
        devices.push(Device {
            id,
            axes: vec![
                x.clone(),
                AxisRange {
                    name: 'y',
                    range: [lo, hi],
                    home,
                },
                AxisRange {
                    name: 'z',
                    range: [0.0, 110.0],
                    home: 110.0,
                },
            ],
            gripper: false,
        });
    }
}

/// A gripper chain: a y carriage `arm/g` under the arm and the hand `arm/g/1` with own z
/// (absolute z = own z), raised at home above every box.
fn sub_gripper(s: &mut String, rng: &mut Rng, arm: &str, x: &AxisRange, devices: &mut Vec<Device>) {
    let carriage = format!("{arm}/g");
    let hand = format!("{carriage}/1");
    let (v, a) = (
        rng.range(200.0, 600.0).round(),
        rng.range(800.0, 2000.0).round(),
    );
    let _ = writeln!(
        s,
        "\n[[device]]\nid = \"{carriage}\"\nparent = \"{arm}\"\nmount = [0.0, 0.0, -40.0]\n\
         box = {{ min = [-30.0, -30.0, 0.0], max = [30.0, 30.0, 40.0] }}\n\
         axes.y = {{ range = [60.0, 540.0], v_max = {v:.1}, a_max = {a:.1} }}\nhome = {{ y = 300.0 }}\n\
         \n[[device]]\nid = \"{hand}\"\nparent = \"{carriage}\"\nmount = [0.0, 0.0, -380.0]\n\
         box = {{ min = [-15.0, -45.0, 0.0], max = [15.0, 45.0, 180.0] }}\nclearance = 0.5\ngripper = true\n\
         axes.z = {{ range = [0.0, 200.0], v_max = {v:.1}, a_max = {a:.1} }}\nhome = {{ z = 200.0 }}"
    );
    let y = AxisRange {
        name: 'y',
        range: [60.0, 540.0],
        home: 300.0,
    };
    devices.push(Device {
        id: carriage,
        axes: vec![x.clone(), y.clone()],
        gripper: false,
    });
    devices.push(Device {
        id: hand,
        axes: vec![
            x.clone(),
            y,
            AxisRange {
                name: 'z',
                range: [0.0, 200.0],
                home: 200.0,
            },
        ],
        gripper: true,
    });
}
