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
    /// of four queries, four bits a pass (see [`band_sums_v3`](super::avx2::band_sums_v3)).
    #[cfg(target_arch = "x86_64")]
    pub(super) masks: Vec<[u8; 8]>,
    /// For the AVX-512 lanes: the part of the band one pass of eight queries tests, as the
    /// band's indices (see [`band_sums_v4`](super::avx512::band_sums_v4)).
    #[cfg(target_arch = "x86_64")]
    pub(super) pass: Vec<u64>,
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
/// in scalar, by [`band_sums_v4`](super::avx512::band_sums_v4) on AVX-512 (which masks each sum's instruction itself, and
/// narrows each pass's band to its own queries), by [`band_sums_v3`](super::avx2::band_sums_v3) on AVX2.
pub(super) trait BandLanes: pulp::Simd {
    /// `op` for this instruction set.
    #[inline(always)]
    fn band_sums(op: BandSums<'_, Self>) {
        band_sums(op);
    }
}

impl BandLanes for pulp::Scalar {}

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
    /// each ([`band_sums`]): one AVX-512 register holds eight, an AVX2 register four. Only
    /// x86-64 chooses it; elsewhere the tests still run it on scalar lanes.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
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
    /// sums are cleared by `and` instead of blended (see [`band_sums_v3`](super::avx2::band_sums_v3)); the per-query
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
    pub(super) count: usize,
    pub(super) queries: &'a Lanes,
    /// How many lanes hold a query.
    pub(super) len: usize,
    pub(super) r2: f64,
    /// Where the sums go (in place: a block's are some 3 kB).
    pub(super) out: &'a mut LaneSums,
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
pub(super) fn pass_band<S: pulp::Simd>(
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
pub(super) fn lane_point<S: pulp::Simd>(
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
pub(super) fn store_lanes<S: pulp::Simd>(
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
