//! A binary BVH built with the binned surface area heuristic, shared by both levels of the
//! acceleration structure.
//!
//! Layout: a root [`Node`] and an array of [`NodePair`]s: the two children of an interior node
//! share one 64-byte cache line (an incoherent ray pays one miss per step, not two), and
//! interior nodes name their children's pair. Leaves point at a run of `count` entries in
//! [`Bvh::indices`]. The build
//! bins centroids into [`BINS`] buckets per axis and takes the cheapest SAH split (Wald, "On fast
//! Construction of SAH-based Bounding Volume Hierarchies", 2007). Large subtrees are built in
//! parallel with rayon and stitched together.

use glam::Vec3A;

use crate::geometry::Aabb;

const BINS: usize = 16;
/// Leaves never hold more than this many primitives (unless they cannot be separated).
const MAX_LEAF: usize = 8;
/// Subtrees with more primitives than this are split into two rayon tasks.
const PARALLEL_MIN: usize = 32 * 1024;
/// SAH cost of one traversal step relative to one primitive test.
const TRAVERSAL_COST: f32 = 1.0;
/// No node is deeper than this (the root is at depth 0): the builder's recursion and traversal
/// stacks stay small.
const MAX_DEPTH: usize = 80;
/// Below this depth the builder stops looking for SAH splits and halves (an adversarial input
/// could otherwise peel one primitive per level); halving reaches leaves within 32 more levels.
const MEDIAN_DEPTH: usize = MAX_DEPTH - 33;

/// One node: the box, and either two children (`count == 0`, the children are pair `first`) or a
/// leaf of `count` primitives starting at `first` in [`Bvh::indices`].
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct Node {
    pub min: [f32; 3],
    pub first: u32,
    pub max: [f32; 3],
    pub count: u32,
}

impl Node {
    fn new(b: Aabb) -> Self {
        Self {
            min: b.min.into(),
            max: b.max.into(),
            first: 0,
            count: 0,
        }
    }

    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }
}

/// Two sibling nodes in one cache line.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct NodePair(pub [Node; 2]);

/// The hierarchy and the order its leaves reference the primitives in.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    /// `None` for an empty hierarchy.
    pub root: Option<Node>,
    pub pairs: Vec<NodePair>,
    pub indices: Vec<u32>,
}

/// Per-primitive build input.
#[derive(Clone, Copy)]
struct Prim {
    bounds: Aabb,
    centroid: Vec3A,
}

impl Bvh {
    /// Builds over primitives with the given boxes. Empty boxes are left out.
    pub fn build(bounds: &[Aabb]) -> Self {
        Self::build_grouped(bounds, 1)
    }

    /// Builds for leaves whose primitives are tested `group` at a time (packets of
    /// [`super::triangle_packet::Triangle4`]): the SAH prices a leaf of `n` primitives as
    /// `⌈n / group⌉` tests, so leaves fill whole packets.
    pub fn build_grouped(bounds: &[Aabb], group: u32) -> Self {
        let group = group.max(1);
        let prims: Vec<Prim> = bounds
            .iter()
            .map(|&b| Prim {
                bounds: b,
                centroid: b.center(),
            })
            .collect();
        let mut indices: Vec<u32> = (0..bounds.len() as u32)
            .filter(|&i| !bounds[i as usize].is_empty())
            .collect();
        if indices.is_empty() {
            return Self::default();
        }
        let nodes = build_subtree(&prims, &mut indices, 0, Level { depth: 0, group });
        // The builder keeps every sibling pair at odd positions (1–2, 3–4, …) after the root.
        let pair_of = |mut n: Node| {
            if !n.is_leaf() {
                n.first = (n.first - 1) / 2;
            }
            n
        };
        let pairs = nodes[1..]
            .chunks_exact(2)
            .map(|c| NodePair([pair_of(c[0]), pair_of(c[1])]))
            .collect();
        Self {
            root: Some(pair_of(nodes[0])),
            pairs,
            indices,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.root.is_none()
    }

    /// The box around everything.
    pub fn bounds(&self) -> Aabb {
        self.root.map_or(Aabb::EMPTY, |n| Aabb {
            min: n.min.into(),
            max: n.max.into(),
        })
    }
}

fn range_bounds(prims: &[Prim], idx: &[u32]) -> (Aabb, Aabb) {
    idx.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), &i| {
        let p = &prims[i as usize];
        (b.union(p.bounds), c.grow(p.centroid))
    })
}

/// Where a node is built: its depth, and the primitives its leaves test at a time.
#[derive(Clone, Copy)]
struct Level {
    depth: usize,
    group: u32,
}

impl Level {
    fn below(self) -> Self {
        Self {
            depth: self.depth + 1,
            ..self
        }
    }
}

