//! Iterative Deepening A* (§4.3), in its memory-enhanced form (ME-IDA*, named in §4.3).
//!
//! IDA* searches depth first below a threshold on `F = G + H` and raises the threshold when an
//! iteration fails. The thesis raises it "by 1", which with nanosecond costs would mean billions
//! of iterations; the textbook raise to the smallest `F` that exceeded it still needs one
//! iteration per distinct route cost, thousands on a 1,000-node LMT-P-T10 graph. This version
//! raises it as IDA*_CR does (controlled re-expansion, Sarkar et al. 1991): at least to that
//! smallest `F` and at least by twice the previous raise, so the iterations grow geometrically.
//! A threshold may then overshoot the cheapest route, so the last iteration continues as branch
//! and bound: each goal found lowers the threshold below its cost, and the iteration's last goal
//! is the cheapest.
//!
//! Plain IDA* (`pathfinding::idastar`) also re-walks every simple path below the threshold,
//! which is exponential in the depth on these graphs, and recurses once per level, which
//! overflows the stack on long routes. This version keeps a transposition table (ME-IDA*, named
//! in §4.3) with the cheapest `G` each state was entered with in the current iteration, skips a
//! state entered again at no lower cost (which also detects loops), and keeps its own explicit
//! stack. The bench compares it with `pathfinding::idastar`.

use crate::space::{Budget, Found, Nanos, SearchError, SearchSpace};
use crate::table::{Meter, StateTable};

/// One level of the depth-first walk.
struct Frame {
    id: u32,
    g: Nanos,
    /// Range of this state's children in the shared child buffer; `next` is the next to try.
    next: usize,
    end: usize,
    expanded: bool,
}

pub(crate) fn search<S: SearchSpace>(
    space: &S,
    start: S::Node,
    budget: &Budget,
) -> Result<Found<S::Node>, SearchError> {
    let mut meter = Meter::new(budget);
    let mut table = StateTable::new(space);
    let (root, _) = table.intern(space, &start)?;
    // Heuristic per state id, computed once.
    let mut h: Vec<Nanos> = vec![space.heuristic(&start)];
    // Cheapest G per state id in the current iteration, valid where `seen` holds the iteration
    // number (a saturated G may equal `Nanos::MAX`, so no sentinel value).
    let mut best: Vec<Nanos> = vec![0];
    let mut seen: Vec<u32> = vec![0];
    let mut iteration: u32 = 0;
    let mut bound = h[0];
    let mut step: Nanos = 0;
    let mut incumbent: Option<(Vec<S::Node>, Nanos)> = None;
    let mut children: Vec<(u32, Nanos, Nanos)> = Vec::new();
    let mut out = Vec::new();
    let mut stack: Vec<Frame> = Vec::new();
    loop {
        iteration = iteration.wrapping_add(1);
        if iteration == 0 {
            seen.fill(0);
            iteration = 1;
        }
        best[root as usize] = 0;
        seen[root as usize] = iteration;
        children.clear();
        stack.clear();
        stack.push(Frame {
            id: root,
            g: 0,
            next: 0,
            end: 0,
            expanded: false,
        });
        let mut next_bound: Option<Nanos> = None;
        while let Some(top) = stack.last_mut() {
            if !top.expanded {
                let f = top.g.saturating_add(h[top.id as usize]);
                if f > bound {
                    next_bound = Some(next_bound.map_or(f, |b| b.min(f)));
                    stack.pop();
                    continue;
                }
                if space.is_goal(table.node(top.id)) {
                    let cost = top.g;
                    let path = stack.iter().map(|fr| table.node(fr.id).clone()).collect();
                    if cost == 0 {
                        return Ok(Found {
                            path,
                            cost,
                            expanded: meter.expanded,
                        });
                    }
                    // Branch and bound: only strictly cheaper routes are of interest now.
                    incumbent = Some((path, cost));
                    bound = cost - 1;
                    stack.pop();
                    continue;
                }
                meter.expand()?;
                top.expanded = true;
                let (id, g) = (top.id, top.g);
                out.clear();
                space.successors(table.node(id), &mut out);
                let first = children.len();
                for (next, cost) in out.drain(..) {
                    let (n, new) = table.intern(space, &next)?;
                    if new {
                        h.push(space.heuristic(&next));
                        best.push(0);
                        seen.push(0);
                    }
                    let ng = g.saturating_add(cost);
                    children.push((n, ng, ng.saturating_add(h[n as usize])));
                }
                // Most promising child first, as IDA* on a sorted frontier does.
                children[first..].sort_unstable_by_key(|&(_, _, f)| std::cmp::Reverse(f));
                top.next = first;
                top.end = children.len();
            }
            let Some(top) = stack.last_mut() else { break };
            if top.next == top.end {
                children.truncate(top.next);
                stack.pop();
                continue;
            }
            // Children are sorted with the best last, so pop from the end of the range.
            top.end -= 1;
            let (n, ng, _) = children[top.end];
            children.truncate(top.end);
            let ni = n as usize;
            if seen[ni] == iteration && ng >= best[ni] {
                continue;
            }
            best[ni] = ng;
            seen[ni] = iteration;
            stack.push(Frame {
                id: n,
                g: ng,
                next: 0,
                end: 0,
                expanded: false,
            });
        }
        if let Some((path, cost)) = incumbent {
            return Ok(Found {
                path,
                cost,
                expanded: meter.expanded,
            });
        }
        let Some(next_bound) = next_bound else {
            return Err(SearchError::NoPath {
                expanded: meter.expanded,
            });
        };
        // Controlled growth: at least to the smallest F that exceeded the threshold, and at
        // least twice the previous increase, so the iterations grow geometrically.
        step = next_bound.saturating_sub(bound).max(step.saturating_mul(2));
        bound = bound.saturating_add(step);
    }
}
