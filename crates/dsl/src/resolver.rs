//! AST → [`MoveRequest`]s: names looked up in a [`Catalogue`], units converted into the internal
//! unit, relative targets applied to the current position, and every target checked against reach.

use gantry_units::suggest::did_you_mean;
use gantry_units::{Acceleration, Axis, Dimension, InternalUnits, Length, Speed, UnitSpec};
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;

use crate::ast::{Command, Group, Height, Ident, Op, Param, Span, Statement};
use crate::catalogue::{BodyHandle, Catalogue, ObjectHandle, WellGrid};
use crate::error::{ErrorKind, RequestError};

/// The least `speed=` (mm/s) and `accel=` (mm/s²) a statement may ask for: 1 µm/s. Slower, a move
/// across a deck would take longer than its motion can be timed in seconds of `f64` (a fuzzed
/// `speed=1e-308mm/s` planned a move that never left its start).
pub const LEAST_RATE: f64 = 1e-3;

/// How requests are resolved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RequestConfig {
    /// The internal calculation unit: numbers without a unit are in it, and so are all outputs.
    pub units: InternalUnits,
    /// Priority of a request that gives none (§2.4.4: bigger = higher; default 0).
    pub default_priority: i32,
}

/// What a resolved statement asks for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Action {
    /// Move a body's absolute origin to the given targets (`None` = leave that axis).
    Move {
        /// The body addressed.
        body: BodyHandle,
        /// Absolute targets per axis x, y, z in the internal unit.
        targets: [Option<f64>; 3],
    },
    /// Attach an object to a gripper.
    Take {
        /// The gripper.
        body: BodyHandle,
        /// The object.
        object: ObjectHandle,
    },
    /// Release what the gripper holds (or the named object).
    Free {
        /// The gripper.
        body: BodyHandle,
        /// The object, if named.
        object: Option<ObjectHandle>,
    },
    /// A channel picks up the tip in one spot of a tip rack (`take liha/1 tips200_1:A1`).
    TakeTip {
        /// The channel (or the body whose channel takes it).
        body: BodyHandle,
        /// The tip rack.
        object: ObjectHandle,
        /// The spot: row (0 = `A`) and column (0 = `1`).
        spot: [u32; 2],
    },
    /// A channel drops its tip into labware with openings (`free liha/1 diti_waste_1`), or back
    /// into an empty spot of a tip rack (`free liha/1 tips200_1:A1`).
    DropTip {
        /// The channel.
        body: BodyHandle,
        /// Where the tip goes.
        object: ObjectHandle,
        /// The opening: row and column (0-based).
        spot: [u32; 2],
    },
    /// Action-oriented transfer (§3.1.16): bring `object` to `destination`; the engine picks the device.
    Transfer {
        /// What to carry.
        object: ObjectHandle,
        /// Where to put it.
        destination: ObjectHandle,
    },
}

/// One resolved statement of a request group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoveRequest {
    /// What to do.
    pub action: Action,
    /// Speed limit (internal length unit per second), if given.
    pub speed: Option<f64>,
    /// Acceleration limit (internal length unit per second²), if given.
    pub accel: Option<f64>,
    /// Move priority (§2.4.4).
    pub priority: i32,
    /// Byte span of the statement in the request text.
    pub span: Span,
}

/// How many resolved statements [`MoveRequests`] keeps inline, without an allocation: one, the
/// common request.
pub const INLINE_REQUESTS: usize = 1;

/// The resolved statements of a group, in text order: a vector that holds up to
/// [`INLINE_REQUESTS`] of them inline (a group of more spills to the heap, one allocation as a `Vec`
/// would). It dereferences to `[MoveRequest]` and iterates by value with `into_iter()`;
/// `into_vec()` gives a `Vec`.
pub type MoveRequests = SmallVec<[MoveRequest; INLINE_REQUESTS]>;

/// Resolves every statement of a group; `text` is the request text the spans refer to.
pub fn resolve(
    group: &Group<'_>,
    text: &str,
    catalogue: &impl Catalogue,
    config: &RequestConfig,
) -> Result<MoveRequests, RequestError> {
    let resolver = Resolver {
        text,
        catalogue,
        config,
    };
    let mut out = MoveRequests::with_capacity(group.statements.len());
    for s in &group.statements {
        resolver.statement(s, &mut out)?;
    }
    Ok(out)
}

/// How close (internal unit, 1 µm in mm) a device must be to a well's centre on x or y to count as
/// over it: `move liha/1 to plate_1:A1 z=…` then sets z alone.
pub const AT_CENTRE: f64 = 1e-3;

