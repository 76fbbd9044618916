//! The band's sums: each query's exact test and sums over a block's band points, in SIMD
//! lanes (AVX-512, AVX2) or query by query.

use super::*;

/// Points copied out of the tree, as structure of arrays: their coordinates in float64 for
/// [`BandKernel::Lanes`], in float32 for [`BandKernel::PerQuery`] (only one is written).
#[derive(Default)]
pub(super) struct Band {
    pub(super) xyz: [Vec<f64>; 3],
    pub(super) xyz32: [Vec<f32>; 3],
    /// Their grey values: for [`BandKernel::Lanes`] less the block's mean grey, so that a lane
    /// adds a point's δg and δg² as they are (one subtraction less a point and pass, 6 % of the
    /// features at r = 0.02 and 0.05); as they are for [`BandKernel::PerQuery`].
    pub(super) grey: Vec<f64>,
    /// For the AVX2 lanes: each point's membership in the balls of a block's eight passes
    /// of four queries, four bits a pass (see [`band_sums_v3`]).
    masks: Vec<[u8; 8]>,
    /// For the AVX-512 lanes: the part of the band one pass of eight queries tests, as the
    /// band's indices (see [`band_sums_v4`]).
    pass: Vec<u64>,
}

impl Band {
    /// Makes room for `len` points (written over by [`MomentTree::block_sums`]) in the
    /// coordinates `kernel` reads.
    pub(super) fn reserve(&mut self, len: usize, kernel: BandKernel) {
        if self.grey.len() < len {
            self.grey.resize(len, 0.0);
        }
        #[cfg(target_arch = "x86_64")]
        if matches!(kernel, BandKernel::Lanes(pulp::Arch::V3(_))) && self.masks.len() < len {
            self.masks.resize(len, [0; 8]);
        }
        #[cfg(target_arch = "x86_64")]
        if matches!(kernel, BandKernel::Lanes(pulp::Arch::V4(_))) && self.pass.len() < len {
            self.pass.resize(len, 0);
        }
        match kernel {
            BandKernel::Lanes(_) if self.xyz[0].len() < len => {
                for v in &mut self.xyz {
                    v.resize(len, 0.0);
                }
            }
            BandKernel::PerQuery if self.xyz32[0].len() < len => {
                for v in &mut self.xyz32 {
                    v.resize(len, 0.0);
                }
            }
            _ => {}
        }
    }
}

/// The twelve running sums of a vector of lanes — count, Σd, Σddᵀ, Σδg, Σδg² — for
/// [`band_sums`] (a query a lane) and [`Gather`] (a point a lane).
#[derive(Clone, Copy)]
pub(super) struct VectorSums<T> {
    pub(super) n: T,
    pub(super) d: [T; 3],
    pub(super) dd: [T; 6],
    pub(super) g: T,
    pub(super) gg: T,
}

impl<T: Copy> VectorSums<T> {
    pub(super) fn splat(zero: T) -> VectorSums<T> {
        VectorSums {
            n: zero,
            d: [zero; 3],
            dd: [zero; 6],
            g: zero,
            gg: zero,
        }
    }
}

