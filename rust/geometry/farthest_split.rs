//! The bulk of a farthest-point run on two threads, with the sequential run's picks.
//!
//! A pick lowers distances only within its own distance of it. So while neither half below the
//! root has a next pick within its distance of the other half's box, the halves are independent
//! samplings, and the run's order is their picks merged by rank. Each phase finds the
//! best-ranked point of either half that could reach across, lets both halves sample in
//! parallel while their picks outrank it, merges the two lists, then takes the next pick on the
//! whole tree (it may reach across) and starts again. Late in a run a pick's reach is small and
//! phases run for hundreds of picks. The result is the same on any number of threads.

use super::farthest_tree::{Best, FarthestTree, Side, View};
use super::sampling::INTERRUPT_POLL;
use crate::error::Result;

/// The distance of the run's next pick `best`, or `None` where the run ends there: no point
/// left, a zero distance (only duplicates left) or one below `min_gap`.
pub(super) fn next_distance(best: Best, min_gap: f64) -> Option<f64> {
    let dist = best.dist;
    (best.is_some() && dist >= min_gap && dist > 0.0).then_some(dist)
}

/// Continues a run whose picks so far (`order`) are all taken in `tree` until it holds
/// `target` picks or [`next_distance`] ends it. Fails only on a cancellation.
pub(super) fn finish_run(
    tree: &mut FarthestTree,
    order: &mut Vec<usize>,
    target: usize,
    min_gap: f64,
) -> Result<()> {
    let (mut left_picks, mut right_picks) = (Vec::new(), Vec::new());
    while order.len() < target {
        crate::interrupt::check()?;
        if let Some((sides, mut left, mut right)) = tree.halves() {
            let mut threshold = Best::NONE;
            left.reaching_best(&sides[0], &sides[1].lo, &sides[1].hi, &mut threshold);
            right.reaching_best(&sides[1], &sides[0].lo, &sides[0].hi, &mut threshold);
            let budget = target - order.len();
            let [mut left_side, mut right_side] = sides;
            let phase = |view: &mut View<'_>, side: &mut Side, picks: &mut Vec<(Best, usize)>| {
                sample_above(view, side, threshold, min_gap, budget, picks)
            };
            let (a, b) = rayon::join(
                || phase(&mut left, &mut left_side, &mut left_picks),
                || phase(&mut right, &mut right_side, &mut right_picks),
            );
            a.and(b)?;
            tree.set_halves([left_side, right_side]);
            merge_by_rank(&left_picks, &right_picks, order, target);
            if order.len() >= target {
                break;
            }
        }
        // The next pick may reach across the halves: take it on the whole tree.
        let best = tree.best();
        let Some(dist) = next_distance(best, min_gap) else {
            break;
        };
        order.push(tree.input_index(best.pos as usize));
        tree.take(best.pos as usize, dist);
    }
    Ok(())
}

/// One half's own run while its next pick outranks `threshold`: at most `budget` picks, each
/// with its input index, into `picks`.
fn sample_above(
    view: &mut View<'_>,
    side: &mut Side,
    threshold: Best,
    min_gap: f64,
    budget: usize,
    picks: &mut Vec<(Best, usize)>,
) -> Result<()> {
    picks.clear();
    while picks.len() < budget && side.best.outranks(threshold) {
        let best = side.best;
        let Some(dist) = next_distance(best, min_gap) else {
            break;
        };
        picks.push((best, best.index as usize));
        view.take(side, best.pos as usize, dist);
        if picks.len() % INTERRUPT_POLL == 0 {
            crate::interrupt::check()?;
        }
    }
    Ok(())
}

/// Appends the two halves' picks to `order` in rank order, up to `target` in all. When one half
/// stopped at `budget`, the first `budget` of the merge all outrank its next pick, so they are
/// the run's.
fn merge_by_rank(
    left: &[(Best, usize)],
    right: &[(Best, usize)],
    order: &mut Vec<usize>,
    target: usize,
) {
    let (mut i, mut j) = (0, 0);
    while order.len() < target && (i < left.len() || j < right.len()) {
        let from_left = j >= right.len() || (i < left.len() && left[i].0.outranks(right[j].0));
        if from_left {
            order.push(left[i].1);
            i += 1;
        } else {
            order.push(right[j].1);
            j += 1;
        }
    }
}
