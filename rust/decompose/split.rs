//! The split stage: recursive cuts through the centroid, normal to the principal axis.

use super::region::{Region, RegionFitter};
use super::{DecomposeOptions, MIN_SPLIT_REGIONS, SPLIT_REGIONS_PER_LEAF};
use crate::error::Result;
use crate::superquadric::MIN_FIT_POINTS;

/// Splits `region` in two and fits both halves.
fn split_one(fitter: &RegionFitter, region: &Region) -> Option<Result<[Region; 2]>> {
    let (plane, above, below) = fitter.cut(region)?;
    let fit_half = |half: Vec<u32>| {
        let sample_from = half.clone();
        fitter.fit(half, &sample_from, Some(plane), Vec::new())
    };
    Some(fit_half(above).and_then(|a| Ok([a, fit_half(below)?])))
}

/// Runs the split stage from one region holding every point. Returns at least `opts.leaves`
/// regions unless the cloud cannot be cut that often (then with a warning).
pub(crate) fn split(
    fitter: &RegionFitter,
    opts: &DecomposeOptions,
    warnings: &mut Vec<String>,
) -> Result<Vec<Region>> {
    let all: Vec<u32> = (0..fitter.points.len() as u32).collect();
    let root = fitter.fit(all.clone(), &all, None, Vec::new())?;
    let max_regions = opts
        .max_regions
        .unwrap_or((SPLIT_REGIONS_PER_LEAF * opts.leaves).max(MIN_SPLIT_REGIONS));
    let mut regions = vec![root];
    // Regions that turned out uncuttable (a half too small) are not tried again.
    let mut stuck = vec![false];
    // Threshold-driven waves, worst regions first, within the region budget.
    loop {
        let mut wave: Vec<usize> = (0..regions.len())
            .filter(|&i| {
                !stuck[i]
                    && regions[i].relative_error > opts.split_threshold
                    && regions[i].indices.len() >= 2 * opts.min_region_points
            })
            .collect();
        wave.sort_by(|&a, &b| {
            regions[b]
                .relative_error
                .total_cmp(&regions[a].relative_error)
                .then(a.cmp(&b))
        });
        wave.truncate(max_regions.saturating_sub(regions.len()));
        if wave.is_empty() {
            break;
        }
        apply_wave(fitter, &mut regions, &mut stuck, &wave)?;
    }
    // Too few regions for n leaves: keep cutting the worst cuttable region, threshold or not,
    // first respecting the minimum region size, then down to the size a fit needs.
    let mut forced = 0;
    for min_size in [opts.min_region_points, MIN_FIT_POINTS] {
        while regions.len() < opts.leaves {
            let worst = (0..regions.len())
                .filter(|&i| !stuck[i] && regions[i].indices.len() >= 2 * min_size)
                .max_by(|&a, &b| {
                    regions[a]
                        .relative_error
                        .total_cmp(&regions[b].relative_error)
                        .then(b.cmp(&a))
                });
            let Some(worst) = worst else { break };
            let before = regions.len();
            apply_wave(fitter, &mut regions, &mut stuck, &[worst])?;
            forced += regions.len() - before;
        }
    }
    if forced > 0 {
        warnings.push(format!(
            "the split threshold left fewer than {} regions; {forced} more cuts were forced",
            opts.leaves
        ));
    }
    if regions.len() < opts.leaves {
        warnings.push(format!(
            "the cloud allows only {} regions, fewer than the {} leaves asked for; \
             the tree has {} leaves and {} nodes",
            regions.len(),
            opts.leaves,
            regions.len(),
            2 * regions.len() - 1
        ));
    }
    Ok(regions)
}

/// Splits the regions at `wave` (in parallel), replacing each by its two halves in place.
fn apply_wave(
    fitter: &RegionFitter,
    regions: &mut Vec<Region>,
    stuck: &mut Vec<bool>,
    wave: &[usize],
) -> Result<()> {
    let results = fitter.map(wave, |&i| split_one(fitter, &regions[i]));
    let mut replaced = Vec::new();
    for (&i, result) in wave.iter().zip(results) {
        match result {
            None => stuck[i] = true,
            Some(halves) => replaced.push((i, halves?)),
        }
    }
    for (i, [a, b]) in replaced {
        regions[i] = a;
        regions.push(b);
        stuck.push(false);
    }
    Ok(())
}
