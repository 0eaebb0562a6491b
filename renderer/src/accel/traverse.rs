//! The traversal loop of the binary BVH, for closest-hit and any-hit queries of structures that
//! traverse the binary tree directly (the two levels of [`super::Accel`] use the wide tree).

use glam::Vec3A;

use super::bvh::{Bvh, Node};

/// Visits the leaves of `bvh` whose boxes the ray enters before the current `t_max`, nearest
/// child first. `leaf(first, count, t_max)` tests a leaf, may shrink `t_max`, and returns `true`
/// to stop the traversal (any-hit queries).
#[inline(always)]
pub fn traverse(
    bvh: &Bvh,
    org: Vec3A,
    inv_dir: Vec3A,
    t_max: &mut f32,
    mut leaf: impl FnMut(u32, u32, &mut f32) -> bool,
) {
    let Some(root) = &bvh.root else {
        return;
    };
    if root.hit(org, inv_dir, *t_max).is_none() {
        return;
    }
    // Each entry keeps the distance at which the ray enters its box, so a subtree that a closer
    // hit has since ruled out is dropped without testing its box again.
    let mut stack: [(&Node, f32); 64] = [(root, 0.0); 64];
    let mut sp = 0usize;
    let mut node = root;
    loop {
        if node.is_leaf() {
            if leaf(node.first, node.count, t_max) {
                return;
            }
        } else {
            let [l, r] = &bvh.pairs[node.first as usize].0;
            let hl = l.hit(org, inv_dir, *t_max);
            let hr = r.hit(org, inv_dir, *t_max);
            match (hl, hr) {
                (Some(a), Some(b)) => {
                    let (near, far, t_far) = if a <= b { (l, r, b) } else { (r, l, a) };
                    stack[sp] = (far, t_far);
                    sp += 1;
                    node = near;
                    continue;
                }
                (Some(_), None) => {
                    node = l;
                    continue;
                }
                (None, Some(_)) => {
                    node = r;
                    continue;
                }
                (None, None) => {}
            }
        }
        // Pop the next subtree still in reach.
        loop {
            if sp == 0 {
                return;
            }
            sp -= 1;
            let (n, t_near) = stack[sp];
            if t_near < *t_max {
                node = n;
                break;
            }
        }
    }
}
