//! After the merges: the internal nodes' two-sided refits, and every node's fit error.

use super::region::RegionFitter;
use super::tree::DecompositionTree;
use crate::error::Result;
use crate::superquadric::FitOptions;

/// Refits every internal node of `tree` two-sided with λ = `weight`, on an even subsample of
/// all its points, starting from its merge fit as well as the fit's own starts, against the same
/// free space. The leaves and the tree's shape stay as the merges left them.
pub(crate) fn refit_internal_nodes(
    fitter: &RegionFitter,
    tree: &mut DecompositionTree,
    weight: f64,
) -> Result<()> {
    let heavier = RegionFitter {
        points: fitter.points,
        fit: FitOptions {
            surface_weight: weight,
            ..fitter.fit.clone()
        },
        parallel: fitter.parallel,
    };
    let leaves = tree.leaf_count();
    let refits = heavier.map(&tree.nodes()[leaves..], |node| {
        heavier.fit(
            node.point_indices.clone(),
            &node.point_indices,
            None,
            vec![node.superquadric.clone()],
        )
    });
    for (node, refit) in tree.nodes_mut()[leaves..].iter_mut().zip(refits) {
        node.superquadric = refit?.superquadric;
    }
    Ok(())
}

/// Sets each node's fit error: the mean radial distance of all its points.
pub(crate) fn set_fit_errors(fitter: &RegionFitter, tree: &mut DecompositionTree) {
    let errors = fitter.map(tree.nodes(), |node| {
        let total: f64 = node
            .point_indices
            .iter()
            .map(|&i| {
                node.superquadric
                    .radial_distance(&fitter.points[i as usize], false)
            })
            .sum();
        total / node.point_indices.len().max(1) as f64
    });
    for (node, e) in tree.nodes_mut().iter_mut().zip(errors) {
        node.fit_error = e;
    }
}
