//! The moment tree's AVX-512 kernels: the band's lanes eight queries at a time, each pass
//! narrowed to its own queries ([`band_sums_v4`]), and the gather of a block's crossed leaves
//! ([`Gather`] on [`pulp::x86::V4`]). Selected by [`crate::texture::kernel`]; the same members
//! and sums as the scalar path.

use super::*;

impl BandLanes for pulp::x86::V4 {
    #[inline(always)]
    fn band_sums(op: BandSums<'_, Self>) {
        band_sums_v4(op);
    }
}

/// The relative margin of [`band_sums_v4`]'s float64 bounds: far above their rounding (a few
/// 2⁻⁵³), far below any distance that matters.
const PASS_MARGIN: f64 = 1.0 / (1u64 << 40) as f64;

/// [`band_sums`] on AVX-512, with each pass's band narrowed to its own eight queries first.
///
/// A block's band (between r − ρ and r + ρ of the block's centre) is as wide as the block of
/// up to 32 queries; one pass's eight queries are a quarter of the block (a compact cluster,
/// see [`cut`]), about half as wide. So a pass first sorts the band once against its queries'
/// centre c₈ and radius ρ₈, eight points at a time in float64: a point within r − ρ₈ of c₈ is
/// in each of the pass's balls (its sums added once, a point a lane, and shifted to each
/// lane's query before the lanes start), one beyond r + ρ₈ in none, and only those between go
/// through the lanes' exact test. The bounds carry [`PASS_MARGIN`], so a point they settle
/// passes or fails the lanes' float64 test for certain: the members are the same, the sums
/// equal to their rounding. A pass whose queries are too spread for that (r − ρ₈ < r / 4)
/// takes the whole band, and a block of one pass is [`band_sums`] itself.
///
/// The points kept go to the lanes by their index in the band: one compress and store of
/// eight indices, where compressing the four coordinates would take four of each. A pass
/// typically keeps about half of its band and adds a sixth of it as sure, which is what
/// makes the narrowing pay (`cargo bench -p tactile-core --bench speed`).
#[inline(always)]
pub(super) fn band_sums_v4(op: BandSums<'_, pulp::x86::V4>) {
    use pulp::{Simd, b8, f64x8};
    if op.len <= 8 {
        band_sums(op);
        return;
    }
    let (v4, band, q) = (op.simd, op.band, op.queries);
    let (queries, r2, out) = (op.len.min(LANES), op.r2, op.out);
    let Band {
        xyz: [bx, by, bz],
        grey,
        pass,
        ..
    } = band;
    // (One length for every array, so that one bounds test covers each loop.)
    let room = [&**bx, by, bz, grey]
        .iter()
        .fold(pass.len(), |n, v| n.min(v.len()));
    debug_assert!(op.count + GATHER <= room, "the band was reserved too small");
    let count = op.count.min(room.saturating_sub(GATHER));
    let (bx, by, bz, grey) = (&bx[..room], &by[..room], &bz[..room], &grey[..room]);
    let pass = &mut pass[..room];
    let eight = pulp::cast::<[u64; 8], pulp::u64x8>([0, 1, 2, 3, 4, 5, 6, 7]);
    let zero = v4.splat_f64x8(0.0);
    let r2s = v4.splat_f64x8(r2);
    // 1.0 hidden from the compiler (see [`add_masked`]).
    let one = *std::hint::black_box(&v4.splat_f64x8(1.0));
    let radius = r2.sqrt();
    for start in (0..queries).step_by(8) {
        let real = start..(start + 8).min(queries);
        let c = box_centre(real.clone().map(|l| [0, 1, 2].map(|a| q.xyz[a][l])));
        let mut rho2 = 0.0f64;
        for l in real.clone() {
            let e = [0, 1, 2].map(|a| q.xyz[a][l] - c[a]);
            rho2 = rho2.max(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
        }
        // An upper bound of each query's exact distance to c₈.
        let rho = rho2.sqrt() * (1.0 + 1e-12);
        let lanes = start..start + 8;
        let qx = v4.partial_load_f64s(&q.xyz[0][lanes.clone()]);
        let qy = v4.partial_load_f64s(&q.xyz[1][lanes.clone()]);
        let qz = v4.partial_load_f64s(&q.xyz[2][lanes.clone()]);
        let inner = radius - rho;
        if inner < 0.25 * radius {
            let mut acc = VectorSums::splat(zero);
            let points = [&bx[..count], &by[..count], &bz[..count]];
            pass_band(v4, &mut acc, points, &grey[..count], [qx, qy, qz], r2s, one);
            store_lanes(v4, &acc, lanes, out);
            continue;
        }
        let sure_in = v4.splat_f64x8(inner * inner * (1.0 - PASS_MARGIN));
        let outer = radius + rho;
        let sure_out = v4.splat_f64x8(outer * outer * (1.0 + PASS_MARGIN));
        let (c0, c1, c2) = (
            v4.splat_f64x8(c[0]),
            v4.splat_f64x8(c[1]),
            v4.splat_f64x8(c[2]),
        );
        // The sure points' sums, a point a lane, about c₈.
        let mut acc = VectorSums::splat(zero);
        let mut kept = 0usize;
        for from in (0..count).step_by(GATHER) {
            let to = from + GATHER;
            let valid = if to <= count {
                0xff
            } else {
                (1u8 << (count - from)) - 1
            };
            // Eight points read even past the band's end (masked off), within its room.
            let x = pulp::cast::<[f64; 8], f64x8>(bx[from..to].try_into().unwrap_or([0.0; 8]));
            let y = pulp::cast::<[f64; 8], f64x8>(by[from..to].try_into().unwrap_or([0.0; 8]));
            let z = pulp::cast::<[f64; 8], f64x8>(bz[from..to].try_into().unwrap_or([0.0; 8]));
            let g = pulp::cast::<[f64; 8], f64x8>(grey[from..to].try_into().unwrap_or([0.0; 8]));
            let e0 = v4.sub_f64s(x, c0);
            let e1 = v4.sub_f64s(y, c1);
            let e2 = v4.sub_f64s(z, c2);
            let (s0, s1, s2) = (
                v4.mul_f64s(e0, e0),
                v4.mul_f64s(e1, e1),
                v4.mul_f64s(e2, e2),
            );
            let d2 = v4.add_f64s(v4.add_f64s(s0, s1), s2);
            let sure = v4.cmp_le_f64x8(d2, sure_in).0 & valid;
            let between = v4.cmp_le_f64x8(d2, sure_out).0 & valid & !sure;
            add_masked(v4, &mut acc, b8(sure), [e0, e1, e2], [s0, s1, s2], g, one);
            // `kept` ≤ `from`, so these eight are within the room too. (Each compress by a
            // call of `v4`, not through a closure, which would not be compiled for AVX-512.)
            if kept + GATHER <= room {
                let at = kept..kept + GATHER;
                let indices = v4.add_u64s(eight, v4.splat_u64s(from as u64));
                let packed = v4
                    .avx512f
                    ._mm512_maskz_compress_epi64(between, pulp::cast(indices));
                pass[at].copy_from_slice(&pulp::cast::<_, [u64; 8]>(packed));
                kept += between.count_ones() as usize;
            }
        }
        // The sure points' sums, about c₈, shifted to each lane's query (every offset d
        // becomes d + f, f = c₈ − q) as the lanes' starting sums.
        let sure = reduce_v4(v4, &acc);
        let n = v4.splat_f64x8(f64::from(sure.n));
        let d = [
            v4.splat_f64x8(sure.d[0]),
            v4.splat_f64x8(sure.d[1]),
            v4.splat_f64x8(sure.d[2]),
        ];
        let dd = sure.dd;
        let f = [
            v4.sub_f64s(c0, qx),
            v4.sub_f64s(c1, qy),
            v4.sub_f64s(c2, qz),
        ];
        let nf = [
            v4.mul_f64s(n, f[0]),
            v4.mul_f64s(n, f[1]),
            v4.mul_f64s(n, f[2]),
        ];
        let pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
        let mut moved = [zero; 6];
        for (k, &(a, b)) in pairs.iter().enumerate() {
            // dd + f_a d_b + f_b d_a + n f_a f_b
            let t = v4.mul_add_e_f64s(f[a], d[b], v4.splat_f64x8(dd[k]));
            let t = v4.mul_add_e_f64s(f[b], d[a], t);
            moved[k] = v4.mul_add_e_f64s(nf[a], f[b], t);
        }
        let mut sums = VectorSums {
            n,
            d: [
                v4.add_f64s(d[0], nf[0]),
                v4.add_f64s(d[1], nf[1]),
                v4.add_f64s(d[2], nf[2]),
            ],
            dd: moved,
            g: v4.splat_f64x8(sure.g),
            gg: v4.splat_f64x8(sure.gg),
        };
        let last = room.saturating_sub(1);
        for &i in &pass[..kept] {
            // (An index is below the band's length: the bound only spares the four tests.)
            let i = (i as usize).min(last);
            let point = [bx[i], by[i], bz[i], grey[i]];
            lane_point(v4, &mut sums, point, [qx, qy, qz], r2s, one);
        }
        store_lanes(v4, &sums, lanes, out);
    }
}

/// The gather on AVX-512: the distances in float64 against the float32 bounds, the band's
/// points packed by compress.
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

/// The sums of all eight lanes of `acc` (a point a lane) as one.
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