/// Adds, in the lanes that `mask` sets, one offset `d` (whose squares are given) and grey
/// offset `dg` to `sums`; the other lanes keep their sums. The cross products and the grey
/// square are added by a fused multiply-add where the instruction set has one (AVX-512: one
/// masked instruction each, where a product and a masked add were two; one rounding instead
/// of two), by a product and an add elsewhere.
///
/// The count and the three offsets are added as `term × one + sum` by the same fused
/// instruction, `one` being 1.0 that the compiler cannot see (the caller passes it through
/// [`std::hint::black_box`]; seen, it would turn the product back into an add): the product is
/// exact, so the result is the add's, bit for bit, but it runs where products do. Cores that
/// add and multiply on separate pipes (AMD's Zen, two each) would otherwise wait on the adders:
/// the band's loop has more adds than products (`cargo bench -p tactile-core --bench speed`).
#[inline(always)]
pub(super) fn add_masked<S: pulp::Simd>(
    simd: S,
    sums: &mut VectorSums<S::f64s>,
    mask: S::m64s,
    d: [S::f64s; 3],
    squares: [S::f64s; 3],
    dg: S::f64s,
    one: S::f64s,
) {
    let add = |sum, term| simd.select_f64s(mask, simd.add_f64s(sum, term), sum);
    let mul_add = |sum, a, b| simd.select_f64s(mask, simd.mul_add_e_f64s(a, b, sum), sum);
    let fadd = |sum, term| mul_add(sum, term, one);
    sums.n = fadd(sums.n, one);
    sums.d = [
        fadd(sums.d[0], d[0]),
        fadd(sums.d[1], d[1]),
        fadd(sums.d[2], d[2]),
    ];
    sums.dd = [
        add(sums.dd[0], squares[0]),
        mul_add(sums.dd[1], d[0], d[1]),
        mul_add(sums.dd[2], d[0], d[2]),
        add(sums.dd[3], squares[1]),
        mul_add(sums.dd[4], d[1], d[2]),
        add(sums.dd[5], squares[2]),
    ];
    sums.g = add(sums.g, dg);
    sums.gg = mul_add(sums.gg, dg, dg);
}

/// How an instruction set passes a block's band through its query lanes: by [`band_sums`]
/// in scalar, by [`band_sums_v4`] on AVX-512 (which masks each sum's instruction itself, and
/// narrows each pass's band to its own queries), by [`band_sums_v3`] on AVX2.
pub(super) trait BandLanes: pulp::Simd {
    /// `op` for this instruction set.
    #[inline(always)]
    fn band_sums(op: BandSums<'_, Self>) {
        band_sums(op);
    }
}

impl BandLanes for pulp::Scalar {}

#[cfg(target_arch = "x86_64")]
impl BandLanes for pulp::x86::V4 {
    #[inline(always)]
    fn band_sums(op: BandSums<'_, Self>) {
        band_sums_v4(op);
    }
}

#[cfg(target_arch = "x86_64")]
impl BandLanes for pulp::x86::V3 {
    #[inline(always)]
    fn band_sums(op: BandSums<'_, Self>) {
        band_sums_v3(op);
    }
}

/// Lane masks of four lanes by their bits, for [`band_sums_v3`].
#[cfg(target_arch = "x86_64")]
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
#[cfg(target_arch = "x86_64")]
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
#[cfg(target_arch = "x86_64")]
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

/// The relative margin of [`band_sums_v4`]'s float64 bounds: far above their rounding (a few
/// 2⁻⁵³), far below any distance that matters.
#[cfg(target_arch = "x86_64")]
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
#[cfg(target_arch = "x86_64")]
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

/// The queries of one block, one per lane (float64 coordinates and grey values); lanes past
/// the block's queries are NaN, which no distance test passes.
pub(super) struct Lanes {
    pub(super) xyz: [[f64; LANES]; 3],
    pub(super) grey: [f64; LANES],
}

impl Lanes {
    pub(super) fn empty() -> Lanes {
        Lanes {
            xyz: [[f64::NAN; LANES]; 3],
            grey: [f64::NAN; LANES],
        }
    }
}

impl Default for Lanes {
    fn default() -> Lanes {
        Lanes::empty()
    }
}

/// [`Sums`] of every lane of a [`Lanes`], as structure of arrays (see [`band_sums`] for the
/// grey sums' origin).
#[derive(Clone, Copy, Default)]
pub(super) struct LaneSums {
    pub(super) n: [u32; LANES],
    pub(super) d: [[f64; LANES]; 3],
    pub(super) dd: [[f64; LANES]; 6],
    pub(super) g: [f64; LANES],
    pub(super) gg: [f64; LANES],
}

impl LaneSums {
    /// Lane `l`'s sums.
    pub(super) fn lane(&self, l: usize) -> Sums {
        Sums {
            n: self.n[l],
            d: self.d.each_ref().map(|v| v[l]),
            dd: self.dd.each_ref().map(|v| v[l]),
            g: self.g[l],
            gg: self.gg[l],
        }
    }
}

