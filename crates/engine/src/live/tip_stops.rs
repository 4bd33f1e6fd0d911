//! Tips a stopped statement had planned (issue 17): a pause, abort or fault that cuts a `take
//! liha/1 tips200_1:A1` before its tip goes on, or a `free` before its tip comes off, takes that
//! change back — the tip, and the spot it emptied or filled — as grips and releases are taken back
//! (`react::take_back_carries`), so the engine never believes a tip is on (or off) that the
//! channel never took (or dropped). A tip whose instant the cut did not precede stays: it went on
//! (or came off) before the channel stopped. A head that takes a whole rack (the MCA96) is taken
//! back the same way, with every spot of its rack.

use gantry_geometry::{BodyId, OpeningIndex};

use super::{LiveState, Phase, Shared, SAME_TIME};
use crate::{Action, EngineError};

impl Shared {
    /// Takes back the tip changes of statements that lost their motion (`stopped`: per body, from
    /// when its committed motion is gone) at instants after their cut; builds the timeline again
    /// when any was.
    pub(crate) fn take_back_tips(
        &self,
        st: &mut LiveState,
        stopped: &[Option<f64>],
    ) -> Result<(), EngineError> {
        let scene = &self.engine.scene;
        let mut changed = false;
        let LiveState { stmts, tl, .. } = st;
        for s in stmts.iter() {
            if matches!(s.phase, Phase::Planned | Phase::Ended(_)) {
                continue;
            }
            let Some(cut) = s
                .spans
                .iter()
                .filter_map(|sp| stopped.get(sp.body.index()).copied().flatten())
                .reduce(f64::min)
            else {
                continue;
            };
            let (body, object, spot, take) = match &s.statement.action {
                Action::TakeTip { body, object, spot } => (body, object, spot, true),
                Action::DropTip { body, object, spot } => (body, object, spot, false),
                _ => continue,
            };
            let Some(c) = crate::tips::tip_taker_of(scene, BodyId(body.0)) else {
                continue;
            };
            // A head (the MCA96) emptied or filled every spot of the rack at that instant.
            let whole = scene.body(c).tip_grid.is_some();
            let (o, at) = (
                gantry_geometry::ObjectId(object.0),
                OpeningIndex {
                    row: spot[0],
                    column: spot[1],
                },
            );
            // The statement's own change: on its channel, inside its window, after the cut.
            let [w0, w1] = s.window;
            let lost = |t: f64| t > cut + SAME_TIME && t >= w0 - SAME_TIME && t <= w1 + SAME_TIME;
            let instant = if take {
                let k = tl.tips.iter().position(|h| h.channel == c && lost(h.from));
                k.map(|k| tl.tips.remove(k).from)
            } else {
                tl.tips
                    .iter_mut()
                    .find(|h| h.channel == c && h.until.is_some_and(lost))
                    .and_then(|h| h.until.take())
            };
            let Some(t) = instant else { continue };
            tl.spots.retain(|x| {
                !(x.object == o && (whole || x.spot == at) && x.at == t && x.full != take)
            });
            changed = true;
        }
        if changed {
            st.tl = st
                .tl
                .rebuilt(scene)
                .map_err(|e| crate::error::InternalError::from(e).for_request(""))?;
        }
        Ok(())
    }
}
