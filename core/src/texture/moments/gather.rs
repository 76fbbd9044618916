//! A block's gather: its crossed leaves' points sorted into the sure points (summed once for
//! the block) and the band (copied out for the lanes), eight points at a time.

use super::*;

/// Copies the points of `from..` (tree order) whose bits are set to `out` and `out_grey` from
/// `count` on, the coordinates converted by `convert`, the grey values less `grey_origin`;
/// returns how many.
#[inline(always)]
pub(super) fn copy_points<T>(
    tree: (&[Vec<f32>; 3], &[f64]),
    bits: u64,
    from: usize,
    (out, out_grey): (&mut [Vec<T>; 3], &mut [f64]),
    count: usize,
    (convert, grey_origin): (impl Fn(f32) -> T, f64),
) -> usize {
    let n = bits.count_ones() as usize;
    let [ox, oy, oz] = out;
    let outputs = ox[count..count + n]
        .iter_mut()
        .zip(&mut oy[count..count + n])
        .zip(
            oz[count..count + n]
                .iter_mut()
                .zip(&mut out_grey[count..count + n]),
        );
    let mut bits = bits;
    for ((x, y), (z, g)) in outputs {
        let j = from + bits.trailing_zeros() as usize;
        bits &= bits - 1;
        *x = convert(tree.0[0][j]);
        *y = convert(tree.0[1][j]);
        *z = convert(tree.0[2][j]);
        *g = tree.1[j] - grey_origin;
    }
    n
}

/// The centre of the bounding box of `points` (at least one): the centre about which a block
/// or pass measures its radius ρ. For the bounds of radius r ± ρ, the smaller ρ the better: the
/// band's count grows with ρ. About the box's centre ρ is smaller than about the centroid,
/// which a cluster's denser side pulls away from its far points, so the bands hold a few per
/// cent fewer points.
#[inline(always)]
pub(super) fn box_centre(points: impl Iterator<Item = [f64; 3]>) -> [f64; 3] {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]))
}

/// Points gathered eight at a time by [`Gather`] (and the band's room beyond its points).
pub(super) const GATHER: usize = 8;

/// The tree's arrays that [`Gather`]'s two kernels read (each cut to one length, so
/// that one bounds test covers all four), and the band's four that they write.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn gather_slices<'a>(tree: &'a MomentTree, band: &'a mut Band) -> (Source<'a>, [&'a mut [f64]; 4]) {
    let [tx, ty, tz] = &tree.xyz;
    let points = tx.len().min(ty.len()).min(tz.len()).min(tree.grey.len());
    let source = Source {
        xyz: [&tx[..points], &ty[..points], &tz[..points]],
        grey: &tree.grey[..points],
    };
    let [bxs, bys, bzs] = &mut band.xyz;
    let room = bxs.len().min(bys.len()).min(bzs.len()).min(band.grey.len());
    let out = [
        &mut bxs[..room],
        &mut bys[..room],
        &mut bzs[..room],
        &mut band.grey[..room],
    ];
    (source, out)
}

/// The tree's points and grey values in tree order, as the gathers read them.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Source<'a> {
    xyz: [&'a [f32]; 3],
    grey: &'a [f64],
}

#[cfg(target_arch = "x86_64")]
impl Source<'_> {
    /// The eight points from `from` (of which the first `len` are wanted): read even past a
    /// leaf's end (the next leaf's, which the caller masks off), padded with zeros only at the
    /// end of the tree.
    #[inline(always)]
    fn eight(&self, from: usize, len: usize) -> ([[f32; 8]; 3], [f64; 8]) {
        let [tx, ty, tz] = self.xyz;
        if from + GATHER <= self.grey.len() {
            let to = from + GATHER;
            let eight = |v: &[f32]| v[from..to].try_into().unwrap_or([0.0; 8]);
            (
                [eight(tx), eight(ty), eight(tz)],
                self.grey[from..to].try_into().unwrap_or([0.0; 8]),
            )
        } else {
            let pad32 = |v: &[f32]| {
                let mut a = [0.0f32; GATHER];
                a[..len].copy_from_slice(&v[from..from + len]);
                a
            };
            let mut ga = [0.0f64; GATHER];
            ga[..len].copy_from_slice(&self.grey[from..from + len]);
            ([pad32(tx), pad32(ty), pad32(tz)], ga)
        }
    }
}

/// A block's pass over its group's crossed leaves with AVX-512 or AVX2, the same as the loop
/// of [`MomentTree::block_sums`] but eight points at a time: each point's distance to the
/// block's centre taken, the points sure to be in every ball added (masked) to the sure sums
/// and the band's points packed into the band (the leaves all inside the block's sphere
/// add their moments before). Returns the sure sums about the centre and the band's length.
#[cfg(target_arch = "x86_64")]
pub(super) struct Gather<'a, S> {
    /// The instruction set's token (`()` until [`Gather::on`] gives one).
    pub(super) simd: S,
    pub(super) tree: &'a MomentTree,
    /// The crossed leaves' point ranges to scan.
    pub(super) ranges: &'a [(u32, u32)],
    /// The block's centre (a float32 point, see [`MomentTree::block_sums`]) and its mean grey.
    pub(super) centre: ([f64; 3], f64),
    pub(super) bounds: Prefilter,
    pub(super) band: &'a mut Band,
}

