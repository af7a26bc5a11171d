//! The decomposition tree: 2n − 1 superquadric nodes, leaves first, then internal nodes in merge
//! order, the root last.

use crate::error::{Error, Result};
use crate::superquadric::Superquadric;

/// One node of a [`DecompositionTree`].
#[derive(Debug, Clone, PartialEq)]
pub struct TreeNode {
    /// Position in [`DecompositionTree::nodes`]: leaves are 0..n, the root is 2n − 2.
    pub id: usize,
    /// The node's superquadric, object frame.
    pub superquadric: Superquadric,
    /// The node this one was merged into (`None` for the root).
    pub parent: Option<usize>,
    /// The two nodes merged into this one; `None` for a leaf.
    pub children: Option<[usize; 2]>,
    /// Indices of the cloud points this node covers, sorted.
    pub point_indices: Vec<u32>,
    /// Mean |radial distance| of the node's points to its superquadric, metres.
    pub fit_error: f64,
    /// Edges from the root (the root has depth 0).
    pub depth: usize,
    /// The smallest m for which the node belongs to `cut(m)` (the root has level 1).
    pub level: usize,
}

impl TreeNode {
    /// The invariants of one node, whatever tree it is in: a fit error finite and ≥ 0, a
    /// level ≥ 1 (the root's), and children, if any, two distinct earlier nodes.
    pub fn check(&self) -> Result<()> {
        if !(self.fit_error.is_finite() && self.fit_error >= 0.0) {
            return Err(Error::Fit(format!(
                "node {}: fit error {} must be finite and at least 0",
                self.id, self.fit_error
            )));
        }
        if self.level == 0 {
            return Err(Error::Fit(format!(
                "node {}: level 0; the root's level is 1 and every other node's more",
                self.id
            )));
        }
        if let Some([a, b]) = self.children {
            if a == b || a.max(b) >= self.id {
                return Err(Error::Fit(format!(
                    "node {}: its children ({a}, {b}) must be two distinct earlier nodes that \
                     no other node merges",
                    self.id
                )));
            }
        }
        Ok(())
    }
}

/// A binary tree of superquadrics over a point cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct DecompositionTree {
    nodes: Vec<TreeNode>,
    leaves: usize,
}

impl DecompositionTree {
    /// Assembles a tree from leaves `0..n` and internal nodes in merge order, filling in
    /// parents, depths and levels. Checks the structure (each internal node merges two earlier
    /// nodes that no other node merged).
    pub(crate) fn from_merges(
        leaves: Vec<(Superquadric, Vec<u32>)>,
        merges: Vec<([usize; 2], Superquadric, Vec<u32>)>,
    ) -> Result<Self> {
        let n = leaves.len();
        if n == 0 || merges.len() + 1 != n {
            return Err(Error::Fit(format!(
                "internal: {n} leaves need {} merges, got {}",
                n.saturating_sub(1),
                merges.len()
            )));
        }
        let mut nodes: Vec<TreeNode> = leaves
            .into_iter()
            .enumerate()
            .map(|(id, (superquadric, point_indices))| TreeNode {
                id,
                superquadric,
                parent: None,
                children: None,
                point_indices,
                fit_error: 0.0,
                depth: 0,
                level: 0,
            })
            .collect();
        for (children, superquadric, point_indices) in merges {
            let id = nodes.len();
            for c in children {
                if c >= id || nodes[c].parent.is_some() {
                    return Err(Error::Fit(format!("internal: bad merge of node {c}")));
                }
                nodes[c].parent = Some(id);
            }
            nodes.push(TreeNode {
                id,
                superquadric,
                parent: None,
                children: Some(children),
                point_indices,
                fit_error: 0.0,
                depth: 0,
                level: 0,
            });
        }
        let root = nodes.len() - 1;
        nodes[root].level = 1;
        // Undoing merges from the last one: the children of node j appear at cut 2n − j.
        for j in (n..=root).rev() {
            let [a, b] = nodes[j].children.unwrap_or([j, j]);
            let (depth, level) = (nodes[j].depth + 1, 2 * n - j);
            for c in [a, b] {
                nodes[c].depth = depth;
                nodes[c].level = level;
            }
        }
        Ok(DecompositionTree { nodes, leaves: n })
    }

    /// Replaces every node's point indices by `f` of them (sorted, as they were).
    pub(crate) fn map_point_indices(&mut self, f: impl Fn(&[u32]) -> Vec<u32>) {
        for node in &mut self.nodes {
            node.point_indices = f(&node.point_indices);
        }
    }