/// How a node is divided: on `axis` at bin boundary `bin`, or at the median when the centroids
/// coincide.
enum Split {
    Leaf,
    Bin { axis: usize, bin: usize },
    Median,
}

fn choose_split(prims: &[Prim], idx: &[u32], bounds: Aabb, centroids: Aabb, at: Level) -> Split {
    let depth = at.depth;
    let cost = |n: u32| n.div_ceil(at.group) as f32;
    let n = idx.len();
    if n == 1 {
        return Split::Leaf;
    }
    if depth >= MEDIAN_DEPTH {
        return if n <= MAX_LEAF {
            Split::Leaf
        } else {
            Split::Median
        };
    }
    let extent = centroids.extent();
    if extent.max_element() <= 0.0 {
        return if n <= MAX_LEAF {
            Split::Leaf
        } else {
            Split::Median
        };
    }
    let mut best = (f32::INFINITY, 0, 0);
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let scale = BINS as f32 / extent[axis];
        let mut counts = [0u32; BINS];
        let mut boxes = [Aabb::EMPTY; BINS];
        for &i in idx {
            let p = &prims[i as usize];
            let b = (((p.centroid[axis] - centroids.min[axis]) * scale) as usize).min(BINS - 1);
            counts[b] += 1;
            boxes[b] = boxes[b].union(p.bounds);
        }
        // Sweep from the right, then from the left evaluating each boundary.
        let mut right_area = [0.0f32; BINS];
        let mut acc = Aabb::EMPTY;
        let mut right_count = [0u32; BINS];
        let mut cnt = 0;
        for b in (1..BINS).rev() {
            acc = acc.union(boxes[b]);
            cnt += counts[b];
            right_area[b] = acc.half_area();
            right_count[b] = cnt;
        }
        let mut acc = Aabb::EMPTY;
        let mut cnt = 0;
        for b in 1..BINS {
            acc = acc.union(boxes[b - 1]);
            cnt += counts[b - 1];
            if cnt == 0 || right_count[b] == 0 {
                continue;
            }
            let cost = acc.half_area() * cost(cnt) + right_area[b] * cost(right_count[b]);
            if cost < best.0 {
                best = (cost, axis, b);
            }
        }
    }
    let leaf_cost = cost(n as u32);
    let split_cost = TRAVERSAL_COST + best.0 / bounds.half_area().max(f32::MIN_POSITIVE);
    if best.0.is_infinite() {
        return if n <= MAX_LEAF {
            Split::Leaf
        } else {
            Split::Median
        };
    }
    if n <= MAX_LEAF && leaf_cost <= split_cost {
        return Split::Leaf;
    }
    Split::Bin {
        axis: best.1,
        bin: best.2,
    }
}

/// Reorders `idx` so the left part comes first; returns the size of the left part.
fn partition(prims: &[Prim], idx: &mut [u32], split: &Split, centroids: Aabb) -> usize {
    match *split {
        Split::Leaf => idx.len(),
        Split::Median => idx.len() / 2,
        Split::Bin { axis, bin } => {
            let scale = BINS as f32 / centroids.extent()[axis];
            let min = centroids.min[axis];
            let mut left = 0;
            for i in 0..idx.len() {
                let c = prims[idx[i] as usize].centroid[axis];
                let b = (((c - min) * scale) as usize).min(BINS - 1);
                if b < bin {
                    idx.swap(i, left);
                    left += 1;
                }
            }
            left
        }
    }
}

/// Builds the subtree over `idx` (which starts at `offset` in the final index array); the
/// returned nodes are numbered from this subtree's root at 0.
fn build_subtree(prims: &[Prim], idx: &mut [u32], offset: u32, at: Level) -> Vec<Node> {
    let (bounds, centroids) = range_bounds(prims, idx);
    let split = choose_split(prims, idx, bounds, centroids, at);
    let mut root = Node::new(bounds);
    if matches!(split, Split::Leaf) {
        root.first = offset;
        root.count = idx.len() as u32;
        return vec![root];
    }
    let mid = partition(prims, idx, &split, centroids);
    let (l, r) = idx.split_at_mut(mid);
    if l.len() + r.len() < PARALLEL_MIN {
        let mut nodes = Vec::with_capacity(2 * (l.len() + r.len()) / 3 + 1);
        nodes.push(root);
        build_children(prims, &mut nodes, 0, l, r, offset, at.below());
        return nodes;
    }
    let (left, right) = rayon::join(
        || build_subtree(prims, l, offset, at.below()),
        || build_subtree(prims, r, offset + mid as u32, at.below()),
    );
    stitch(root, left, right)
}

