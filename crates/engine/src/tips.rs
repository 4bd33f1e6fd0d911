//! Tips on channels (issue 17): `take liha/1 tips200_1:A1` and `free liha/1 diti_waste_1`.
//!
//! * Taking: the channel body (`channel = true`: the addressed body, or the first body riding on it
//!   that is one) goes over the spot's centre, down until its end sits the tip's extension (length
//!   minus fitting depth) above the spot's bottom — its cone inside the tip — and stays there for
//!   [`FIT_SECONDS`] while its box grows downwards by the extension (a dynamic dimension,
//!   [`DimensionMotion`], seen by detection like any box change), so the tip's end comes to rest on
//!   the spot's bottom. Then it goes up to the top of its reach. The spot is empty from then on.
//! * Dropping: over the opening, down until the tip's end is at the labware's `dispense` height
//!   (else `start`, else its bottom; back into a rack: on the spot's bottom), the box shrinks back
//!   over [`FIT_SECONDS`], up again. Into a rack's spot, the spot holds that tip again.
//!
//! * A head whose tip grid takes tips (`take mca96/1 mca_tips_1`, the MCA96 of
//!   `scenes/evo150-mca96.toml`) does the same with its A1 cone over the rack's A1 — its grid must
//!   line up with the rack's and the rack be full ([`TipRefusal::HeadNotAligned`],
//!   [`TipRefusal::RackNotFull`]) — as one tip hold for its cones' body, every spot emptied at
//!   once; `free` drops them into labware with one opening (the tip block centred over it) or into
//!   an empty rack lined up ([`TipRefusal::RackNotEmpty`]).
//!
//! The trajectory report lists every tip under its channel (`bodies[].tips`: from, until,
//! extension, fit), so the independent checker lengthens the box the same way.

use gantry_geometry::motion::{AxisMotion, DimensionMotion, Segment};
use gantry_geometry::{Aabb, Axis, BodyId, ObjectId, OpeningGrid, OpeningIndex, Scene, TipSpec};

use crate::error::{InternalError, Rejection, TipRefusal};
use crate::handling::Leg;
use crate::timeline::Timeline;
use crate::{Conduct, Engine, EngineError, MoveSummary};

/// How long a tip takes to go on or come off (s): the channel rests in the opening meanwhile while
/// its box grows or shrinks (estimate).
pub const FIT_SECONDS: f64 = 0.1;

/// A tip's end stops this far (mm) above a bottom it is set on: the channel's position after a
/// move is its target to within rounding, and 1e-14 mm below the bottom would read as pressing into
/// the floor. A tenth of a micrometre is nothing to a tip and far above that rounding.
const TIP_GAP: f64 = 1e-7;

/// One tip on a channel.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct TipHold {
    /// The channel body that carries it.
    pub channel: BodyId,
    /// What tip it is.
    pub tip: TipSpec,
    /// When it starts to go on (the box grows over the next [`FIT_SECONDS`]).
    pub from: f64,
    /// When it starts to come off (`None`: still on).
    pub until: Option<f64>,
}

/// A tip spot emptied (`full = false`) or filled again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SpotChange {
    pub object: ObjectId,
    pub spot: OpeningIndex,
    pub full: bool,
    /// The instant of the tip change that made it (a take's or a drop's), so a live stop that
    /// loses the statement finds it (`live::tip_stops`).
    pub at: f64,
}

