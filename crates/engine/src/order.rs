//! The order a group's statements are planned in (issue 14 item 5).
//!
//! The statements of one group start together (§3.1.14), but they are planned one after another:
//! each is fitted around the motion of the ones planned before it, so the written order decided the
//! makespan (`move liha x=700mm; move roma x=1000mm` took 2.86 s, the other order 2.3 s). The engine
//! now tries orders on a scratch copy of the timeline and plans in the one whose group ends first.
//!
//! How it searches ([`GroupOrder::Fastest`]): the statements are taken in blocks, one per root arm
//! (the statements on one arm and its channels keep their written order: eight channels of one
//! LiHa step are one block, so such a group costs no search), and transfers one block each. Then
//! every order of the blocks when there are at most `max_orders` of them (all orders of up to 4
//! arms with the default 24), otherwise the written order, then each block moved to the front,
//! then the reverse, up to `max_orders`. An order in which a statement cannot be planned is
//! skipped; when no order plans, the written one is used, so the error is the one the written
//! order meets. Another order replaces the written one only when it ends more than [`MIN_GAIN`]
//! earlier, so equal requests keep giving equal plans. Plan time grows with the number of orders
//! tried (each plans the whole group once) plus the final plan.

use crate::timeline::Timeline;
use crate::{Engine, GroupOrder, Statement};

/// How much earlier (s) another order must end the group to replace the written order: below a
/// microsecond the difference is rounding, and the written order is kept.
pub(crate) const MIN_GAIN: f64 = 1e-6;

impl Engine {
    /// The order to plan `statements` (indices into it), for a group starting at `t0` on `tl`.
    pub(crate) fn group_order(
        &self,
        tl: &Timeline,
        statements: &[Statement],
        t0: f64,
    ) -> Vec<usize> {
        let written: Vec<usize> = (0..statements.len()).collect();
        let max_orders = match self.config.group_order {
            GroupOrder::AsWritten => return written,
            GroupOrder::Fastest { max_orders } => max_orders,
        };
        let blocks = self.arm_blocks(statements);
        if blocks.len() < 2 || max_orders < 2 {
            return written;
        }
        let mut best: Option<(f64, Vec<usize>)> = None;
        for block_order in candidate_orders(blocks.len(), max_orders) {
            let order: Vec<usize> = block_order
                .iter()
                .flat_map(|&b| blocks[b].iter().copied())
                .collect();
            let Some(end) = self.group_end(tl, statements, &order, t0) else {
                continue;
            };
            let better = match &best {
                None => true,
                Some((b, _)) => end < b - MIN_GAIN,
            };
            if better {
                best = Some((end, order));
            }
        }
        best.map_or(written, |(_, order)| order)
    }

    /// The statements by root arm, blocks in the order of their first statement, statements in
    /// written order within each; a transfer (no addressed body) is a block of its own.
    fn arm_blocks(&self, statements: &[Statement]) -> Vec<Vec<usize>> {
        let mut roots: Vec<Option<gantry_geometry::BodyId>> = Vec::new();
        let mut blocks: Vec<Vec<usize>> = Vec::new();
        for (k, st) in statements.iter().enumerate() {
            let root = st.addressed().and_then(|b| self.scene.chain(b).last());
            match roots.iter().position(|r| root.is_some() && *r == root) {
                Some(i) => blocks[i].push(k),
                None => {
                    roots.push(root);
                    blocks.push(vec![k]);
                }
            }
        }
        blocks
    }

    /// When the group ends planned in `order` on a copy of `tl`: the latest end of its statements'
    /// motions; `None` when a statement cannot be planned in this order.
    fn group_end(
        &self,
        tl: &Timeline,
        statements: &[Statement],
        order: &[usize],
        t0: f64,
    ) -> Option<f64> {
        let mut scratch = tl.clone();
        let mut end = t0;
        let mut ends: Vec<Option<f64>> = vec![None; statements.len()];
        for &k in order {
            let start = self.statement_start(statements, k, &ends, t0);
            let summaries = self
                .plan_statement(&mut scratch, &statements[k], start)
                .ok()?;
            for s in &summaries {
                end = end.max(s.record.end);
            }
            ends[k] = summaries.iter().map(|s| s.record.end).reduce(f64::max);
        }
        Some(end)
    }
}