/// Row and column (0-based) of a well name (`A1`, `h12`; no leading zeros), if it is one.
fn well_index(name: &str) -> Option<(u32, u32)> {
    let mut chars = name.chars();
    let letter = chars.next()?.to_ascii_uppercase();
    let digits = chars.as_str();
    if !letter.is_ascii_uppercase()
        || digits.is_empty()
        || digits.len() > 9
        || digits.starts_with('0')
        || !digits.bytes().all(|b| b.is_ascii_digit())
    {
        return None;
    }
    let column: u32 = digits.parse().ok()?;
    Some((u32::from(letter as u8 - b'A'), column - 1))
}

/// The letter of row `r` (0 = `A`).
fn row_letter(r: u32) -> char {
    char::from(b'A' + (r.min(25) as u8))
}

/// `name` with its trailing index replaced by `index` (`liha/1`, 3 → `liha/3`).
fn with_index(name: &str, index: u32) -> Option<String> {
    let head = name.trim_end_matches(|c: char| c.is_ascii_digit());
    (head.len() < name.len() && head.ends_with(['/', '_'])).then(|| format!("{head}{index}"))
}

/// The axis a parameter name denotes (`x`, `y`, `z`, either case), as `str::parse::<Axis>` reads it.
#[inline]
fn axis_of(name: &str) -> Option<Axis> {
    match name.as_bytes() {
        [b'x' | b'X'] => Some(Axis::X),
        [b'y' | b'Y'] => Some(Axis::Y),
        [b'z' | b'Z'] => Some(Axis::Z),
        _ => None,
    }
}

struct Resolver<'a, C> {
    text: &'a str,
    catalogue: &'a C,
    config: &'a RequestConfig,
}

/// `name_index` and `name/index` name the same thing (`dev_3` = `dev/3`).
fn alias(name: &str) -> Option<String> {
    let (sep, other) = if let Some(i) = name.rfind('/') {
        (i, '_')
    } else {
        (name.rfind('_')?, '/')
    };
    let (head, idx) = (&name[..sep], &name[sep + 1..]);
    (!head.is_empty() && !idx.is_empty() && idx.bytes().all(|b| b.is_ascii_digit()))
        .then(|| format!("{head}{other}{idx}"))
}