    /// A tree from all its nodes (leaves first, then internal nodes in merge order, as
    /// [`DecompositionTree::nodes`] gives them — a tree read back from a file, say). Parents,
    /// depths and levels are derived from the children and must agree with the given ones.
    pub fn from_nodes(nodes: Vec<TreeNode>) -> Result<Self> {
        let total = nodes.len();
        if total == 0 || total % 2 == 0 {
            return Err(Error::Fit(format!(
                "a binary tree has 2n - 1 nodes, got {total}"
            )));
        }
        let n = total.div_ceil(2);
        for (i, node) in nodes.iter().enumerate() {
            if node.id != i {
                return Err(Error::Fit(format!("node {i} carries id {}", node.id)));
            }
            if (i < n) != node.children.is_none() {
                return Err(Error::Fit(format!(
                    "node {i}: the first {n} nodes are the leaves, the others merge two nodes"
                )));
            }
        }
        check_structure(&nodes, n)?;
        let leaves = nodes[..n]
            .iter()
            .map(|l| (l.superquadric.clone(), l.point_indices.clone()))
            .collect();
        let merges = nodes[n..]
            .iter()
            .map(|m| {
                let children = m.children.unwrap_or([0, 0]);
                (children, m.superquadric.clone(), m.point_indices.clone())
            })
            .collect();
        let mut tree = Self::from_merges(leaves, merges)?;
        for (built, given) in tree.nodes.iter_mut().zip(&nodes) {
            if (built.parent, built.depth, built.level) != (given.parent, given.depth, given.level)
            {
                return Err(Error::Fit(format!(
                    "node {}: parent, depth or level disagree with its children",
                    given.id
                )));
            }
            built.fit_error = given.fit_error;
        }
        Ok(tree)
    }

    /// Checks the tree against the cloud of `count` points it is said to cover: its root (so
    /// every cut) covers each point exactly once.
    pub fn check_cloud(&self, count: usize) -> Result<()> {
        let root = &self.root().point_indices;
        if let Some(&bad) = root.iter().find(|&&i| i as usize >= count) {
            return Err(Error::Fit(format!(
                "a node covers point {bad}, but the cloud has {count} points"
            )));
        }
        if root.len() != count {
            return Err(Error::Fit(format!(
                "the root covers {} of the cloud's {count} points; a tree covers each point once",
                root.len()
            )));
        }
        Ok(())
    }

    /// Checks a count of split regions said to have made this tree: the split makes at least
    /// the n leaves.
    pub fn check_split_regions(&self, regions: usize) -> Result<()> {
        if regions < self.leaves {
            return Err(Error::Fit(format!(
                "split_regions {regions} is fewer than the tree's {} leaves",
                self.leaves
            )));
        }
        Ok(())
    }

    /// Every node: leaves 0..n, then internal nodes in merge order, the root last.
    pub fn nodes(&self) -> &[TreeNode] {
        &self.nodes
    }
    pub(crate) fn nodes_mut(&mut self) -> &mut [TreeNode] {
        &mut self.nodes
    }
    /// n: the number of leaves.
    pub fn leaf_count(&self) -> usize {
        self.leaves
    }
    /// The root (the whole object).
    pub fn root(&self) -> &TreeNode {
        &self.nodes[self.nodes.len() - 1]
    }
    /// The leaves, ids 0..n.
    pub fn leaves(&self) -> &[TreeNode] {
        &self.nodes[..self.leaves]
    }

    /// The level of `m` superquadrics (m = 1 the root, m = n the leaves): the nodes that exist
    /// after undoing the last m − 1 merges. Together they cover every point exactly once.
    pub fn cut(&self, m: usize) -> Result<Vec<&TreeNode>> {
        if m == 0 || m > self.leaves {
            return Err(Error::Input(format!(
                "cut size must be in 1..={}, got {m}",
                self.leaves
            )));
        }
        Ok(self
            .nodes
            .iter()
            .filter(|node| {
                let until = node
                    .children
                    .map(|[a, _]| self.nodes[a].level)
                    .unwrap_or(usize::MAX);
                node.level <= m && m < until
            })
            .collect())
    }
}

/// The invariants a tree read back must keep (each is what [`DecompositionTree::from_merges`]
/// builds): every fit error finite and ≥ 0; each merge joins two distinct earlier nodes that
/// no other merge took; the leaves' points are disjoint; a merge covers exactly its children's
/// points.
fn check_structure(nodes: &[TreeNode], n: usize) -> Result<()> {
    let mut taken = vec![false; nodes.len()];
    for node in nodes {
        node.check()?;
        let Some([a, b]) = node.children else {
            continue;
        };
        if taken[a] || taken[b] {
            return Err(Error::Fit(format!(
                "node {}: its children ({a}, {b}) must be two distinct earlier nodes that no \
                 other node merges",
                node.id
            )));
        }
        (taken[a], taken[b]) = (true, true);
        let mut children: Vec<u32> = [a, b]
            .iter()
            .flat_map(|&c| nodes[c].point_indices.iter().copied())
            .collect();
        let mut own = node.point_indices.clone();
        children.sort_unstable();
        own.sort_unstable();
        if children != own {
            return Err(Error::Fit(format!(
                "node {}: its points are not exactly those of its children {a} and {b}",
                node.id
            )));
        }
    }
    let mut leaf_points: Vec<u32> = nodes[..n]
        .iter()
        .flat_map(|l| l.point_indices.iter().copied())
        .collect();
    leaf_points.sort_unstable();
    match leaf_points.windows(2).find(|w| w[0] == w[1]) {
        Some(w) => Err(Error::Fit(format!(
            "point {} lies in two leaves (a leaf's points are its own)",
            w[0]
        ))),
        None => Ok(()),
    }
}