/// The box change of `channel` from its tips: the min corner's z offset, 0 without a tip, ramping
/// to −extension over [`FIT_SECONDS`] at each take and back at each drop. `None` when it never had
/// a tip (or, never for holds the engine makes, when they overlap in time).
pub(crate) fn dimension(tips: &[TipHold], channel: BodyId) -> Option<DimensionMotion> {
    let mut holds: Vec<&TipHold> = tips.iter().filter(|h| h.channel == channel).collect();
    if holds.is_empty() {
        return None;
    }
    holds.sort_by(|a, b| a.from.total_cmp(&b.from));
    // Motions are finite segments from t = 0 on; after the last one the value holds.
    let mut segments: Vec<Segment> = Vec::new();
    let mut t = 0.0;
    let ramp = |t: &mut f64, start: f64, from: f64, to: f64, segments: &mut Vec<Segment>| {
        if start > *t {
            segments.push(Segment::constant(*t, start, from));
        }
        let rate = (to - from) / FIT_SECONDS;
        segments.push(Segment::new(
            start,
            start + FIT_SECONDS,
            [from, rate, 0.0, 0.0],
        ));
        *t = start + FIT_SECONDS;
    };
    for h in holds {
        let e = -h.tip.extension();
        ramp(&mut t, h.from, 0.0, e, &mut segments);
        if let Some(u) = h.until {
            ramp(&mut t, u, e, 0.0, &mut segments);
        }
    }
    // A last constant piece: the value holds after the last ramp.
    if let Some(last) = segments.last().map(Segment::end_position) {
        segments.push(Segment::constant(t, t, last));
    }
    let mut d = DimensionMotion::none();
    d.min[Axis::Z.index()] = AxisMotion::new(segments).ok()?;
    Some(d)
}

impl Timeline {
    /// The tip `channel` has on, if it has one.
    pub fn tip_on(&self, channel: BodyId) -> Option<&TipHold> {
        self.tips
            .iter()
            .find(|h| h.channel == channel && h.until.is_none())
    }

    /// Whether spot `at` of `object` (whose grid is `grid`) holds a tip now (at the end of
    /// everything planned); `None` when the object holds no tips.
    pub fn spot_full(
        &self,
        object: ObjectId,
        grid: &OpeningGrid,
        at: OpeningIndex,
    ) -> Option<bool> {
        let last = self
            .spots
            .iter()
            .rev()
            .find(|c| c.object == object && c.spot == at);
        match last {
            Some(c) => Some(c.full),
            None => grid.tip.map(|_| true),
        }
    }

    /// Writes `channel`'s tips into its committed motion (and the detector).
    fn apply_tips(&mut self, channel: BodyId) -> Result<(), gantry_detect::DetectError> {
        let mut own = self.own(channel).clone();
        own.dimension = dimension(&self.tips, channel);
        let priority = self.priority[channel.index()];
        self.commit(channel, own, priority)
    }

    /// How far below each body's box its tip reaches now, by body index.
    pub fn tip_extensions(&self, bodies: usize) -> Vec<f64> {
        let mut v = vec![0.0; bodies];
        for h in self.tips.iter().filter(|h| h.until.is_none()) {
            if let Some(x) = v.get_mut(h.channel.index()) {
                *x = h.tip.extension();
            }
        }
        v
    }

    /// Every spot change, for the catalogue: `(object, spot, full)`.
    pub fn spot_states(&self) -> Vec<(ObjectId, OpeningIndex, bool)> {
        self.spots
            .iter()
            .map(|c| (c.object, c.spot, c.full))
            .collect()
    }
}

/// The channel body of `body`: itself if it is one, else the first body riding on it that is.
pub(crate) fn channel_of(scene: &Scene, body: BodyId) -> Option<BodyId> {
    scene
        .body_ids()
        .find(|d| scene.body(*d).channel && scene.chain(*d).any(|c| c == body))
}

/// The head with a tip grid of `body` (the MCA96's tips): itself if it has one, else the first
/// body riding on it that has, with its grid.
pub(crate) fn tip_grid_of(
    scene: &Scene,
    body: BodyId,
) -> Option<(BodyId, gantry_geometry::TipGrid)> {
    scene.body_ids().find_map(|d| {
        let grid = scene.body(d).tip_grid?;
        scene.chain(d).any(|c| c == body).then_some((d, grid))
    })
}

/// The body of `body`'s chain that takes tips: its channel ([`channel_of`]), else a head whose
/// tip grid takes its tips from racks (`takes_tips`: the MCA96 of `scenes/evo150-mca96.toml`).
pub(crate) fn tip_taker_of(scene: &Scene, body: BodyId) -> Option<BodyId> {
    channel_of(scene, body).or_else(|| {
        tip_grid_of(scene, body)
            .filter(|(_, g)| g.takes_tips)
            .map(|(d, _)| d)
    })
}