impl<'t, C: Catalogue> Resolver<'t, C> {
    /// The well after `:` of a statement as an identifier.
    fn well_of(&self, s: &Statement<'_>) -> Option<Ident<'t>> {
        s.well.map(|span| Ident {
            name: &self.text[span],
            span,
        })
    }

    /// The last index of a statement's range of bodies and the span of `-index`.
    fn through_of(&self, s: &Statement<'_>) -> Option<(u32, Span)> {
        let span = s.through?;
        let index = self.text[span].get(1..)?.parse().ok()?;
        Some((index, span))
    }

    /// The error `kind()` at `span`. Errors are built out of line, so that the resolving code
    /// stays small.
    #[cold]
    #[inline(never)]
    fn fail(&self, span: Span, kind: impl FnOnce() -> ErrorKind) -> RequestError {
        RequestError::new(kind(), span, self.text)
    }

    fn body(&self, id: &Ident) -> Result<BodyHandle, RequestError> {
        if let Some(b) = self.catalogue.body(id.name) {
            return Ok(b);
        }
        if let Some(b) = alias(id.name).and_then(|a| self.catalogue.body(&a)) {
            return Ok(b);
        }
        let names = self.catalogue.body_names();
        let suggestion = did_you_mean(id.name, names.iter().map(String::as_str)).map(str::to_owned);
        Err(self.fail(id.span, || ErrorKind::UnknownBody {
            name: id.name.to_owned(),
            suggestion,
        }))
    }

    fn object(&self, id: &Ident) -> Result<ObjectHandle, RequestError> {
        if let Some(o) = self.catalogue.object(id.name) {
            return Ok(o);
        }
        if let Some(o) = alias(id.name).and_then(|a| self.catalogue.object(&a)) {
            return Ok(o);
        }
        let names = self.catalogue.object_names();
        let suggestion = did_you_mean(id.name, names.iter().map(String::as_str)).map(str::to_owned);
        Err(self.fail(id.span, || ErrorKind::UnknownObject {
            name: id.name.to_owned(),
            suggestion,
        }))
    }

    fn statement(&self, s: &Statement<'_>, out: &mut MoveRequests) -> Result<(), RequestError> {
        let mut speed = None;
        let mut accel = None;
        let mut priority = None;
        // Axis parameters in text order, with the axis they name (`None`: an unknown name); more than
        // three means a duplicate or unknown name, both errors.
        let mut axis_params: [Option<(Option<Axis>, &Param)>; 4] = [None; 4];
        let mut n_axis = 0;
        for p in &s.params {
            let dup = || {
                self.fail(p.name_span, || ErrorKind::Duplicate {
                    name: p.name.to_owned(),
                })
            };
            match p.name {
                "speed" | "accel" | "priority" if p.op != Op::Set => {
                    return Err(self.fail(p.span, || ErrorKind::RelativeKeyword {
                        name: p.name.to_owned(),
                    }))
                }
                "speed" => {
                    if speed.is_some() {
                        return Err(dup());
                    }
                    let v = self.quantity(p, Dimension::Speed)?;
                    speed = Some(self.positive(p, v)?);
                }
                "accel" => {
                    if accel.is_some() {
                        return Err(dup());
                    }
                    let v = self.quantity(p, Dimension::Acceleration)?;
                    accel = Some(self.positive(p, v)?);
                }
                "priority" => {
                    if priority.is_some() {
                        return Err(dup());
                    }
                    let fits = p.value.fract() == 0.0 && p.value.abs() <= i32::MAX as f64;
                    if !fits || p.unit.is_some() {
                        return Err(self.fail(p.value_span.to(p.span), || {
                            ErrorKind::BadPriority {
                                text: self.text[p.value_span.to(p.span)].to_owned(),
                            }
                        }));
                    }
                    priority = Some(p.value as i32);
                }
                name => {
                    let axis = axis_of(name);
                    if let Some(a) = axis {
                        // An unknown name counts as x here (as it always has): in `r=1 x=2` the
                        // `x` is reported as given twice.
                        if axis_params
                            .iter()
                            .flatten()
                            .any(|(b, _)| b.unwrap_or(Axis::X) == a)
                        {
                            return Err(dup());
                        }
                    }
                    // Unknown names are reported against the body below, once it is known; the
                    // first unknown name ends the collection (it is the error to report).
                    if n_axis < axis_params.len() {
                        axis_params[n_axis] = Some((axis, p));
                        n_axis += 1;
                    }
                }
            }
        }
        let priority = priority.unwrap_or(self.config.default_priority);
        let action = match s.command {
            Command::Move if s.transfer => {
                let object = self.object(&s.target)?;
                let second = s.second.as_ref().ok_or_else(|| {
                    self.fail(Span::at(s.span.end()), || ErrorKind::Expected {
                        expected: "a destination object after `,`",
                        found: "end of input".into(),
                    })
                })?;
                let destination = self.object(second)?;
                if let Some((_, p)) = axis_params[0] {
                    return Err(self.fail(p.span, || ErrorKind::Expected {
                        expected: "`;` or end of input after a transfer",
                        found: format!("`{}`", &self.text[p.span]),
                    }));
                }
                Action::Transfer {
                    object,
                    destination,
                }
            }
            Command::Move if s.second.is_some() || s.through.is_some() => {
                return self.addressed(s, &axis_params[..n_axis], speed, accel, priority, out);
            }
            Command::Move => {
                let body = self.body(&s.target)?;
                if n_axis == 0 {
                    return Err(self.fail(s.span, || ErrorKind::NoParameters {
                        body: s.target.name.to_owned(),
                    }));
                }
                Action::Move {
                    body,
                    targets: self.targets(body, s.target.name, &axis_params[..n_axis])?,
                }
            }
            Command::Take | Command::Free
                if s.well.is_some() || self.catalogue.takes_tips(self.body(&s.target)?) =>
            {
                if let Some((_, p)) = axis_params[0] {
                    return Err(self.fail(p.span, || ErrorKind::Expected {
                        expected: "only speed=, accel= or priority= after take/free",
                        found: format!("`{}`", &self.text[p.span]),
                    }));
                }
                self.tip_action(s)?
            }
            Command::Take | Command::Free => {
                let body = self.body(&s.target)?;
                // `take mca96/1 tips_rack` by a body that takes no tips (a head with fixed tips):
                // say that, not that it is no gripper.
                let rack = s
                    .second
                    .as_ref()
                    .and_then(|o| self.catalogue.object(o.name))
                    .is_some_and(|o| self.catalogue.tip_spot(o, 0, 0).is_some());
                if rack && !self.catalogue.is_gripper(body) {
                    return Err(self.fail(s.target.span, || ErrorKind::NotAChannel {
                        body: s.target.name.to_owned(),
                    }));
                }
                if !self.catalogue.is_gripper(body) {
                    return Err(self.fail(s.target.span, || ErrorKind::NotAGripper {
                        body: s.target.name.to_owned(),
                    }));
                }
                if let Some((_, p)) = axis_params[0] {
                    return Err(self.fail(p.span, || ErrorKind::Expected {
                        expected: "only speed=, accel= or priority= after take/free",
                        found: format!("`{}`", &self.text[p.span]),
                    }));
                }
                let object = s.second.as_ref().map(|o| self.object(o)).transpose()?;
                if s.command == Command::Take {
                    let (Some(object), Some(id)) = (object, s.second.as_ref()) else {
                        return Err(self.fail(Span::at(s.span.end()), || ErrorKind::Expected {
                            expected: "the object to take",
                            found: "end of input".into(),
                        }));
                    };
                    if !self.catalogue.is_movable(object) {
                        return Err(self.fail(id.span, || ErrorKind::NotMovable {
                            object: id.name.to_owned(),
                        }));
                    }
                    Action::Take { body, object }
                } else {
                    Action::Free { body, object }
                }
            }
        };
        out.push(MoveRequest {
            action,
            speed,
            accel,
            priority,
            span: s.span,
        });
        Ok(())
    }

    /// The labware and the well of a statement's place (`tips200_1:A1`, `diti_waste_1`); `whole`
    /// (a head's whole rack: `mca_tips_1`) takes A1 where no well is named.
    fn place(
        &self,
        s: &Statement<'_>,
        whole: bool,
    ) -> Result<(ObjectHandle, WellGrid, [u32; 2]), RequestError> {
        let Some(id) = s.second.as_ref() else {
            return Err(self.fail(Span::at(s.span.end()), || ErrorKind::Expected {
                expected: "labware with openings, e.g. `diti_waste_1` or `tips200_1:A1`",
                found: "end of input".into(),
            }));
        };
        let object = self.object(id)?;
        let Some(grid) = self.catalogue.wells(object) else {
            return Err(self.fail(id.span, || ErrorKind::NoWells {
                object: id.name.to_owned(),
            }));
        };
        let spot = match &self.well_of(s) {
            Some(w) => well_index(w.name)
                .filter(|(r, c)| *r < grid.rows && *c < grid.columns)
                .ok_or_else(|| {
                    self.fail(w.span, || ErrorKind::UnknownWell {
                        object: id.name.to_owned(),
                        well: w.name.to_owned(),
                        last: format!("{}{}", row_letter(grid.rows - 1), grid.columns),
                    })
                })?,
            None if whole || (grid.rows == 1 && grid.columns == 1) => (0, 0),
            None => {
                return Err(self.fail(id.span, || ErrorKind::WellNeeded {
                    object: id.name.to_owned(),
                    count: u64::from(grid.rows) * u64::from(grid.columns),
                }))
            }
        };
        Ok((object, grid, [spot.0, spot.1]))
    }

    /// `take liha/1 tips200_1:A1` and `free liha/1 diti_waste_1`: tips on and off a channel.
    #[cold]
    #[inline(never)]
    fn tip_action(&self, s: &Statement<'_>) -> Result<Action, RequestError> {
        let body = self.body(&s.target)?;
        let name = s.target.name;
        if !self.catalogue.takes_tips(body) {
            return Err(self.fail(s.target.span, || ErrorKind::NotAChannel {
                body: name.to_owned(),
            }));
        }
        let head = self.catalogue.head_tips(body);
        let (object, grid, spot) = self.place(s, head.is_some())?;
        let place_span = match (&s.second, s.well) {
            (Some(o), Some(w)) => o.span.to(w),
            (Some(o), None) => o.span,
            _ => s.span,
        };
        let object_name = s.second.as_ref().map_or("", |o| o.name);
        let well = || format!("{}{}", row_letter(spot[0]), spot[1] + 1);
        let known = self.catalogue.tip_state_known();
        let state = self.catalogue.tip_spot(object, spot[0], spot[1]);
        let tipped = self.catalogue.has_tip(body);
        if let Some(head) = head {
            return self.head_tip_action(s, body, (object, &grid, spot), head, place_span);
        }
        if s.command == Command::Take {
            if tipped && known {
                return Err(self.fail(s.target.span, || ErrorKind::AlreadyTipped {
                    body: name.to_owned(),
                }));
            }
            match state {
                Some(_) if !known => {}
                Some(true) => {}
                Some(false) => {
                    return Err(self.fail(place_span, || ErrorKind::SpotEmpty {
                        object: object_name.to_owned(),
                        well: well(),
                    }))
                }
                None => {
                    return Err(self.fail(place_span, || ErrorKind::NoTips {
                        object: object_name.to_owned(),
                    }))
                }
            }
            Ok(Action::TakeTip { body, object, spot })
        } else {
            if !tipped && known {
                return Err(self.fail(s.target.span, || ErrorKind::NoTip {
                    body: name.to_owned(),
                }));
            }
            if state == Some(true) && known {
                return Err(self.fail(place_span, || ErrorKind::SpotTaken {
                    object: object_name.to_owned(),
                    well: well(),
                }));
            }
            Ok(Action::DropTip { body, object, spot })
        }
    }

    /// `take mca96/1 mca_tips_1` and `free mca96/1 <waste or empty rack>`: a head's whole rack
    /// of tips on and off (`head`: its `[rows, columns]` and pitch). Its grid must line up with a
    /// rack's (same rows, columns and pitch, A1 over A1), and the rack be full for a take and empty
    /// for a drop; a drop elsewhere goes into labware with one opening (a waste) or one whose grid
    /// lines up.
    #[cold]
    #[inline(never)]
    fn head_tip_action(
        &self,
        s: &Statement<'_>,
        body: BodyHandle,
        (object, grid, spot): (ObjectHandle, &WellGrid, [u32; 2]),
        (size, pitch): ([u32; 2], [f64; 2]),
        place_span: Span,
    ) -> Result<Action, RequestError> {
        let name = s.target.name;
        let object_name = s.second.as_ref().map_or("", |o| o.name);
        let known = self.catalogue.tip_state_known();
        let tipped = self.catalogue.has_tip(body);
        let rack = self.catalogue.tip_spot(object, 0, 0).is_some();
        let lines_up = size == [grid.rows, grid.columns]
            && (0..2).all(|a| (pitch[a] - grid.pitch[a]).abs() <= 1e-9)
            && spot == [0, 0];
        let take = s.command == Command::Take;
        if take && tipped && known {
            return Err(self.fail(s.target.span, || ErrorKind::AlreadyTipped {
                body: name.to_owned(),
            }));
        }
        if !take && !tipped && known {
            return Err(self.fail(s.target.span, || ErrorKind::NoTip {
                body: name.to_owned(),
            }));
        }
        if take && !rack {
            return Err(self.fail(place_span, || ErrorKind::NoTips {
                object: object_name.to_owned(),
            }));
        }
        let one_opening = grid.rows == 1 && grid.columns == 1;
        if !lines_up && (rack || !one_opening) {
            return Err(self.fail(place_span, || ErrorKind::HeadNotAligned {
                body: name.to_owned(),
                object: object_name.to_owned(),
                grids: format!(
                    "{} × {} tips at {} mm, {} × {} openings at {} mm{}",
                    size[0],
                    size[1],
                    pitch[0],
                    grid.rows,
                    grid.columns,
                    grid.pitch[0],
                    if spot == [0, 0] {
                        String::new()
                    } else {
                        format!(", from {}{}", row_letter(spot[0]), spot[1] + 1)
                    }
                ),
            }));
        }
        if rack && known {
            let full = (0..grid.rows)
                .flat_map(|r| (0..grid.columns).map(move |c| (r, c)))
                .filter(|&(r, c)| self.catalogue.tip_spot(object, r, c) == Some(true))
                .count() as u64;
            let all = u64::from(grid.rows) * u64::from(grid.columns);
            if take && full < all {
                return Err(self.fail(place_span, || ErrorKind::RackNotFull {
                    object: object_name.to_owned(),
                    empty: all - full,
                }));
            }
            if !take && full > 0 {
                return Err(self.fail(place_span, || ErrorKind::RackNotEmpty {
                    object: object_name.to_owned(),
                    full,
                }));
            }
        }
        Ok(if take {
            Action::TakeTip { body, object, spot }
        } else {
            Action::DropTip { body, object, spot }
        })
    }

    /// `move liha/1 to plate_1:A1 z=…` and `move liha/1-8 to plate_1:A1`: one move per channel,
    /// over the wells of a column from the one named on, at the labware's row pitch — or, on a
    /// labware with one row (a trough), evenly along the well.
    #[cold]
    #[inline(never)]
    fn addressed(
        &self,
        s: &Statement<'_>,
        params: &[Option<(Option<Axis>, &Param)>],
        speed: Option<f64>,
        accel: Option<f64>,
        priority: i32,
        out: &mut MoveRequests,
    ) -> Result<(), RequestError> {
        let first = self.body(&s.target)?;
        let Some(object_id) = s.second.as_ref() else {
            let span = s.through.map_or(s.target.span, |r| s.target.span.to(r));
            return Err(self.fail(span, || ErrorKind::RangeWithoutWell {
                range: self.text[span].to_owned(),
            }));
        };
        let object = self.object(object_id)?;
        let Some(grid) = self.catalogue.wells(object) else {
            return Err(self.fail(object_id.span, || ErrorKind::NoWells {
                object: object_id.name.to_owned(),
            }));
        };
        let last_well = || format!("{}{}", row_letter(grid.rows - 1), grid.columns);
        let (row, column) = match &self.well_of(s) {
            Some(w) => well_index(w.name)
                .filter(|(r, c)| *r < grid.rows && *c < grid.columns)
                .ok_or_else(|| {
                    self.fail(w.span, || ErrorKind::UnknownWell {
                        object: object_id.name.to_owned(),
                        well: w.name.to_owned(),
                        last: last_well(),
                    })
                })?,
            None if grid.rows == 1 && grid.columns == 1 => (0, 0),
            None => {
                return Err(self.fail(object_id.span, || ErrorKind::WellNeeded {
                    object: object_id.name.to_owned(),
                    count: u64::from(grid.rows) * u64::from(grid.columns),
                }))
            }
        };
        let address_span = s.well.map_or(object_id.span, |w| object_id.span.to(w));
        // The channels of a range, rear-most first.
        let mut bodies: SmallVec<[(BodyHandle, String); 8]> = SmallVec::new();
        bodies.push((first, s.target.name.to_owned()));
        if let Some((last, span)) = self.through_of(s) {
            let range = s.target.span.to(span);
            let bad = || {
                self.fail(range, || ErrorKind::BadRange {
                    range: self.text[range].to_owned(),
                })
            };
            let from = s
                .target
                .name
                .rsplit(['/', '_'])
                .next()
                .and_then(|i| i.parse::<u32>().ok())
                .filter(|from| *from <= last && with_index(s.target.name, *from).is_some())
                .ok_or_else(bad)?;
            for index in from + 1..=last {
                let name = with_index(s.target.name, index).ok_or_else(bad)?;
                let id = Ident { name: &name, span };
                bodies.push((self.body(&id)?, name));
            }
        }
        let count = bodies.len() as u32;
        // One row (a trough, a reservoir's column): the channels spread evenly along the well's
        // y size, each in a slot of `length / count`, no further apart than they can stand.
        let along = (count > 1 && grid.rows == 1).then(|| grid.footprint[1] / f64::from(count));
        if let Some(slot) = along {
            for pair in bodies.windows(2) {
                let min = self.catalogue.min_spacing(pair[0].0, pair[1].0);
                if slot < min - 1e-9 * (1.0 + min.abs()) {
                    return Err(self.fail(address_span, || ErrorKind::SpreadTooShort {
                        object: object_id.name.to_owned(),
                        count,
                        length: grid.footprint[1],
                        min,
                    }));
                }
            }
        }
        let spacing = along.map(|slot| {
            bodies
                .windows(2)
                .map(|p| self.catalogue.max_spacing(p[0].0, p[1].0))
                .fold(slot, f64::min)
        });
        if spacing.is_none() && row + count > grid.rows {
            let span = s.through.unwrap_or(address_span);
            return Err(self.fail(span, || ErrorKind::SpreadOffGrid {
                object: object_id.name.to_owned(),
                first: row_letter(row),
                count,
                last: row_letter(grid.rows - 1),
            }));
        }
        for pair in bodies.windows(2).filter(|_| spacing.is_none()) {
            let max = self.catalogue.max_spacing(pair[0].0, pair[1].0);
            if grid.pitch[1] > max + 1e-9 * (1.0 + max.abs()) {
                return Err(self.fail(address_span, || ErrorKind::SpreadTooWide {
                    rear: pair[0].1.clone(),
                    front: pair[1].1.clone(),
                    pitch: grid.pitch[1],
                    max,
                }));
            }
            let min = self.catalogue.min_spacing(pair[0].0, pair[1].0);
            if grid.pitch[1] < min - 1e-9 * (1.0 + min.abs()) {
                return Err(self.fail(address_span, || ErrorKind::SpreadSpacing {
                    rear: pair[0].1.clone(),
                    front: pair[1].1.clone(),
                    pitch: grid.pitch[1],
                    min,
                }));
            }
        }
        for (k, (body, name)) in bodies.iter().enumerate() {
            let [cx, cy] = match spacing {
                // Centred on the well: channel k at (count − 1)/2 − k slots behind its centre.
                Some(s) => {
                    let [cx, cy] = grid.centre(0, column);
                    [cx, cy + (f64::from(count - 1) / 2.0 - k as f64) * s]
                }
                None => grid.centre(row + k as u32, column),
            };
            // A head's A1 tip over the well: its origin that far off the well's centre.
            let [ox, oy] = self.catalogue.well_offset(*body);
            let (x, y) = (cx - ox, cy - oy);
            let mut targets = [None; 3];
            // A channel already over the centre (within `AT_CENTRE`) keeps x and y: a move in the
            // well is then on z alone, and pushes nothing sideways.
            let here = self.catalogue.position(*body);
            let away = |a: Axis, v: f64| (here[a.index()] - v).abs() > AT_CENTRE;
            // The channels of a range share their arm: x goes with the first one only.
            if k == 0 && away(Axis::X, x) {
                targets[0] = Some(self.within_reach(*body, name, Axis::X, x, address_span)?);
            }
            if away(Axis::Y, y) {
                targets[1] = Some(self.within_reach(*body, name, Axis::Y, y, address_span)?);
            }
            let movable = self.catalogue.movable_axes(*body);
            for &(named, p) in params.iter().flatten() {
                match named {
                    Some(Axis::Z) if movable[Axis::Z.index()] => {}
                    Some(a) if movable[a.index()] => {
                        return Err(self.fail(p.span, || ErrorKind::AxisFromWell {
                            axis: p.name.to_owned(),
                        }))
                    }
                    _ => {
                        // Not an axis the body moves: the usual error.
                        self.targets(*body, name, &[Some((named, p))])?;
                        continue;
                    }
                }
                let z = self.well_height(*body, name, p, object_id.name, &grid)?;
                targets[2] = Some(self.within_reach(*body, name, Axis::Z, z, p.span)?);
            }
            out.push(MoveRequest {
                action: Action::Move {
                    body: *body,
                    targets,
                },
                speed,
                accel,
                priority,
                span: s.span,
            });
        }
        Ok(())
    }

    /// The absolute z of `body`'s origin that parameter `p` (`z=bottom+2mm`, `z=80mm`, `z-=1cm`)
    /// asks for at a well of `grid`: a named height places the body's lowest point; no target
    /// puts that point below the wells' bottom.
    fn well_height(
        &self,
        body: BodyHandle,
        name: &str,
        p: &Param,
        object: &str,
        grid: &WellGrid,
    ) -> Result<f64, RequestError> {
        let offset = self.quantity(p, Dimension::Length)?;
        let depth = self.catalogue.depth_below_origin(body);
        let lowest = match p.base {
            Some(height) => {
                let start = p.value_span.start();
                let span = Span::new(start, start + height.name().len());
                if p.op != Op::Set {
                    return Err(self.fail(p.span, || ErrorKind::HeightNotZ {
                        height: height.name(),
                    }));
                }
                let base = match height {
                    Height::Top => Some(grid.top),
                    Height::Bottom => Some(grid.bottom),
                    Height::Start => grid.start,
                    Height::Dispense => grid.dispense,
                    Height::Travel => grid.travel,
                };
                let Some(base) = base else {
                    return Err(self.fail(span, || ErrorKind::NoSuchHeight {
                        object: object.to_owned(),
                        height: height.name(),
                    }));
                };
                base + offset
            }
            None => {
                let current = self.catalogue.position(body)[Axis::Z.index()];
                let origin = match p.op {
                    Op::Set => offset,
                    Op::Add => current + offset,
                    Op::Sub => current - offset,
                };
                origin - depth
            }
        };
        let tol = 1e-9 * (1.0 + grid.bottom.abs());
        if !lowest.is_finite() || lowest < grid.bottom - tol {
            return Err(self.fail(p.span, || ErrorKind::BelowBottom {
                body: name.to_owned(),
                object: object.to_owned(),
                value: lowest,
                bottom: grid.bottom,
            }));
        }
        Ok(lowest.max(grid.bottom) + depth)
    }

    /// `value` on `axis` if `body` reaches it (a few ulps of slack), else the reach error at `span`.
    fn within_reach(
        &self,
        body: BodyHandle,
        name: &str,
        axis: Axis,
        value: f64,
        span: Span,
    ) -> Result<f64, RequestError> {
        let [min, max] = self.catalogue.reach(body, axis);
        let tol = 1e-9 * (1.0 + min.abs().max(max.abs()));
        if !value.is_finite() || value < min - tol || value > max + tol {
            return Err(self.fail(span, || ErrorKind::OutOfReach {
                body: name.to_owned(),
                axis: axis.name().to_owned(),
                value,
                min,
                max,
            }));
        }
        Ok(value.clamp(min, max))
    }

    fn targets(
        &self,
        body: BodyHandle,
        name: &str,
        params: &[Option<(Option<Axis>, &Param)>],
    ) -> Result<[Option<f64>; 3], RequestError> {
        let movable = self.catalogue.movable_axes(body);
        let position = self.catalogue.position(body);
        let mut targets = [None; 3];
        for &(named, p) in params.iter().flatten() {
            if let Some(height) = p.base {
                let start = p.value_span.start();
                let span = Span::new(start, start + height.name().len());
                return Err(
                    self.fail(p.name_span.to(span), || ErrorKind::HeightWithoutWell {
                        name: p.name.to_owned(),
                        height: height.name(),
                    }),
                );
            }
            let axis = named.unwrap_or(Axis::X);
            if named.is_none() || !movable[axis.index()] {
                let list: Vec<&str> = Axis::ALL
                    .into_iter()
                    .filter(|a| movable[a.index()])
                    .map(Axis::name)
                    .collect();
                return Err(self.fail(p.name_span, || ErrorKind::UnknownAxis {
                    axis: p.name.to_owned(),
                    body: name.to_owned(),
                    movable: if list.is_empty() {
                        "no axis".into()
                    } else {
                        list.join(", ")
                    },
                }));
            }
            let v = self.quantity(p, Dimension::Length)?;
            let current = position[axis.index()];
            let target = match p.op {
                Op::Set => v,
                Op::Add => current + v,
                Op::Sub => current - v,
            };
            let [min, max] = self.catalogue.reach(body, axis);
            // A tolerance of a few ulps keeps round-trips like `x=1cm` on a reach end of 10 mm valid.
            let tol = 1e-9 * (1.0 + min.abs().max(max.abs()));
            if !target.is_finite() || target < min - tol || target > max + tol {
                return Err(self.fail(p.span, || ErrorKind::OutOfReach {
                    body: name.to_owned(),
                    axis: axis.name().to_owned(),
                    value: target,
                    min,
                    max,
                }));
            }
            targets[axis.index()] = Some(target.clamp(min, max));
        }
        Ok(targets)
    }

    /// The parameter's value in internal units, checking its unit's dimension.
    #[inline]
    fn quantity(&self, p: &Param, expected: Dimension) -> Result<f64, RequestError> {
        let units = self.config.units;
        let Some((unit, span)) = &p.unit else {
            return Ok(p.value);
        };
        let v = match (expected, unit) {
            (Dimension::Length, UnitSpec::Length(u)) => units.length(Length::new(p.value, *u)),
            (Dimension::Speed, UnitSpec::Speed(u)) => units.speed(Speed::new(p.value, *u)),
            (Dimension::Acceleration, UnitSpec::Acceleration(u)) => {
                units.acceleration(Acceleration::new(p.value, *u))
            }
            _ => {
                return Err(
                    self.fail(p.value_span.to(*span), || ErrorKind::WrongDimension {
                        param: p.name.to_owned(),
                        expected,
                        found: unit.dimension(),
                        unit: self.text[*span].to_owned(),
                    }),
                )
            }
        };
        if v.is_finite() {
            Ok(v)
        } else {
            Err(
                self.fail(p.value_span.to(*span), || ErrorKind::NumberOutOfRange {
                    text: self.text[p.value_span.to(*span)].to_owned(),
                }),
            )
        }
    }

    /// `v` if it is at least [`LEAST_RATE`] (NaN is not).
    fn positive(&self, p: &Param, v: f64) -> Result<f64, RequestError> {
        if v >= LEAST_RATE {
            Ok(v)
        } else {
            Err(self.fail(p.span, || ErrorKind::TooSmall {
                name: p.name.to_owned(),
                least: LEAST_RATE,
            }))
        }
    }
}
