//! A target that puts a moving body (or the object its gripper holds) inside a passive object can
//! never be reached: refused at once, with the object named, instead of searching. A channel's
//! target inside one of an object's openings is not inside the object, and a tip on a channel
//! counts as part of its box (issue 17).

use super::*;

/// Refuses a goal outside a driver's range or the deck, or one that puts a moving body inside an
/// object — judged where the mover's carriers will be once their committed motions have ended
/// (`settled`).
pub(crate) fn check_target(
    planner: &MovePlanner<'_>,
    tl: &Timeline,
    t0: f64,
    settled: &State,
) -> Result<(), Blockage> {
    let scene = planner.scene;
    let t_settled = tl.makespan().max(t0);
    planner.fits(settled, planner.goal)?;
    let mut at_goal = settled.clone();
    for axis in Axis::ALL {
        if let Some(d) = planner.drivers[axis.index()] {
            at_goal.axis_values[d.body.index()][axis.index()] =
                planner.goal[axis.index()] - d.offset;
        }
    }
    let volumes = volumes_at_goal(planner, tl, settled, &at_goal, t_settled);
    let Some(all) = volumes.iter().map(|(_, v)| *v).reduce(|a, b| a.union(&b)) else {
        return Ok(());
    };
    // Against the objects where they are at the move's start, culled by the box around all the
    // volumes before the pairwise test.
    let near: Vec<(usize, gantry_geometry::Aabb)> = (0..scene.objects.len())
        .filter_map(|i| {
            let id = ObjectId(i as u32);
            if planner.exempt == Some(id) || tl.detector.carrier_at(id, t0).is_some() {
                return None;
            }
            let aabb = tl.detector.object_box_at(id, t0)?;
            all.overlaps(&aabb).then_some((i, aabb))
        })
        .collect();
    // A channel may stand in an opening of an object no gripper ever takes (detection's rule,
    // `docs/scene-format.md`): footprint strictly inside one opening (a head: every tip inside
    // one), bottom not below its bottom.
    let in_opening = |b: BodyId,
                      held: Option<ObjectId>,
                      i: usize,
                      aabb: &gantry_geometry::Aabb,
                      vol: &gantry_geometry::Aabb| {
        held.is_none()
            && tl.detector.object_motion(ObjectId(i as u32)).is_none()
            && scene.objects[i].openings.is_some_and(|g| {
                scene.body(b).fits_openings(&g, aabb, vol)
                    && vol.min[2] >= g.bottom_z(aabb) - gantry_geometry::BOTTOM_SLACK
            })
    };
    for ((b, held), vol) in &volumes {
        if let Some((i, _)) = near
            .iter()
            .find(|(i, aabb)| vol.overlaps(aabb) && !in_opening(*b, *held, *i, aabb, vol))
        {
            return Err(Blockage::TargetInsideObject {
                body: scene.body(*b).id.clone(),
                holding: held.map(|o| scene.objects[o.index()].id.clone()),
                object: scene.objects[*i].id.clone(),
            });
        }
    }
    Ok(())
}

/// Every moving body's volume at the goal, and every object a moving gripper holds moved along
/// with its gripper: ((body, the object it holds if the volume is that object's), volume).
#[allow(clippy::type_complexity)]
pub(super) fn volumes_at_goal(
    planner: &MovePlanner<'_>,
    tl: &Timeline,
    settled: &State,
    at_goal: &State,
    t_settled: f64,
) -> Vec<((BodyId, Option<ObjectId>), gantry_geometry::Aabb)> {
    let scene = planner.scene;
    let mut volumes: Vec<((BodyId, Option<ObjectId>), gantry_geometry::Aabb)> = planner
        .moving_bodies()
        .map(|b| {
            let mut v = scene.volume(b, at_goal);
            // A tip on a channel reaches below its box (issue 17).
            if let Some(h) = tl.tip_on(b) {
                v.min[2] -= h.tip.extension();
            }
            ((b, None), v.inflated(planner.config.min_distance))
        })
        .collect();
    for c in tl.carries.iter().filter(|c| c.until.is_none()) {
        if !planner.moving_bodies().any(|b| b == c.gripper) {
            continue;
        }
        let Some(held) = tl.detector.object_box_at(c.object, t_settled) else {
            continue;
        };
        let (now, goal) = (
            scene.absolute_origin(c.gripper, settled),
            scene.absolute_origin(c.gripper, at_goal),
        );
        let shift: [f64; 3] = std::array::from_fn(|a| goal[a] - now[a]);
        volumes.push((
            (c.gripper, Some(c.object)),
            held.translated(shift).inflated(planner.config.min_distance),
        ));
    }
    volumes
}
