//! The wide box test in AVX2, chosen at run time: the one module of the renderer allowed
//! `unsafe`, for `std::arch` intrinsics.
//!
//! The portable test ([`super::wide_bvh::Lanes`]) runs eight lanes as two SSE halves, since the
//! binaries are built for baseline x86-64. On a CPU with AVX2, [`Avx2::detect`] returns a token and
//! [`Avx2::run`] runs a closure inside a function compiled for AVX2, so the traversal inlined
//! there tests all eight children with one instruction per step. The token is the proof the
//! unsafe calls need: it exists only where the CPU reported AVX2.
//!
//! The arithmetic is the portable test's, operation for operation and operand for operand (the
//! same `min`/`max` order, no fused multiply-add), so both answer identically; the tests check it.
#![allow(unsafe_code)]

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use super::wide_bvh::{BoxRay, ChildTest, ROBUST_FAR, WIDTH, WideNode};

/// Evidence that this CPU has AVX2.
#[derive(Clone, Copy, Debug)]
pub struct Avx2(());

impl Avx2 {
    /// The token, where the CPU has AVX2 (the answer is cached by `std`).
    #[inline(always)]
    pub fn detect() -> Option<Self> {
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            return Some(Avx2(()));
        }
        None
    }

    /// Runs `f` compiled for AVX2 (what it inlines is compiled so too).
    #[inline(always)]
    pub fn run<R>(self, f: impl FnOnce() -> R) -> R {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: the token exists only where the CPU has AVX2.
            unsafe { run_avx2(f) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        f()
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

impl ChildTest for Avx2 {
    /// The slab test of [`BoxRay`]'s portable `hit_children` in 256-bit registers. Not a
    /// `#[target_feature]` function itself, so that it inlines into the traversal that
    /// [`Avx2::run`] compiles for AVX2, and its intrinsics with it.
    #[inline(always)]
    fn hit_children(self, ray: &BoxRay, node: &WideNode, t_max: f32) -> (u32, [f32; WIDTH]) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the token exists only where the CPU has AVX2; every load and store reads or
        // writes eight contiguous `f32`s (an `f32x8` or `[f32; 8]`) and needs no alignment.
        unsafe {
            let (org, inv, near, far) = ray.lanes();
            let p = node.planes();
            let ld = |v: &wide::f32x8| _mm256_loadu_ps(v as *const wide::f32x8 as *const f32);
            let (o, i) = (
                [ld(&org[0]), ld(&org[1]), ld(&org[2])],
                [ld(&inv[0]), ld(&inv[1]), ld(&inv[2])],
            );
            let slab = |plane: usize, axis: usize| {
                _mm256_mul_ps(_mm256_sub_ps(ld(&p[plane]), o[axis]), i[axis])
            };
            let (n0, n1, n2) = (slab(near[0], 0), slab(near[1], 1), slab(near[2], 2));
            let (f0, f1, f2) = (slab(far[0], 0), slab(far[1], 1), slab(far[2], 2));
            let t_near = _mm256_max_ps(
                _mm256_max_ps(n0, n1),
                _mm256_max_ps(n2, _mm256_setzero_ps()),
            );
            let t_far = _mm256_mul_ps(
                _mm256_min_ps(_mm256_min_ps(f0, f1), f2),
                _mm256_set1_ps(ROBUST_FAR),
            );
            let enter = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LE_OQ>(t_near, t_far),
                _mm256_cmp_ps::<_CMP_LT_OQ>(t_near, _mm256_set1_ps(t_max)),
            );
            let mut out = [0.0f32; WIDTH];
            _mm256_storeu_ps(out.as_mut_ptr(), t_near);
            (_mm256_movemask_ps(enter) as u32, out)
        }
        #[cfg(not(target_arch = "x86_64"))]
        super::wide_bvh::Lanes.hit_children(ray, node, t_max)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::Vec3;

    use super::*;
    use crate::accel::Blas;
    use crate::accel::triangle::RayPrep;
    use crate::accel::wide_bvh::Lanes;

    /// Both box tests give the same answers on a whole tree's rays. The kernel's other tests go
    /// through the dispatch (AVX2 on most machines), so this is also what covers the portable
    /// path there.
    #[test]
    fn avx2_and_portable_tests_answer_identically() {
        let mut s = 11u32;
        let mut r = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        let mut points = Vec::new();
        for _ in 0..6000 {
            let c = Vec3::new(r(), r(), r());
            for _ in 0..3 {
                points.push((c + Vec3::new(r(), r(), r()) * 0.05).to_array());
            }
        }
        let tris: Vec<[u32; 3]> = (0..6000).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
        let blas = Arc::new(Blas::build(&points, &tris));
        let mut hits = 0;
        for k in 0..4000 {
            let o = Vec3::new(r(), r(), r()) * 1.5;
            // Axis-parallel rays too (reciprocals of ±0).
            let d = if k % 10 == 0 {
                Vec3::Y
            } else {
                Vec3::new(r(), r(), r()).normalize()
            };
            let prep = RayPrep::new(o, d);
            let (mut t0, mut t1) = (f32::INFINITY, f32::INFINITY);
            let portable = blas.intersect_with(Lanes, &prep, &mut t0);
            let dispatched = blas.intersect(&prep, &mut t1);
            assert_eq!(
                portable.map(|(h, p)| (h.t.to_bits(), p)),
                dispatched.map(|(h, p)| (h.t.to_bits(), p))
            );
            let t_max = r().abs() * 2.0;
            assert_eq!(
                blas.occluded_with(Lanes, &prep, t_max),
                blas.occluded(&prep, t_max)
            );
            hits += portable.is_some() as u32;
            if let Some(avx2) = Avx2::detect() {
                let mut t2 = f32::INFINITY;
                let explicit = avx2.run(|| blas.intersect_with(avx2, &prep, &mut t2));
                assert_eq!(t2.to_bits(), t0.to_bits());
                assert_eq!(explicit.map(|(_, p)| p), portable.map(|(_, p)| p));
            }
        }
        assert!(hits > 500, "{hits} hits");
    }
}
