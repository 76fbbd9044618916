//! The moment tree's AVX2 and FMA kernels: the band's lanes four queries at a time
//! ([`band_sums_v3`]) and the gather of a block's crossed leaves ([`Gather`] on
//! [`pulp::x86::V3`]). Selected by [`crate::texture::kernel`]; the same members and sums as
//! the scalar path.

use super::*;

impl BandLanes for pulp::x86::V3 {
    #[inline(always)]
    fn band_sums(op: BandSums<'_, Self>) {
        band_sums_v3(op);
    }
}

/// Lane masks of four lanes by their bits, for [`band_sums_v3`].
pub(super) const KEEP: [[u64; 4]; 16] = {
    let mut keep = [[0u64; 4]; 16];
    let mut bits = 0;
    while bits < 16 {
        let mut lane = 0;
        while lane < 4 {
            if bits >> lane & 1 == 1 {
                keep[bits][lane] = u64::MAX;
            }
            lane += 1;
        }
        bits += 1;
    }
    keep
};

/// [`band_sums`] on AVX2, which has no masked instructions and sixteen registers; the same
/// members, and each lane's sums bit for bit its members' sums in the band's order with every
/// product fused.
///
/// A select after each of the twelve sums would be a blend each (33 vector operations a point
/// and pass). Instead a point's offsets (and grey offset) are cleared outside the mask once by
/// an `and` and added unmasked, every product by a fused multiply-add of two cleared offsets
/// (the test keeps its own unfused squares): adding a zero, or a product with a zero factor,
/// leaves a sum as it was. Twelve sums, a point's three offsets and the test's two temporaries
/// need seventeen registers: in one loop the compiler spilled sums (a store and a load on a
/// sum's chain each point) and shuffled the others between registers, ~45 instructions a
/// point and pass where 28 do. So a pass of four queries adds only the count, the offsets and
/// their products (ten sums) and keeps each point's four membership bits; the grey sums of up
/// to four passes follow in one pass over the band, from those bits (eight sums, the passes'
/// chains side by side). The pass's query and r² are read through [`std::hint::black_box`],
/// so that the compiler takes them from memory at each use (loads fold into the subtractions
/// and the compare) instead of holding them in registers the sums need: with sixteen AVX2
/// registers, one loop of all twelve sums spills and is slower
/// (`cargo bench -p tactile-core --bench speed`).
#[inline(always)]
pub(super) fn band_sums_v3(op: BandSums<'_, pulp::x86::V3>) {
    use pulp::{Simd, f64x4};
    let (v3, band, count, q) = (op.simd, op.band, op.count, op.queries);
    let (queries, r2, out) = (op.len, op.r2, op.out);
    let zero = v3.splat_f64s(0.0);
    let r2s = v3.splat_f64s(r2);
    let Band {
        xyz: [bx, by, bz],
        grey,
        masks,
        ..
    } = band;
    debug_assert!(count <= masks.len().min(bx.len()).min(by.len()).min(bz.len()));
    // (One length for all four, so that one bounds check covers the loops.)
    let count = count
        .min(masks.len())
        .min(bx.len())
        .min(by.len())
        .min(bz.len());
    let masks = &mut masks[..count];
    let passes = queries.min(LANES).div_ceil(4);
    for pass in 0..passes {
        let lanes = 4 * pass..4 * pass + 4;
        let load =
            |v: &[f64; LANES]| -> [f64; 4] { pulp::cast(v3.partial_load_f64s(&v[lanes.clone()])) };
        let qs = [0, 1, 2].map(|a| load(&q.xyz[a]));
        let qs = [qs[0], qs[1], qs[2], pulp::cast(r2s)];
        // Read from memory at each use (see above).
        let qs = std::hint::black_box(&qs);
        let mut n = v3.splat_u64s(0);
        let mut d = [zero; 3];
        let mut dd = [zero; 6];
        let points = bx[..count]
            .iter()
            .zip(&by[..count])
            .zip(bz[..count].iter().zip(masks.iter_mut()));
        for ((&x, &y), (&z, mask)) in points {
            let qx: f64x4 = pulp::cast(qs[0]);
            let qy: f64x4 = pulp::cast(qs[1]);
            let qz: f64x4 = pulp::cast(qs[2]);
            let r2s: f64x4 = pulp::cast(qs[3]);
            let d0 = v3.sub_f64s(v3.splat_f64s(x), qx);
            let d1 = v3.sub_f64s(v3.splat_f64s(y), qy);
            let d2 = v3.sub_f64s(v3.splat_f64s(z), qz);
            let dist2 = v3.add_f64s(
                v3.add_f64s(v3.mul_f64s(d0, d0), v3.mul_f64s(d1, d1)),
                v3.mul_f64s(d2, d2),
            );
            let inside: f64x4 = pulp::cast(v3.less_than_or_equal_f64s(dist2, r2s));
            let m = [d0, d1, d2].map(|v| v3.and_f64s(v, inside));
            dd = [
                v3.mul_add_e_f64s(m[0], m[0], dd[0]),
                v3.mul_add_e_f64s(m[0], m[1], dd[1]),
                v3.mul_add_e_f64s(m[0], m[2], dd[2]),
                v3.mul_add_e_f64s(m[1], m[1], dd[3]),
                v3.mul_add_e_f64s(m[1], m[2], dd[4]),
                v3.mul_add_e_f64s(m[2], m[2], dd[5]),
            ];
            d = [
                v3.add_f64s(d[0], m[0]),
                v3.add_f64s(d[1], m[1]),
                v3.add_f64s(d[2], m[2]),
            ];
            // A member's mask is all ones, -1 as an integer.
            n = v3.sub_u64s(n, pulp::cast(inside));
            mask[pass] = v3.avx._mm256_movemask_pd(pulp::cast(inside)) as u8;
        }
        let put = |to: &mut [f64; LANES], v| v3.partial_store_f64s(&mut to[lanes.clone()], v);
        for (to, v) in out.d.iter_mut().zip(d) {
            put(to, v);
        }
        for (to, v) in out.dd.iter_mut().zip(dd) {
            put(to, v);
        }
        // Counts of at most a band's length.
        let counts: [u64; 4] = pulp::cast(n);
        for (to, n) in out.n[lanes].iter_mut().zip(counts) {
            *to = n as u32;
        }
    }
    let grey = &grey[..count];
    for first in (0..passes).step_by(4) {
        match passes - first {
            1 => grey_sums_v3::<1>(v3, grey, masks, first, out),
            2 => grey_sums_v3::<2>(v3, grey, masks, first, out),
            3 => grey_sums_v3::<3>(v3, grey, masks, first, out),
            _ => grey_sums_v3::<4>(v3, grey, masks, first, out),
        }
    }
}