#[cfg(target_arch = "x86_64")]
impl<'a> Gather<'a, ()> {
    /// The same gather, for the instruction set `simd`.
    pub(super) fn on<S>(self, simd: S) -> Gather<'a, S> {
        let Gather {
            tree,
            ranges,
            centre,
            bounds,
            band,
            ..
        } = self;
        Gather {
            simd,
            tree,
            ranges,
            centre,
            bounds,
            band,
        }
    }
}

/// The gather on AVX-512: the distances in float64 against the float32 bounds, the band's
/// points packed by compress.
#[cfg(target_arch = "x86_64")]
impl pulp::WithSimd for Gather<'_, pulp::x86::V4> {
    type Output = (Sums, usize);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> (Sums, usize) {
        use pulp::{Simd, b8, f32x8, f64x8};
        let v4 = self.simd;
        let (c, gm) = self.centre;
        let zero = v4.splat_f64x8(0.0);
        let cs = c.map(|v| v4.splat_f64x8(v));
        let gms = v4.splat_f64x8(gm);
        let sure_in = v4.splat_f64x8(f64::from(self.bounds.sure_in));
        let sure_out = v4.splat_f64x8(f64::from(self.bounds.sure_out));
        let mut acc = VectorSums::splat(zero);
        let one = *std::hint::black_box(&v4.splat_f64x8(1.0));
        let mut count = 0usize;
        let (source, [bxs, bys, bzs, bgs]) = gather_slices(self.tree, self.band);
        let room = bgs.len();
        for &(start, end) in self.ranges {
            let (start, end) = (start as usize, end as usize);
            for from in (start..end).step_by(GATHER) {
                let len = (end - from).min(GATHER);
                // The leaf's next `len` points and those after them (masked off by `valid`).
                let ([x, y, z], g) = source.eight(from, len);
                let (x, y, z, g): (f32x8, f32x8, f32x8, f64x8) =
                    (pulp::cast(x), pulp::cast(y), pulp::cast(z), pulp::cast(g));
                let (x, y, z) = (
                    v4.convert_f32x8_to_f64x8(x),
                    v4.convert_f32x8_to_f64x8(y),
                    v4.convert_f32x8_to_f64x8(z),
                );
                let valid = if len == GATHER {
                    0xff
                } else {
                    (1u8 << len) - 1
                };
                let e0 = v4.sub_f64s(x, cs[0]);
                let e1 = v4.sub_f64s(y, cs[1]);
                let e2 = v4.sub_f64s(z, cs[2]);
                let (x0, x1, x2) = (
                    v4.mul_f64s(e0, e0),
                    v4.mul_f64s(e1, e1),
                    v4.mul_f64s(e2, e2),
                );
                let d2 = v4.add_f64s(v4.add_f64s(x0, x1), x2);
                let sure = v4.cmp_le_f64x8(d2, sure_in).0 & valid;
                let between = v4.cmp_le_f64x8(d2, sure_out).0 & valid & !sure;
                // Both steps run whatever the masks (an empty one adds or stores nothing):
                // branches on them mispredict, which cost more (one thread, r = 0.05).
                let dg = v4.sub_f64s(g, gms);
                add_masked(v4, &mut acc, b8(sure), [e0, e1, e2], [x0, x1, x2], dg, one);
                let pack = |v: f64x8| -> [f64; 8] {
                    pulp::cast(v4.avx512f._mm512_maskz_compress_pd(between, pulp::cast(v)))
                };
                // The band has room for every candidate and [`GATHER`] more (see
                // `group_sums`), so these are always there.
                if count + GATHER <= room {
                    let to = count + GATHER;
                    bxs[count..to].copy_from_slice(&pack(x));
                    bys[count..to].copy_from_slice(&pack(y));
                    bzs[count..to].copy_from_slice(&pack(z));
                    bgs[count..to].copy_from_slice(&pack(dg));
                    count += between.count_ones() as usize;
                } else {
                    debug_assert!(false, "the band was reserved too small");
                }
            }
        }
        (reduce_v4(v4, &acc), count)
    }
}

/// For [`Gather`]: the permutation (of float32 lanes, two to a float64 lane) that moves the
/// float64 lanes a four-bit mask sets to the front, in order.
#[cfg(target_arch = "x86_64")]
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
#[cfg(target_arch = "x86_64")]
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

/// The sums of all eight lanes of `acc` (a point a lane) as one.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn reduce_v4(v4: pulp::x86::V4, acc: &VectorSums<pulp::f64x8>) -> Sums {
    use pulp::Simd;
    // (Each sum by a call of `v4`, not through a closure, which would not be compiled for
    // AVX-512.)
    let [d0, d1, d2] = acc.d;
    let [m0, m1, m2, m3, m4, m5] = acc.dd;
    Sums {
        // A count of points, exact in float64.
        n: v4.reduce_sum_f64s(acc.n) as u32,
        d: [
            v4.reduce_sum_f64s(d0),
            v4.reduce_sum_f64s(d1),
            v4.reduce_sum_f64s(d2),
        ],
        dd: [
            v4.reduce_sum_f64s(m0),
            v4.reduce_sum_f64s(m1),
            v4.reduce_sum_f64s(m2),
            v4.reduce_sum_f64s(m3),
            v4.reduce_sum_f64s(m4),
            v4.reduce_sum_f64s(m5),
        ],
        g: v4.reduce_sum_f64s(acc.g),
        gg: v4.reduce_sum_f64s(acc.gg),
    }
}