/// The orders tried for `n` blocks, the written order first, at most `max_orders` of them
/// (module doc).
pub(crate) fn candidate_orders(n: usize, max_orders: usize) -> Vec<Vec<usize>> {
    let written: Vec<usize> = (0..n).collect();
    if permutations_at_most(n, max_orders) {
        let mut out = Vec::new();
        let mut p = written;
        loop {
            out.push(p.clone());
            if !next_permutation(&mut p) {
                return out;
            }
        }
    }
    let mut out = vec![written.clone()];
    for first in 1..n {
        let mut p = vec![first];
        p.extend((0..n).filter(|&k| k != first));
        out.push(p);
    }
    out.push(written.iter().rev().copied().collect());
    out.truncate(max_orders);
    out
}

/// Whether `n!` ≤ `max`.
fn permutations_at_most(n: usize, max: usize) -> bool {
    let mut f: usize = 1;
    for k in 2..=n {
        f = match f.checked_mul(k) {
            Some(f) if f <= max => f,
            _ => return false,
        };
    }
    f <= max
}

/// Steps `p` to the next permutation in lexicographic order; false (and `p` unchanged) at the last.
fn next_permutation(p: &mut [usize]) -> bool {
    let Some(i) = (1..p.len()).rev().find(|&i| p[i - 1] < p[i]) else {
        return false;
    };
    let Some(j) = (i..p.len()).rev().find(|&j| p[j] > p[i - 1]) else {
        return false;
    };
    p.swap(i - 1, j);
    p[i..].reverse();
    true
}

#[cfg(test)]
mod tests {
    use super::candidate_orders;
    use crate::{Config, Engine};

    #[test]
    fn blocks_are_root_arms_in_first_mention_order() {
        let e = Engine::new(gantry_geometry::default_scene(), Config::default()).unwrap();
        let tl = e.lock().0.clone();
        let text =
            "move liha/2 z=100mm; move roma x=900mm; move liha/1 z=100mm; move liha x=300mm; \
                    move plate_1, site_g23_2; move mca96 x=1200mm; move roma y=100mm";
        let (statements, _) = e.resolve_at(&tl, text, 0.0).unwrap();
        assert_eq!(
            e.arm_blocks(&statements),
            vec![vec![0, 2, 3], vec![1, 6], vec![4], vec![5]]
        );
    }

    #[test]
    fn small_groups_try_every_order_written_first() {
        assert_eq!(candidate_orders(1, 24), vec![vec![0]]);
        assert_eq!(candidate_orders(2, 24), vec![vec![0, 1], vec![1, 0]]);
        let three = candidate_orders(3, 24);
        assert_eq!(
            three,
            vec![
                vec![0, 1, 2],
                vec![0, 2, 1],
                vec![1, 0, 2],
                vec![1, 2, 0],
                vec![2, 0, 1],
                vec![2, 1, 0]
            ]
        );
        let four = candidate_orders(4, 24);
        assert_eq!(four.len(), 24);
        let mut sorted = four.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 24, "every order once");
    }

    #[test]
    fn large_groups_try_each_statement_first_and_the_reverse() {
        let five = candidate_orders(5, 24);
        // The written order, statements 1..4 each moved to the front, the reverse.
        assert_eq!(five.len(), 1 + 4 + 1);
        assert_eq!(five[0], vec![0, 1, 2, 3, 4]);
        assert_eq!(five[3], vec![3, 0, 1, 2, 4]);
        assert_eq!(five[5], vec![4, 3, 2, 1, 0]);
        for p in &five {
            let mut s = p.clone();
            s.sort();
            assert_eq!(s, vec![0, 1, 2, 3, 4], "{p:?} is an order of all five");
        }
        assert_eq!(candidate_orders(5, 3).len(), 3);
        assert_eq!(candidate_orders(30, 24).len(), 24);
    }
}