/// Serial build of node `parent`'s two children (at level `at`) into `nodes`.
fn build_children(
    prims: &[Prim],
    nodes: &mut Vec<Node>,
    parent: usize,
    l: &mut [u32],
    r: &mut [u32],
    offset: u32,
    at: Level,
) {
    let first = nodes.len();
    nodes[parent].first = first as u32;
    nodes.push(Node::new(Aabb::EMPTY));
    nodes.push(Node::new(Aabb::EMPTY));
    let mid = l.len() as u32;
    for (child, part, part_offset) in [(first, l, offset), (first + 1, r, offset + mid)] {
        let (bounds, centroids) = range_bounds(prims, part);
        let split = choose_split(prims, part, bounds, centroids, at);
        nodes[child] = Node::new(bounds);
        if matches!(split, Split::Leaf) {
            nodes[child].first = part_offset;
            nodes[child].count = part.len() as u32;
            continue;
        }
        let m = partition(prims, part, &split, centroids);
        let (pl, pr) = part.split_at_mut(m);
        build_children(prims, nodes, child, pl, pr, part_offset, at.below());
    }
}

/// Joins two independently built subtrees under `root`, keeping children adjacent.
fn stitch(mut root: Node, left: Vec<Node>, right: Vec<Node>) -> Vec<Node> {
    let (ll, rl) = (left.len() as u32, right.len() as u32);
    // Final positions: root 0, left root 1, right root 2, left's rest from 3, right's rest after.
    let remap_l = |i: u32| if i == 0 { 1 } else { i + 2 };
    let remap_r = |i: u32| if i == 0 { 2 } else { ll + 1 + i };
    let mut nodes = Vec::with_capacity((1 + ll + rl) as usize);
    root.first = 1;
    nodes.push(root);
    let fix = |n: &Node, remap: &dyn Fn(u32) -> u32| {
        let mut n = *n;
        if !n.is_leaf() {
            n.first = remap(n.first);
        }
        n
    };
    nodes.push(fix(&left[0], &remap_l));
    nodes.push(fix(&right[0], &remap_r));
    nodes.extend(left[1..].iter().map(|n| fix(n, &remap_l)));
    nodes.extend(right[1..].iter().map(|n| fix(n, &remap_r)));
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn check(bvh: &Bvh, boxes: &[Aabb]) {
        let mut seen = vec![false; boxes.len()];
        let mut stack = vec![bvh.root.unwrap()];
        while let Some(n) = stack.pop() {
            let nb = Aabb {
                min: n.min.into(),
                max: n.max.into(),
            };
            if n.is_leaf() {
                for &p in &bvh.indices[n.first as usize..(n.first + n.count) as usize] {
                    let b = boxes[p as usize];
                    assert!(nb.min.cmple(b.min).all() && nb.max.cmpge(b.max).all());
                    assert!(!seen[p as usize]);
                    seen[p as usize] = true;
                }
            } else {
                stack.extend(bvh.pairs[n.first as usize].0);
            }
        }
        assert!(
            seen.iter().all(|&s| s),
            "every primitive is in exactly one leaf"
        );
    }

    fn depth(bvh: &Bvh, n: &Node) -> usize {
        if n.is_leaf() {
            return 0;
        }
        1 + bvh.pairs[n.first as usize]
            .0
            .iter()
            .map(|c| depth(bvh, c))
            .max()
            .unwrap_or(0)
    }

    #[test]
    fn adversarial_inputs_stay_within_the_depth_bound() {
        // Exponentially spaced boxes: the SAH peels a few off per level.
        let boxes: Vec<Aabb> = (0..3000)
            .map(|i| {
                let x = 1.03f32.powi(i);
                Aabb::from_points([Vec3::new(x, 0.0, 0.0), Vec3::new(x, 1.0, 1.0)])
            })
            .collect();
        let bvh = Bvh::build(&boxes);
        check(&bvh, &boxes);
        let d = depth(&bvh, &bvh.root.unwrap());
        assert!(d > 20 && d <= MAX_DEPTH, "depth {d}");
    }

    #[test]
    fn every_primitive_lands_in_one_enclosing_leaf() {
        // Enough boxes to take the parallel path and the stitching.
        let mut boxes = Vec::new();
        let mut s = 1u32;
        for _ in 0..(PARALLEL_MIN * 3) {
            let mut r = || {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                (s as f32 / u32::MAX as f32) * 100.0
            };
            let p = Vec3::new(r(), r(), r());
            boxes.push(Aabb::from_points([p, p + Vec3::splat(0.5)]));
        }
        // Coincident centroids too.
        for _ in 0..100 {
            boxes.push(Aabb::from_points([Vec3::ONE, Vec3::splat(2.0)]));
        }
        let bvh = Bvh::build(&boxes);
        check(&bvh, &boxes);
    }
}