/// How a block's band is tested and summed: the same members either way, and the same sums to
/// their rounding (the blocks differ, so do the sure points' partial sums).
#[derive(Debug, Clone, Copy)]
pub(crate) enum BandKernel {
    /// Blocks of up to 32 queries, their band passed once per vector of them, a float64 lane
    /// each ([`band_sums`]): one AVX-512 register holds eight, an AVX2 register four.
    Lanes(pulp::Arch),
    /// One query at a time: a float32 pass into a bit mask, then the members' sums. For CPUs
    /// with neither AVX-512 nor AVX2 and FMA (and other architectures).
    PerQuery,
}

impl BandKernel {
    /// The most queries of a block (see [`MomentTree::block_sums`]).
    pub(super) fn block_len(self) -> u32 {
        match self {
            BandKernel::Lanes(_) => LANES as u32,
            BandKernel::PerQuery => BLOCK,
        }
    }

    /// The faster kernel for this CPU (detected at run time, or forced by `TACTILE_KERNEL`:
    /// see [`crate::texture::kernel`]): the lanes on AVX-512, and on AVX2 with FMA, where their
    /// sums are cleared by `and` instead of blended (see [`band_sums_v3`]); the per-query
    /// kernel elsewhere. The lanes are faster on both
    /// instruction sets (`cargo bench -p tactile-core --bench speed`).
    pub fn detect() -> BandKernel {
        #[cfg(target_arch = "x86_64")]
        {
            let arch = crate::texture::kernel::arch();
            if matches!(arch, pulp::Arch::V4(_) | pulp::Arch::V3(_)) {
                return BandKernel::Lanes(arch);
            }
        }
        BandKernel::PerQuery
    }
}

impl Default for BandKernel {
    fn default() -> BandKernel {
        BandKernel::detect()
    }
}

/// [`band_sums`] as an operation that [`pulp::Simd::vectorize`] compiles for the instruction
/// set `S` (see [`BandSums::run`]).
pub(super) struct BandSums<'a, S> {
    pub(super) simd: S,
    pub(super) band: &'a mut Band,
    count: usize,
    queries: &'a Lanes,
    /// How many lanes hold a query.
    len: usize,
    r2: f64,
    /// Where the sums go (in place: a block's are some 3 kB).
    out: &'a mut LaneSums,
}

impl<S: BandLanes> BandSums<'_, S> {
    /// [`band_sums`] compiled for `simd`'s instruction set.
    pub(super) fn run(
        simd: S,
        band: &mut Band,
        count: usize,
        queries: &Lanes,
        len: usize,
        r2: f64,
        out: &mut LaneSums,
    ) {
        let op = BandSums {
            simd,
            band,
            count,
            queries,
            len,
            r2,
            out,
        };
        simd.vectorize(op);
    }
}

impl<S: BandLanes> pulp::WithSimd for BandSums<'_, S> {
    type Output = ();

    #[inline(always)]
    fn with_simd<T: pulp::Simd>(self, _: T) {
        S::band_sums(self);
    }
}

/// The sums over the first `op.count` points of `op.band` that are in each query's ball,
/// point by point in the band's order — the float64 test `|p − q|² ≤ r²` and the additions of
/// [`add_bits`](super::query::add_bits) (the products fused, see [`add_masked`]) for each
/// query, but every band point tested and summed for several of the block's queries at once,
/// a lane each: one pass over the band per vector of lanes that holds a query (on AVX-512 one
/// pass of eight lanes for a block of up to eight queries, four for 25–32), so that the twelve
/// running sums of a pass stay in registers. A lane whose query's ball does not hold the point
/// keeps its sums as they were, so each lane's sums are bit for bit those of adding its members
/// only (in the band's order, with the same kernel). The offsets are about each query, the grey
/// sums about the block's mean grey (the band's, see [`Band::grey`]): the caller shifts those
/// to the query's. Into `op.out`'s first `op.len` lanes (the rest as they were, up to a whole
/// vector's worth).
#[inline(always)]
pub(super) fn band_sums<S: BandLanes>(op: BandSums<'_, S>) {
    let (simd, band, count, q) = (op.simd, &*op.band, op.count, op.queries);
    let (queries, r2, out) = (op.len, op.r2, op.out);
    let width = S::F64_LANES;
    let zero = simd.splat_f64s(0.0);
    let r2s = simd.splat_f64s(r2);
    // 1.0 hidden from the compiler (see [`add_masked`]).
    let one = *std::hint::black_box(&simd.splat_f64s(1.0));
    let [bx, by, bz] = &band.xyz;
    for start in (0..queries.min(LANES)).step_by(width) {
        let lanes = start..(start + width).min(LANES);
        let load = |v: &[f64; LANES]| simd.partial_load_f64s(&v[lanes.clone()]);
        let (qx, qy, qz) = (load(&q.xyz[0]), load(&q.xyz[1]), load(&q.xyz[2]));
        let mut acc = VectorSums::splat(zero);
        let points = [&bx[..count], &by[..count], &bz[..count]];
        pass_band(
            simd,
            &mut acc,
            points,
            &band.grey[..count],
            [qx, qy, qz],
            r2s,
            one,
        );
        store_lanes(simd, &acc, lanes, out);
    }
}

