//! The 8-wide BVH both levels traverse: the binary SAH tree of [`super::bvh`] collapsed so each
//! node holds eight children whose boxes one ray tests at once in SIMD lanes.
//!
//! Layout: a [`WideNode`] is 256 bytes (four cache lines, aligned to 128 so the adjacent-line
//! prefetcher fetches pairs): the children's six box planes as `f32x8` lanes (structure of
//! arrays: the slab test of all eight children is a dozen lane operations), and per child either
//! the index of its node or a run of leaf items. The collapse opens, while a node has fewer than
//! eight children, the interior child with the largest surface area (as Embree's wide builders do
//! from their binary SAH tree); empty slots carry an inverted box no ray enters. Half the depth of
//! a 4-wide tree means half the chain of dependent cache misses an incoherent ray waits on, and
//! the children a ray enters are prefetched together when they are pushed.
//!
//! Traversal ([`traverse`]) is ordered: the children a ray enters are visited nearest first, the
//! others wait on a stack with their entry distance, so a subtree that a closer hit has since ruled
//! out is dropped without a box test. The box test keeps the robust far bound of the binary
//! kernel it replaced (Ize, "Robust BVH Ray Traversal", JCGT 2013: a box is entered exactly when
//! that kernel entered it), so the wide tree answers every query as the binary one did, up to
//! which of two triangles hit at the same distance wins.

use glam::Vec3A;
use wide::{CmpLe, CmpLt, f32x8};

use super::bvh::{Bvh, Node};
use crate::geometry::Aabb;

/// Children per node.
pub const WIDTH: usize = 8;

/// Traversal stack entries on the call stack; a deeper stack (a degenerate tree) spills to the
/// heap. Ordered traversal rarely holds more than a few dozen.
const STACK: usize = 32;

/// Scale of the far distance so rounding never culls a grazing hit: 1 + 2γ(3) (Ize, "Robust BVH
/// Ray Traversal", JCGT 2013).
pub(super) const ROBUST_FAR: f32 = 1.000_000_4;

/// Eight children: their boxes as lanes and what each one is.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(128))]
pub struct WideNode {
    /// `planes[axis]` are the children's lower bounds on `axis`, `planes[3 + axis]` the upper.
    planes: [f32x8; 6],
    /// Per child: the first leaf item, or the child's node index when `count` is 0.
    first: [u32; WIDTH],
    /// Per child: the number of leaf items, 0 for an interior child (or an unused slot).
    count: [u32; WIDTH],
}

impl WideNode {
    fn empty() -> Self {
        let (lo, hi) = (f32x8::splat(f32::INFINITY), f32x8::splat(f32::NEG_INFINITY));
        Self {
            planes: [lo, lo, lo, hi, hi, hi],
            first: [0; WIDTH],
            count: [0; WIDTH],
        }
    }

    /// The children's box planes: lower x, y, z, then upper x, y, z, one lane per child.
    pub(super) fn planes(&self) -> &[f32x8; 6] {
        &self.planes
    }

    fn set_box(&mut self, slot: usize, b: Aabb) {
        for axis in 0..3 {
            self.planes[axis].as_array_mut()[slot] = b.min[axis];
            self.planes[3 + axis].as_array_mut()[slot] = b.max[axis];
        }
    }
}

/// A collapsed hierarchy. Leaf items are whatever the level's leaves hold: triangle packets in a
/// bottom level, instances in the top level.
#[derive(Clone, Debug)]
pub struct WideBvh {
    nodes: Vec<WideNode>,
    /// Where traversal starts, as a child slot `(first, count)`; `None` for an empty hierarchy.
    root: Option<(u32, u32)>,
    bounds: Aabb,
}

impl Default for WideBvh {
    /// The empty hierarchy.
    fn default() -> Self {
        Self {
            nodes: Vec::new(),
            root: None,
            bounds: Aabb::EMPTY,
        }
    }
}

impl WideBvh {
    /// The binned-SAH tree over `boxes`, collapsed, each leaf a run of the returned order:
    /// leaf item `k` is box `order[k]`.
    pub fn over_boxes(boxes: &[Aabb]) -> (Self, Vec<u32>) {
        let binary = Bvh::build(boxes);
        let wide = Self::from_binary(&binary, |first, count| (first, count));
        (wide, binary.indices)
    }

    /// Collapses `bvh`. `leaf(first, count)` maps a binary leaf's run of `bvh.indices` to the run
    /// of items the wide leaf names (it must name at least one).
    pub fn from_binary(bvh: &Bvh, mut leaf: impl FnMut(u32, u32) -> (u32, u32)) -> Self {
        let Some(root) = bvh.root else {
            return Self::default();
        };
        let mut nodes = Vec::with_capacity(bvh.pairs.len() / 2 + 1);
        let root_slot = if root.is_leaf() {
            leaf(root.first, root.count)
        } else {
            (collapse(bvh, &root, &mut nodes, &mut leaf), 0)
        };
        Self {
            nodes,
            root: Some(root_slot),
            bounds: bvh.bounds(),
        }
    }

    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Number of wide nodes (for statistics and tests).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }
}