/// The body of `body`'s chain that enters openings (a channel or a head with tips): itself, or
/// the first body riding on it that does.
pub(crate) fn opening_body_of(scene: &Scene, body: BodyId) -> Option<BodyId> {
    scene
        .body_ids()
        .find(|d| scene.body(*d).enters_openings() && scene.chain(*d).any(|c| c == body))
}

impl Engine {
    fn tip_refused(&self, stmt: &str, why: TipRefusal) -> EngineError {
        EngineError::refused(stmt.to_owned(), Rejection::Tip(why))
    }

    /// The grid and box of `o` at `t`, or the refusal that it has no openings.
    fn openings_at(
        &self,
        tl: &Timeline,
        stmt: &str,
        o: ObjectId,
        t: f64,
    ) -> Result<(OpeningGrid, Aabb), EngineError> {
        let name = &self.scene.objects[o.index()].id;
        let grid = self.scene.objects[o.index()].openings.ok_or_else(|| {
            self.tip_refused(
                stmt,
                TipRefusal::NoOpenings {
                    object: name.clone(),
                },
            )
        })?;
        let b = tl.detector.object_box_at(o, t).ok_or_else(|| {
            InternalError::UnknownObject {
                object: name.clone(),
            }
            .for_request(stmt)
        })?;
        Ok((grid, b))
    }

    /// The targets of `body`'s origin that put channel `c`'s box bottom (tip excluded) at
    /// `bottom`, with its point `anchor` (x/y relative to its origin, [`anchor`]) over the centre
    /// of opening `at`.
    #[allow(clippy::too_many_arguments)]
    fn over_opening(
        &self,
        tl: &Timeline,
        body: BodyId,
        c: BodyId,
        grid: &OpeningGrid,
        b: &Aabb,
        at: OpeningIndex,
        anchor: [f64; 2],
        bottom: f64,
        t: f64,
    ) -> [f64; 3] {
        let state = tl.state_at(t);
        let (ob, oc) = (
            self.scene.absolute_origin(body, &state),
            self.scene.absolute_origin(c, &state),
        );
        let cb = self.scene.body(c);
        let [cx, cy] = grid.centre(b, at);
        let zc = bottom - cb.shape.min[2] + cb.clearance;
        [
            cx - anchor[0] - (oc[0] - ob[0]),
            cy - anchor[1] - (oc[1] - ob[1]),
            zc - (oc[2] - ob[2]),
        ]
    }