/// Adds each point of `xyz` and `grey` (grey values about the block's mean grey) to the
/// running sums of every lane whose query `q` has it in its ball: the exact float64 test
/// `|p − q|² ≤ r²` and the additions of [`add_masked`], in the points' order.
#[inline(always)]
fn pass_band<S: pulp::Simd>(
    simd: S,
    acc: &mut VectorSums<S::f64s>,
    xyz: [&[f64]; 3],
    grey: &[f64],
    q: [S::f64s; 3],
    r2s: S::f64s,
    one: S::f64s,
) {
    let points = xyz[0].iter().zip(xyz[1]).zip(xyz[2].iter().zip(grey));
    for ((&x, &y), (&z, &g)) in points {
        lane_point(simd, acc, [x, y, z, g], q, r2s, one);
    }
}

/// Adds one point (x, y, z and its grey value about the block's mean grey) to the running
/// sums of every lane whose query `q` has it in its ball (see [`pass_band`]).
#[inline(always)]
fn lane_point<S: pulp::Simd>(
    simd: S,
    acc: &mut VectorSums<S::f64s>,
    [x, y, z, g]: [f64; 4],
    [qx, qy, qz]: [S::f64s; 3],
    r2s: S::f64s,
    one: S::f64s,
) {
    let d0 = simd.sub_f64s(simd.splat_f64s(x), qx);
    let d1 = simd.sub_f64s(simd.splat_f64s(y), qy);
    let d2 = simd.sub_f64s(simd.splat_f64s(z), qz);
    // Already about the block's mean grey (see [`Band::grey`]).
    let dg = simd.splat_f64s(g);
    let (x0, x1, x2) = (
        simd.mul_f64s(d0, d0),
        simd.mul_f64s(d1, d1),
        simd.mul_f64s(d2, d2),
    );
    let dist2 = simd.add_f64s(simd.add_f64s(x0, x1), x2);
    let inside = simd.less_than_or_equal_f64s(dist2, r2s);
    add_masked(simd, acc, inside, [d0, d1, d2], [x0, x1, x2], dg, one);
}

/// Stores a vector of lanes' sums into lanes `lanes` of `out` (as many as fit).
#[inline(always)]
fn store_lanes<S: pulp::Simd>(
    simd: S,
    acc: &VectorSums<S::f64s>,
    lanes: std::ops::Range<usize>,
    out: &mut LaneSums,
) {
    let put = |to: &mut [f64; LANES], v| simd.partial_store_f64s(&mut to[lanes.clone()], v);
    let mut counts = [0.0; LANES];
    put(&mut counts, acc.n);
    for (to, &v) in out.d.iter_mut().zip(&acc.d) {
        put(to, v);
    }
    for (to, &v) in out.dd.iter_mut().zip(&acc.dd) {
        put(to, v);
    }
    put(&mut out.g, acc.g);
    put(&mut out.gg, acc.gg);
    // Counts of at most a band's length, exact in float64 (a lane without a query counts 0).
    for l in lanes {
        if let (Some(to), Some(&n)) = (out.n.get_mut(l), counts.get(l)) {
            *to = n as u32;
        }
    }
}