/// Writes the wide node for binary interior node `n` and (depth first) everything below it;
/// returns its index.
fn collapse(
    bvh: &Bvh,
    n: &Node,
    nodes: &mut Vec<WideNode>,
    leaf: &mut impl FnMut(u32, u32) -> (u32, u32),
) -> u32 {
    let at = nodes.len();
    nodes.push(WideNode::empty());
    // Open the largest interior child until there are WIDTH children.
    let mut kids: Vec<Node> = bvh.pairs[n.first as usize].0.to_vec();
    while kids.len() < WIDTH {
        let widest = kids
            .iter()
            .enumerate()
            .filter(|(_, k)| !k.is_leaf())
            .max_by(|(_, a), (_, b)| area(a).total_cmp(&area(b)));
        let Some((i, _)) = widest else { break };
        let k = kids.swap_remove(i);
        kids.extend(bvh.pairs[k.first as usize].0);
    }
    let mut node = WideNode::empty();
    for (slot, k) in kids.iter().enumerate() {
        node.set_box(
            slot,
            Aabb {
                min: k.min.into(),
                max: k.max.into(),
            },
        );
        let (first, count) = if k.is_leaf() {
            leaf(k.first, k.count)
        } else {
            (collapse(bvh, k, nodes, leaf), 0)
        };
        node.first[slot] = first;
        node.count[slot] = count;
    }
    nodes[at] = node;
    at as u32
}

fn area(n: &Node) -> f32 {
    Aabb {
        min: n.min.into(),
        max: n.max.into(),
    }
    .half_area()
}

/// Per-ray constants of the wide box test: origin and reciprocal direction as lanes, and which
/// plane (lower or upper) the ray meets first on each axis.
#[derive(Clone, Copy, Debug)]
pub struct BoxRay {
    org: [f32x8; 3],
    inv: [f32x8; 3],
    near: [usize; 3],
    far: [usize; 3],
    org_s: Vec3A,
    inv_s: Vec3A,
}

impl BoxRay {
    #[inline(always)]
    pub fn new(org: Vec3A, inv_dir: Vec3A) -> Self {
        let side = |a: usize| if inv_dir[a] < 0.0 { 3 + a } else { a };
        let near = [side(0), side(1), side(2)];
        let splat = |v: Vec3A| [f32x8::splat(v.x), f32x8::splat(v.y), f32x8::splat(v.z)];
        Self {
            org: splat(org),
            inv: splat(inv_dir),
            near,
            far: [(near[0] + 3) % 6, (near[1] + 3) % 6, (near[2] + 3) % 6],
            org_s: org,
            inv_s: inv_dir,
        }
    }

    /// The lanes of the box test: origin, reciprocal direction, and per axis the index into
    /// [`WideNode::planes`] of the plane met first and of the plane met last.
    pub(super) fn lanes(&self) -> (&[f32x8; 3], &[f32x8; 3], [usize; 3], [usize; 3]) {
        (&self.org, &self.inv, self.near, self.far)
    }

    /// Which of `node`'s children the ray enters before `t_max` (bit `i` for child `i`), and
    /// the entry distances.
    #[inline(always)]
    fn hit_children(&self, node: &WideNode, t_max: f32) -> (u32, f32x8) {
        let p = &node.planes;
        let tn = |a: usize| (p[self.near[a]] - self.org[a]) * self.inv[a];
        let tf = |a: usize| (p[self.far[a]] - self.org[a]) * self.inv[a];
        let near = tn(0)
            .fast_max(tn(1))
            .fast_max(tn(2).fast_max(f32x8::splat(0.0)));
        let far = tf(0).fast_min(tf(1)).fast_min(tf(2)) * f32x8::splat(ROBUST_FAR);
        let mask = near.cmp_le(far) & near.cmp_lt(f32x8::splat(t_max));
        (mask.move_mask() as u32, near)
    }

    /// The scalar test of one box (the root's).
    fn hit1(&self, b: &Aabb, t_max: f32) -> bool {
        let t0 = (b.min - self.org_s) * self.inv_s;
        let t1 = (b.max - self.org_s) * self.inv_s;
        let near = t0.min(t1).max_element().max(0.0);
        let far = t0.max(t1).min_element() * ROBUST_FAR;
        near <= far && near < t_max
    }
}

/// The box test of a node's eight children, one implementation per instruction set: the
/// traversal is generic over it so each is inlined into its own copy of the loop.
pub trait ChildTest: Copy {
    /// Which children the ray enters before `t_max` (bit `i` for child `i`), and the entry
    /// distances.
    fn hit_children(self, ray: &BoxRay, node: &WideNode, t_max: f32) -> (u32, [f32; WIDTH]);
}

