//! The oracle the lazy waypoint map asks (pathfind's `MapOracle`): straight legs checked by
//! detection (behind the broad phase), detours offered by `detours` and checked lazily when the
//! search expands them, and the admissible lower bound of A*.

use super::*;

impl Oracle<'_, '_> {
    pub(super) fn leg_check(
        &self,
        from: [f64; 3],
        to: [f64; 3],
        t: f64,
    ) -> Result<(f64, Option<CollisionMoment>), InternalError> {
        let leg = self.planner.leg(from, to, t)?;
        // The leg into the goal is checked with the rest that follows it: the arm stays there, and
        // a committed motion of another body may come by later.
        let end = if to == self.planner.goal {
            f64::INFINITY
        } else {
            t + leg.duration()
        };
        if self.certainly_free(from, to, t, end) {
            return Ok((leg.duration(), None));
        }
        let motions = self
            .planner
            .own_motions(&leg.body_motion(), self.tl, false)?;
        let hit = self
            .planner
            .first_collision(self.tl, &motions, Window::new(t, end))?;
        Ok((leg.duration(), hit))
    }

    /// A stationary hold of the drivers from `t` on is also a motion that may collide (something
    /// moving into a waiting arm); checked up to `until`.
    pub(super) fn wait_check(
        &self,
        at: [f64; 3],
        t: f64,
        until: f64,
    ) -> Result<bool, InternalError> {
        let p = self.planner;
        let mut motions: Vec<OwnMotion> = Vec::new();
        for axis in Axis::ALL {
            let a = axis.index();
            let Some(d) = p.drivers[a] else { continue };
            let i = match motions.iter().position(|m| m.body == d.body) {
                Some(i) => i,
                None => {
                    let base = if p.full_history() {
                        self.tl.own(d.body).clone()
                    } else {
                        BodyMotion::stationary(self.tl.own(d.body).position(t))
                    };
                    motions.push(OwnMotion::new(d.body, base));
                    motions.len() - 1
                }
            };
            let hold = gantry_geometry::motion::AxisMotion::constant(at[a] - d.offset);
            motions[i].motion.axes[a] = if p.full_history() {
                self.tl.own(d.body).axes[a].bridged_into(t, &hold, p.carry_settled)?
            } else {
                hold
            };
        }
        Ok(self
            .planner
            .first_collision(self.tl, &motions, Window::new(t, until))?
            .is_none())
    }
}

impl<'a> MapOracle<Pos> for Oracle<'_, 'a> {
    type Blocker = Blocker<'a>;

    fn straight(&self, from: &Waypoint<Pos>, goal: &Pos) -> Straight<Blocker<'a>> {
        let a = self.planner.exact(&from.position);
        let b = self.planner.exact(goal);
        let t = at_time(self.t0, from.time);
        match self.leg_check(a, b, t) {
            Ok((d, None)) => Straight::Free { travel: ns(d) },
            Ok((_, Some(m))) => Straight::Blocked(Blocked {
                collision_at: ns(m.contact),
                blocker: Blocker {
                    scene: self.planner.scene,
                    reason: BlockReason::Collision(m),
                },
            }),
            Err(e) => Straight::Blocked(Blocked {
                collision_at: from.time,
                blocker: Blocker {
                    scene: self.planner.scene,
                    reason: BlockReason::NoMove(e),
                },
            }),
        }
    }

    fn detours(&self, at: &Waypoint<Pos>, blocked: &Blocked<Blocker<'a>>) -> Vec<Detour<Pos>> {
        self.detours_of(at, blocked)
    }

    fn arrival_valid(&self, at: &Waypoint<Pos>) -> bool {
        let key = (at.position, at.time);
        let entry = self.pending.borrow().get(&key).copied();
        match entry {
            None => true,
            Some(Pending {
                checked: Some(ok), ..
            }) => ok,
            Some(p) => {
                let ok = matches!(self.leg_check(p.from, p.to, p.t), Ok((_, None)));
                self.pending.borrow_mut().insert(
                    key,
                    Pending {
                        checked: Some(ok),
                        ..p
                    },
                );
                ok
            }
        }
    }

    fn lower_bound(&self, from: &Pos, goal: &Pos) -> Nanos {
        let a = self.planner.exact(from);
        let b = self.planner.exact(goal);
        // The obstacle-free time-optimal move (independent axes) never overestimates.
        let mut worst: f64 = 0.0;
        for axis in Axis::ALL {
            let i = axis.index();
            if let Some(d) = self.planner.drivers[i] {
                worst = worst.max(gantry_geometry::profile::minimum_duration(
                    (b[i] - a[i]).abs(),
                    d.kinematics,
                ));
            }
        }
        ns(worst).saturating_sub(1)
    }
}