    /// For a head that takes tips (`c` with a `takes_tips` grid) over labware `o` with openings
    /// `grid`: the point of the head that goes over the opening's centre — its A1 tip when its
    /// grid lines up with the labware's (same rows, columns and pitch, from A1 `at`), its tips'
    /// block centre over a labware with one opening (a waste) — or the refusal that it lines up
    /// with neither. `None` for a channel (its origin goes over the opening).
    fn head_anchor(
        &self,
        stmt: &str,
        c: BodyId,
        o: ObjectId,
        grid: &OpeningGrid,
        at: OpeningIndex,
    ) -> Result<Option<[f64; 2]>, EngineError> {
        let Some(tips) = self.scene.body(c).tip_grid.filter(|g| g.takes_tips) else {
            return Ok(None);
        };
        let lines_up = (tips.rows, tips.columns) == (grid.rows, grid.columns)
            && (0..2).all(|a| (tips.pitch[a] - grid.pitch[a]).abs() <= 1e-9)
            && at == OpeningIndex { row: 0, column: 0 };
        if lines_up {
            return Ok(Some(tips.first));
        }
        if grid.len() == 1 && grid.tip.is_none() {
            let [lo, hi] = tips.block();
            return Ok(Some([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0]));
        }
        Err(self.tip_refused(
            stmt,
            TipRefusal::HeadNotAligned {
                head: self.scene.body(c).id.clone(),
                object: self.scene.objects[o.index()].id.clone(),
            },
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn tip_leg(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        body: BodyId,
        targets: [Option<f64>; 3],
        conduct: Conduct,
        t: f64,
        step: &'static str,
    ) -> Result<MoveSummary, EngineError> {
        let t0 = tl.chain_free(&self.scene, body, t);
        self.plan_leg(
            tl,
            Leg {
                statement: stmt,
                body,
                targets,
                conduct,
                t0,
                exempt: None,
                step: Some(step),
            },
        )
    }

    /// Over the opening (at the height it is), down to `z`, then an instant step at the end.
    #[allow(clippy::too_many_arguments)]
    fn enter_opening(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        body: BodyId,
        pose: [f64; 3],
        conduct: Conduct,
        t: f64,
        out: &mut Vec<MoveSummary>,
    ) -> Result<f64, EngineError> {
        let here = self.scene.absolute_origin(body, &tl.state_at(t));
        if (0..2).any(|a| (here[a] - pose[a]).abs() > 1e-9) {
            out.push(self.tip_leg(
                tl,
                stmt,
                body,
                [Some(pose[0]), Some(pose[1]), None],
                conduct,
                t,
                "approach",
            )?);
        }
        if (here[2] - pose[2]).abs() > 1e-9 || !out.is_empty() {
            out.push(self.tip_leg(
                tl,
                stmt,
                body,
                [None, None, Some(pose[2])],
                conduct,
                t,
                "approach",
            )?);
        }
        Ok(tl.chain_free(&self.scene, body, t))
    }

    /// The channel body a tip statement on `body` acts on (`channel_of`), or the statement's
    /// refusal when there is none.
    fn tip_channel(&self, stmt: &str, body: BodyId) -> Result<BodyId, EngineError> {
        tip_taker_of(&self.scene, body).ok_or_else(|| {
            self.tip_refused(
                stmt,
                TipRefusal::NotAChannel {
                    body: self.scene.body(body).id.clone(),
                },
            )
        })
    }

    /// `take body o:at`: the channel picks up the tip in spot `at` of rack `o`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn plan_take_tip(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        body: BodyId,
        o: ObjectId,
        at: OpeningIndex,
        conduct: Conduct,
        t0: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let scene = &self.scene;
        let name = |b: BodyId| scene.body(b).id.clone();
        let object = scene.objects[o.index()].id.clone();
        let c = self.tip_channel(stmt, body)?;
        if tl.tip_on(c).is_some() {
            return Err(self.tip_refused(stmt, TipRefusal::AlreadyTipped { channel: name(c) }));
        }
        let t = tl.chain_free(scene, body, t0);
        let (grid, b) = self.openings_at(tl, stmt, o, t)?;
        let anchor = self.head_anchor(stmt, c, o, &grid, at)?;
        // A head takes the tip of every spot (its grid lines up with the rack's).
        let spots: Vec<OpeningIndex> = match anchor {
            Some(_) => grid.indices().collect(),
            None => vec![at],
        };
        if anchor.is_some() && grid.tip.is_some() {
            let empty = spots
                .iter()
                .filter(|s| tl.spot_full(o, &grid, **s) != Some(true))
                .count() as u64;
            if empty > 0 {
                return Err(self.tip_refused(stmt, TipRefusal::RackNotFull { object, empty }));
            }
        }
        let (Some(tip), Some(true)) = (grid.tip, tl.spot_full(o, &grid, at)) else {
            return Err(self.tip_refused(
                stmt,
                match grid.tip {
                    None => TipRefusal::NoTips { object },
                    Some(_) => TipRefusal::SpotEmpty {
                        object,
                        spot: at.name(),
                    },
                },
            ));
        };
        // The tip's end rests on the spot's bottom: the channel's end one extension above it.
        let bottom = grid.bottom_z(&b) + TIP_GAP + tip.extension();
        let anchor_xy = anchor.unwrap_or([0.0, 0.0]);
        let pose = self.over_opening(tl, body, c, &grid, &b, at, anchor_xy, bottom, t);
        let mut out = Vec::new();
        let t_on = self.enter_opening(tl, stmt, body, pose, conduct, t, &mut out)?;
        tl.tips.push(TipHold {
            channel: c,
            tip,
            from: t_on,
            until: None,
        });
        tl.spots.extend(spots.into_iter().map(|spot| SpotChange {
            object: o,
            spot,
            full: false,
            at: t_on,
        }));
        self.tip_changed(tl, stmt, body, c, t_on, "attach", conduct, &mut out)?;
        Ok(out)
    }

    /// After a tip went on or off channel `c` at `t`: the channel's box follows (`apply_tips`),
    /// the instant is recorded as `what`, and `body` retreats to the top of its z range once the
    /// tip has seated or let go.
    #[allow(clippy::too_many_arguments)]
    fn tip_changed(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        body: BodyId,
        c: BodyId,
        t: f64,
        what: &str,
        conduct: Conduct,
        out: &mut Vec<MoveSummary>,
    ) -> Result<(), EngineError> {
        tl.apply_tips(c)
            .map_err(|e| InternalError::from(e).for_request(stmt))?;
        out.push(self.record_instant(tl, stmt, body, t, what));
        let top = self.scene.body(body).merged_range[2][1];
        out.push(self.tip_leg(
            tl,
            stmt,
            body,
            [None, None, Some(top)],
            conduct,
            t + FIT_SECONDS,
            "retreat",
        )?);
        Ok(())
    }

    /// `free body o[:at]`: the channel drops its tip into opening `at` of `o`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn plan_drop_tip(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        body: BodyId,
        o: ObjectId,
        at: OpeningIndex,
        conduct: Conduct,
        t0: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let scene = &self.scene;
        let name = |b: BodyId| scene.body(b).id.clone();
        let object = scene.objects[o.index()].id.clone();
        let c = self.tip_channel(stmt, body)?;
        let Some(hold) = tl.tip_on(c).cloned() else {
            return Err(self.tip_refused(stmt, TipRefusal::NoTip { channel: name(c) }));
        };
        let t = tl.chain_free(scene, body, t0);
        let (grid, b) = self.openings_at(tl, stmt, o, t)?;
        let anchor = self.head_anchor(stmt, c, o, &grid, at)?;
        // A head fills every spot of a rack (its grid lines up with the rack's).
        let spots: Vec<OpeningIndex> = match anchor {
            Some(_) if grid.tip.is_some() => grid.indices().collect(),
            _ => vec![at],
        };
        if anchor.is_some() && grid.tip.is_some() {
            let full = spots
                .iter()
                .filter(|s| tl.spot_full(o, &grid, **s) == Some(true))
                .count() as u64;
            if full > 0 {
                return Err(self.tip_refused(stmt, TipRefusal::RackNotEmpty { object, full }));
            }
        }
        let spot = tl.spot_full(o, &grid, at);
        if spot == Some(true) {
            return Err(self.tip_refused(
                stmt,
                TipRefusal::SpotTaken {
                    object,
                    spot: at.name(),
                },
            ));
        }
        // Back into a rack: the tip's end on the spot's bottom; elsewhere at the labware's
        // dispense height, else its start height, else its bottom.
        let h = &grid.heights;
        let end = match (spot, h.dispense.or(h.start)) {
            (None, Some(above)) => b.min[2] + above,
            _ => grid.bottom_z(&b) + TIP_GAP,
        };
        let anchor_xy = anchor.unwrap_or([0.0, 0.0]);
        let bottom = end + hold.tip.extension();
        let pose = self.over_opening(tl, body, c, &grid, &b, at, anchor_xy, bottom, t);
        let mut out = Vec::new();
        let t_off = self.enter_opening(tl, stmt, body, pose, conduct, t, &mut out)?;
        if let Some(k) = tl
            .tips
            .iter()
            .rposition(|h| h.channel == c && h.until.is_none())
        {
            tl.tips[k].until = Some(t_off);
        }
        if spot.is_some() {
            tl.spots.extend(spots.into_iter().map(|spot| SpotChange {
                object: o,
                spot,
                full: true,
                at: t_off,
            }));
        }
        self.tip_changed(tl, stmt, body, c, t_off, "eject", conduct, &mut out)?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hold(from: f64, until: Option<f64>) -> TipHold {
        TipHold {
            channel: BodyId(3),
            tip: TipSpec {
                length: 58.5,
                fitting_depth: 11.0,
            },
            from,
            until,
        }
    }

    /// The engine's own refusals of a head's take and free (the resolver's checks, which give
    /// the caret errors, see the deck as a group starts; these hold for every statement planned),
    /// on `scenes/evo150-mca96.toml`: its head takes 8 × 12 tips at 9 mm.
    #[test]
    fn the_engine_refuses_a_head_a_rack_that_is_not_full_or_not_empty_or_not_lined_up() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenes/evo150-mca96.toml"
        );
        let text = std::fs::read_to_string(path).expect("deck file");
        let scene = gantry_geometry::load_scene_str(&text, path).expect("deck");
        let e = Engine::new(scene, crate::Config::default()).expect("engine");
        let head = e.scene.body_id("mca96/1").unwrap();
        let object = |id: &str| e.scene.object_id(id).unwrap();
        let a1 = OpeningIndex { row: 0, column: 0 };
        let b1 = OpeningIndex { row: 1, column: 0 };
        let refusal = |r: Result<Vec<MoveSummary>, EngineError>| match r {
            Err(EngineError::Refused { reason, .. }) => match *reason {
                Rejection::Tip(t) => t,
                other => panic!("{other}"),
            },
            other => panic!("{other:?}"),
        };
        let mut tl = e.lock().0.clone();
        let zero = crate::Conduct::priority(0);
        let take = |tl: &mut Timeline, o: &str, spot| {
            e.plan_take_tip(tl, "take", head, object(o), spot, zero, 0.0)
        };
        let free = |tl: &mut Timeline, o: &str, spot| {
            e.plan_drop_tip(tl, "free", head, object(o), spot, zero, 0.0)
        };
        // From B1: the head's grid one row off the rack's.
        let t = refusal(take(&mut tl, "mca_tips_1", b1));
        assert!(matches!(t, TipRefusal::HeadNotAligned { .. }), "{t}");
        take(&mut tl, "mca_tips_1", a1).expect("a full rack");
        // Into a full rack; into a plate from B1.
        let t = refusal(free(&mut tl, "mca_tips_2", a1));
        assert_eq!(
            t,
            TipRefusal::RackNotEmpty {
                object: "mca_tips_2".into(),
                full: 96
            }
        );
        let t = refusal(free(&mut tl, "plate_5", b1));
        assert!(matches!(t, TipRefusal::HeadNotAligned { .. }), "{t}");
        // A second rack on a tipped head.
        let t = refusal(take(&mut tl, "mca_tips_2", a1));
        assert!(matches!(t, TipRefusal::AlreadyTipped { .. }), "{t}");
        free(&mut tl, "mca_waste_1", a1).expect("into the waste");
        // mca_tips_1 has had all 96 taken.
        let t = refusal(take(&mut tl, "mca_tips_1", a1));
        assert_eq!(
            t,
            TipRefusal::RackNotFull {
                object: "mca_tips_1".into(),
                empty: 96
            }
        );
    }

    #[test]
    fn a_tip_lowers_the_box_bottom_by_its_extension_while_it_is_on() {
        assert_eq!(dimension(&[hold(1.0, None)], BodyId(2)), None);
        let d = dimension(&[hold(1.0, Some(2.0)), hold(3.0, None)], BodyId(3)).unwrap();
        let z = &d.min[Axis::Z.index()];
        // 58.5 − 11.0 = 47.5, ramped over 0.1 s; back over 0.1 s from 2.0; on again from 3.0.
        for (t, want) in [
            (0.0, 0.0),
            (1.0, 0.0),
            (1.05, -23.75),
            (1.1, -47.5),
            (1.9, -47.5),
            (2.05, -23.75),
            (2.1, 0.0),
            (2.5, 0.0),
            (3.1, -47.5),
            (9.0, -47.5),
        ] {
            assert!(
                (z.position(t) - want).abs() < 1e-9,
                "t {t}: {}",
                z.position(t)
            );
        }
        for a in 0..3 {
            assert!(d.max[a].is_constant() && d.max[a].position(5.0) == 0.0);
        }
    }
}