/// The grey sums of passes `first..first + P` of [`band_sums_v3`], from their masks.
#[inline(always)]
fn grey_sums_v3<const P: usize>(
    v3: pulp::x86::V3,
    grey: &[f64],
    masks: &[[u8; 8]],
    first: usize,
    out: &mut LaneSums,
) {
    use pulp::{Simd, f64x4};
    let zero = v3.splat_f64s(0.0);
    let mut g = [zero; P];
    let mut gg = [zero; P];
    for (&gp, mask) in grey.iter().zip(masks) {
        let gp = v3.splat_f64s(gp);
        let bits = u64::from_le_bytes(*mask) >> (8 * first);
        for k in 0..P {
            let keep: f64x4 = pulp::cast(KEEP[(bits >> (8 * k)) as usize & 15]);
            let mg = v3.and_f64s(gp, keep);
            gg[k] = v3.mul_add_e_f64s(mg, mg, gg[k]);
            g[k] = v3.add_f64s(g[k], mg);
        }
    }
    for k in 0..P {
        let lanes = 4 * (first + k)..4 * (first + k) + 4;
        v3.partial_store_f64s(&mut out.g[lanes.clone()], g[k]);
        v3.partial_store_f64s(&mut out.gg[lanes], gg[k]);
    }
}

/// For [`Gather`]: the permutation (of float32 lanes, two to a float64 lane) that moves the
/// float64 lanes a four-bit mask sets to the front, in order.
const COMPRESS4: [[u32; 8]; 16] = {
    let mut table = [[0u32; 8]; 16];
    let mut bits = 0;
    while bits < 16 {
        let mut to = 0;
        let mut lane = 0;
        while lane < 4 {
            if bits >> lane & 1 == 1 {
                table[bits][2 * to] = 2 * lane as u32;
                table[bits][2 * to + 1] = 2 * lane as u32 + 1;
                to += 1;
            }
            lane += 1;
        }
        bits += 1;
    }
    table
};