/// The portable test: `wide`'s lanes (SSE2 on x86-64, two instructions per eight lanes).
#[derive(Clone, Copy, Debug)]
pub struct Lanes;

impl ChildTest for Lanes {
    #[inline(always)]
    fn hit_children(self, ray: &BoxRay, node: &WideNode, t_max: f32) -> (u32, [f32; WIDTH]) {
        let (mask, near) = ray.hit_children(node, t_max);
        (mask, near.to_array())
    }
}

/// Asks for all of `node`'s cache lines: the children a ray enters are fetched together rather
/// than one miss after another as the traversal reaches them.
#[inline(always)]
fn prefetch(node: &WideNode) {
    // The four 64-byte lines: planes 0–1, 2–3, 4–5, then the child references.
    #[cfg(target_arch = "x86_64")]
    {
        safe_arch::prefetch_t0(&node.planes[0]);
        safe_arch::prefetch_t0(&node.planes[2]);
        safe_arch::prefetch_t0(&node.planes[4]);
        safe_arch::prefetch_t0(&node.first);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = node;
}

/// Visits the leaves of `bvh` whose boxes the ray enters before the current `t_max`, nearest
/// child first. `leaf(first, count, t_max)` tests a leaf's items, may shrink `t_max`, and returns
/// `true` to stop the traversal (any-hit queries). The box test runs in AVX2 where the CPU has
/// it ([`super::avx2`]: the same answers), else in the portable lanes.
#[inline(always)]
pub fn traverse(
    bvh: &WideBvh,
    ray: &BoxRay,
    t_max: &mut f32,
    leaf: impl FnMut(u32, u32, &mut f32) -> bool,
) {
    match super::avx2::Avx2::detect() {
        Some(avx2) => avx2.run(|| traverse_prefetching(bvh, ray, avx2, t_max, |_, _| {}, leaf)),
        None => traverse_prefetching(bvh, ray, Lanes, t_max, |_, _| {}, leaf),
    }
}

/// [`traverse`] with the box test `test`, calling `prefetch(first, count)` for each leaf the ray
/// enters that waits on the stack, so its items are fetched while the nearer children are tested.
#[inline(always)]
pub fn traverse_prefetching(
    bvh: &WideBvh,
    ray: &BoxRay,
    test: impl ChildTest,
    t_max: &mut f32,
    prefetch_leaf: impl Fn(u32, u32),
    mut leaf: impl FnMut(u32, u32, &mut f32) -> bool,
) {
    let Some((mut first, mut count)) = bvh.root else {
        return;
    };
    if !ray.hit1(&bvh.bounds, *t_max) {
        return;
    }
    if count > 0 {
        // The root is a leaf (one instance in a top level, a few triangles in a bottom level).
        leaf(first, count, t_max);
        return;
    }
    let mut stack = [(0u32, 0u32, 0.0f32); STACK];
    let mut spill: Vec<(u32, u32, f32)> = Vec::new();
    let mut sp = 0usize;
    loop {
        if count > 0 {
            if leaf(first, count, t_max) {
                return;
            }
        } else {
            let node = &bvh.nodes[first as usize];
            let (mask, near) = test.hit_children(ray, node, *t_max);
            if mask != 0 {
                if mask & (mask - 1) == 0 {
                    // One child: descend.
                    let i = mask.trailing_zeros() as usize;
                    first = node.first[i];
                    count = node.count[i];
                    continue;
                }
                // Several: sort by entry distance (farthest first), push all but the nearest.
                let mut hits = [(0.0f32, 0u32, 0u32); WIDTH];
                let mut n = 0;
                let mut bits = mask;
                while bits != 0 {
                    let i = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let e = (near[i], node.first[i], node.count[i]);
                    if e.2 == 0 {
                        prefetch(&bvh.nodes[e.1 as usize]);
                    } else {
                        prefetch_leaf(e.1, e.2);
                    }
                    let mut j = n;
                    while j > 0 && hits[j - 1].0 < e.0 {
                        hits[j] = hits[j - 1];
                        j -= 1;
                    }
                    hits[j] = e;
                    n += 1;
                }
                for &(t, f, c) in &hits[..n - 1] {
                    if sp < STACK {
                        stack[sp] = (f, c, t);
                        sp += 1;
                    } else {
                        spill.push((f, c, t));
                    }
                }
                (first, count) = (hits[n - 1].1, hits[n - 1].2);
                continue;
            }
        }
        // Pop the next subtree still in reach.
        loop {
            let (f, c, t_near) = if let Some(e) = spill.pop() {
                e
            } else if sp > 0 {
                sp -= 1;
                stack[sp]
            } else {
                return;
            };
            if t_near < *t_max {
                (first, count) = (f, c);
                break;
            }
        }
    }
}

impl WideBvh {
    /// Visits, in no particular order, the leaves whose boxes `enter` admits: `enter(bounds)`
    /// for the root's box and `enter_children(planes)` for a node's eight (bit `i` for child
    /// `i`, as [`WideNode::planes`] lays them out); `leaf(first, count)` returns `true` to stop.
    /// Returns `false` where `leaf` stopped the visit.
    pub fn visit(
        &self,
        enter: impl Fn(&Aabb) -> bool,
        mut enter_children: impl FnMut(&[f32x8; 6]) -> u32,
        mut leaf: impl FnMut(u32, u32) -> bool,
    ) -> bool {
        let Some(root) = self.root else {
            return true;
        };
        if !enter(&self.bounds) {
            return true;
        }
        let mut stack = [(0u32, 0u32); STACK * 2];
        let mut spill: Vec<(u32, u32)> = Vec::new();
        let mut sp = 0usize;
        let mut next = Some(root);
        while let Some((first, count)) = next {
            if count > 0 {
                if leaf(first, count) {
                    return false;
                }
            } else {
                let node = &self.nodes[first as usize];
                let mut bits = enter_children(&node.planes);
                while bits != 0 {
                    let i = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let e = (node.first[i], node.count[i]);
                    if sp < stack.len() {
                        stack[sp] = e;
                        sp += 1;
                    } else {
                        spill.push(e);
                    }
                }
            }
            next = spill.pop().or_else(|| {
                (sp > 0).then(|| {
                    sp -= 1;
                    stack[sp]
                })
            });
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn boxes(n: usize) -> Vec<Aabb> {
        let mut s = 7u32;
        let mut r = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s as f32 / u32::MAX as f32) * 10.0
        };
        (0..n)
            .map(|_| {
                let p = Vec3::new(r(), r(), r());
                Aabb::from_points([p, p + Vec3::splat(0.3)])
            })
            .collect()
    }

    /// Every item is in exactly one leaf, every child box encloses its subtree, and a node leaves a
    /// slot free only when it has nothing left to open.
    #[test]
    fn collapse_keeps_every_item_once_inside_its_boxes() {
        let b = boxes(5000);
        let bin = Bvh::build(&b);
        let wide = WideBvh::from_binary(&bin, |f, c| (f, c));
        let mut seen = vec![0u32; b.len()];
        let mut stack = vec![(wide.root.unwrap(), wide.bounds)];
        while let Some(((first, count), bound)) = stack.pop() {
            if count > 0 {
                for &p in &bin.indices[first as usize..(first + count) as usize] {
                    let pb = b[p as usize];
                    assert!(bound.min.cmple(pb.min).all() && bound.max.cmpge(pb.max).all());
                    seen[p as usize] += 1;
                }
                continue;
            }
            let node = &wide.nodes[first as usize];
            let used = (0..WIDTH)
                .filter(|&i| node.planes[0].to_array()[i] <= node.planes[3].to_array()[i])
                .count();
            let leaves = (0..used).filter(|&i| node.count[i] > 0).count();
            assert!(
                used == WIDTH || leaves == used,
                "a node has a free slot but did not open its interior child"
            );
            for i in 0..used {
                let cb = Aabb {
                    min: Vec3A::from_array([0, 1, 2].map(|a| node.planes[a].to_array()[i])),
                    max: Vec3A::from_array([3, 4, 5].map(|a| node.planes[a].to_array()[i])),
                };
                assert!(bound.min.cmple(cb.min).all() && bound.max.cmpge(cb.max).all());
                stack.push(((node.first[i], node.count[i]), cb));
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
        assert!(wide.node_count() < bin.pairs.len());
    }

    #[test]
    fn empty_slots_and_boxes_behind_the_ray_are_never_entered() {
        let ray = BoxRay::new(Vec3A::ZERO, Vec3A::new(1.0, 1e30, -1e30));
        let (mask, _) = ray.hit_children(&WideNode::empty(), f32::INFINITY);
        assert_eq!(mask, 0);
        let mut node = WideNode::empty();
        // In front along +x, behind, and in front but past t_max.
        node.set_box(
            0,
            Aabb::from_points([Vec3::new(2.0, -1.0, -1.0), Vec3::splat(3.0)]),
        );
        node.set_box(
            1,
            Aabb::from_points([Vec3::new(-3.0, -1.0, -1.0), Vec3::new(-2.0, 1.0, 1.0)]),
        );
        node.set_box(
            2,
            Aabb::from_points([Vec3::new(9.0, -1.0, -1.0), Vec3::splat(10.0)]),
        );
        let (mask, near) = ray.hit_children(&node, 5.0);
        assert_eq!(mask, 0b001);
        assert_eq!(near.to_array()[0], 2.0);
    }
}