/// The gather on AVX2: the same pass over a block's crossed leaves, eight points at a time.
/// Each point's distance to the block's centre is taken in float32 exactly as the scalar
/// loop takes it ([`sure_and_maybe`]: the same points are sure and in the band); the sure
/// points' sums are added four at a time in float64 (masked by `and`, as in
/// [`band_sums_v3`]), and the band's points are moved to the front of each half by one
/// permutation a vector (AVX2 has no compress) and stored four at a time.
///
/// One point at a time, the scalar loop spends about twenty instructions a band point on bit
/// masks, single sums and copies, and reloads the tree's arrays around each store; this gives
/// the same results bit for bit, faster (`cargo bench -p tactile-core --bench speed`).
impl pulp::WithSimd for Gather<'_, pulp::x86::V3> {
    type Output = (Sums, usize);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> (Sums, usize) {
        use core::arch::x86_64::{__m256, __m256d, __m256i};
        let v3 = self.simd;
        let (avx, avx2, fma) = (v3.avx, v3.avx2, v3.fma);
        let (c, gm) = self.centre;
        // The centre is a float32 point: this is it exactly.
        let c32 = c.map(|v| v as f32);
        let cs: [__m256d; 3] = c.map(|v| avx._mm256_set1_pd(v));
        let c32s: [__m256; 3] = c32.map(|v| avx._mm256_set1_ps(v));
        let gms = avx._mm256_set1_pd(gm);
        let sure_in = avx._mm256_set1_ps(self.bounds.sure_in);
        let sure_out = avx._mm256_set1_ps(self.bounds.sure_out);
        let zero = avx._mm256_setzero_pd();
        let mut n: __m256i = avx._mm256_setzero_si256();
        let mut d = [zero; 3];
        let mut dd = [zero; 6];
        let (mut g, mut gg) = (zero, zero);
        let mut count = 0usize;
        let (source, [bxs, bys, bzs, bgs]) = gather_slices(self.tree, self.band);
        let room = bgs.len();
        for &(start, end) in self.ranges {
            let (start, end) = (start as usize, end as usize);
            for from in (start..end).step_by(GATHER) {
                let len = (end - from).min(GATHER);
                // The leaf's next `len` points and those after them (masked off by `valid`).
                let (xyz, gs) = source.eight(from, len);
                let [x, y, z]: [__m256; 3] = xyz.map(pulp::cast);
                let valid = if len == GATHER {
                    0xff
                } else {
                    (1u32 << len) - 1
                };
                // float32 distances as [`sure_and_maybe`] takes them (unfused, in its order).
                let e32 = [
                    avx._mm256_sub_ps(x, c32s[0]),
                    avx._mm256_sub_ps(y, c32s[1]),
                    avx._mm256_sub_ps(z, c32s[2]),
                ];
                let d2 = avx._mm256_add_ps(
                    avx._mm256_add_ps(
                        avx._mm256_mul_ps(e32[0], e32[0]),
                        avx._mm256_mul_ps(e32[1], e32[1]),
                    ),
                    avx._mm256_mul_ps(e32[2], e32[2]),
                );
                // (18: less than or equal, ordered, quiet.)
                let sure =
                    avx._mm256_movemask_ps(avx._mm256_cmp_ps::<18>(d2, sure_in)) as u32 & valid;
                let maybe =
                    avx._mm256_movemask_ps(avx._mm256_cmp_ps::<18>(d2, sure_out)) as u32 & valid;
                let between = maybe & !sure;
                for half in 0..2 {
                    let wide = |v: __m256| -> __m256d {
                        if half == 0 {
                            avx._mm256_cvtps_pd(avx._mm256_castps256_ps128(v))
                        } else {
                            avx._mm256_cvtps_pd(avx._mm256_extractf128_ps::<1>(v))
                        }
                    };
                    let (px, py, pz) = (wide(x), wide(y), wide(z));
                    let gh: [f64; 4] = [0, 1, 2, 3].map(|k| gs[4 * half + k]);
                    let dg = avx._mm256_sub_pd(pulp::cast(gh), gms);
                    let e = [
                        avx._mm256_sub_pd(px, cs[0]),
                        avx._mm256_sub_pd(py, cs[1]),
                        avx._mm256_sub_pd(pz, cs[2]),
                    ];
                    // Both steps run whatever the masks (branches on them mispredict).
                    let keep: __m256d = pulp::cast(KEEP[(sure >> (4 * half)) as usize & 15]);
                    let m = e.map(|v| avx._mm256_and_pd(v, keep));
                    let mg = avx._mm256_and_pd(dg, keep);
                    dd = [
                        fma._mm256_fmadd_pd(m[0], m[0], dd[0]),
                        fma._mm256_fmadd_pd(m[0], m[1], dd[1]),
                        fma._mm256_fmadd_pd(m[0], m[2], dd[2]),
                        fma._mm256_fmadd_pd(m[1], m[1], dd[3]),
                        fma._mm256_fmadd_pd(m[1], m[2], dd[4]),
                        fma._mm256_fmadd_pd(m[2], m[2], dd[5]),
                    ];
                    d = [0, 1, 2].map(|a| avx._mm256_add_pd(d[a], m[a]));
                    g = avx._mm256_add_pd(g, mg);
                    gg = fma._mm256_fmadd_pd(mg, mg, gg);
                    // A sure lane's mask is all ones, -1 as an integer.
                    n = avx2._mm256_sub_epi64(n, pulp::cast(keep));
                    let moved = (between >> (4 * half)) as usize & 15;
                    let order: __m256i = pulp::cast(COMPRESS4[moved]);
                    let pack = |v: __m256d| -> [f64; 4] {
                        pulp::cast(avx2._mm256_permutevar8x32_ps(pulp::cast(v), order))
                    };
                    // The band has room for every candidate and [`GATHER`] more (see
                    // `group_sums`), so these are always there.
                    if count + 4 <= room {
                        let to = count + 4;
                        bxs[count..to].copy_from_slice(&pack(px));
                        bys[count..to].copy_from_slice(&pack(py));
                        bzs[count..to].copy_from_slice(&pack(pz));
                        bgs[count..to].copy_from_slice(&pack(dg));
                        count += moved.count_ones() as usize;
                    } else {
                        debug_assert!(false, "the band was reserved too small");
                    }
                }
            }
        }
        let sum = |v: __m256d| -> f64 {
            let l: [f64; 4] = pulp::cast(v);
            (l[0] + l[1]) + (l[2] + l[3])
        };
        let counts: [u64; 4] = pulp::cast(n);
        let sums = Sums {
            // Counts of at most a band's length.
            n: counts.iter().sum::<u64>() as u32,
            d: d.map(sum),
            dd: dd.map(sum),
            g: sum(g),
            gg: sum(gg),
        };
        (sums, count)
    }
}
