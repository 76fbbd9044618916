//! Radius-ball sums through a KD tree whose nodes carry their points' moments.
//!
//! Everything a point's features need is a sum over its ball: the count, Σd, Σddᵀ (d = p − q),
//! Σδg and Σδg² (δg = g − g_q). A node whose bounding box lies entirely inside the ball adds its
//! precomputed moments — count, centroid c, Σ(p−c)(p−c)ᵀ, mean grey and Σ(g−ḡ)², all in f64 —
//! shifted exactly to the query (Σddᵀ = M₂ + n·e·eᵀ with e = c − q); a node entirely outside is
//! skipped; only leaves that cross the sphere are visited point by point, with the same float64
//! test `|p − q|² ≤ r²` as before. Cost then grows with the ball's surface, not its volume,
//! which is what makes the paper's large radii cheap.
//!
//! Queries go in tree order, a group of nearby points (one small node) at a time, and share one
//! descent: a node that every point of the group's box reaches entirely is summed once for the
//! whole group, a node none reaches is dropped once, and only the leaves left over remain.
//! Those are then sorted once per block of nearby queries (a leaf's points are ordered into
//! compact blocks of eight when the tree is built, nodes and blocks cut at multiples of eight
//! points, see [`cut`]): with the block's centre c and radius ρ, a
//! point within r − ρ of c is in every query's ball and one beyond r + ρ in none (triangle
//! inequality), so the first are summed once for the block and only the band between is
//! tested for each query. On a CPU with AVX-512 blocks have up to 32 queries, their crossed
//! leaves are sorted eight points at a time ([`Gather`]: masked sums of the sure points,
//! the band packed by compress), and the band is passed once per eight of the queries, a
//! float64 lane each (the exact test and the masked sums of eight queries in one register
//! each, [`band_sums`]), each pass first narrowed to its own queries ([`band_sums_v4`]); with
//! AVX2 and FMA the same blocks sort their leaves eight points at a time too ([`Gather`]),
//! pass the band once per four queries ([`band_sums_v3`]), and the whole of a group's work
//! is compiled for AVX2 ([`MomentTree::group_sums`]); with neither, blocks have up to eight and
//! the band is taken query by query, in one branch-free pass into a bit mask settled four
//! points at a time in float32 wherever that is certain, and in float64 for the rare point
//! within 2⁻²⁰ of the sphere (see [`Prefilter`]), then the members summed. All find the same
//! members (see [`BandKernel`]). A block as wide as the ball or wider (small radii, sparse
//! regions) has no sure points, and its band is everything within r + ρ. Only where float32
//! cannot hold the bounds (radii or clouds beyond 10¹⁵) do the queries test each crossed leaf
//! by its box and scan it in float64, summing only the smaller side: the members, or the
//! non-members taken off the leaf's moments.
//!
//! Membership is exact: a box is "inside" when its farthest corner passes the same float64
//! test, and since rounding is monotone (x ≤ y ⇒ fl(x) ≤ fl(y)), every point in it passes too
//! (likewise "outside" with the nearest corner; likewise for a group's box against a node's).
//! The float32 shortcuts (box verdicts, the band's bounds, the mask) decide only with margins
//! that cover their rounding, and leave every other case to the float64 test.
//! Only the sums' rounding differs from point-by-point accumulation (relative 1e-15).

use rayon::prelude::*;

/// Sums over a ball, relative to the query point and its grey value.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Sums {
    pub n: u32,
    pub d: [f64; 3],
    pub dd: [f64; 6],
    pub g: f64,
    pub gg: f64,
}

impl Sums {
    /// Adds a node's moments, taken relative to `origin` and grey `g0`.
    #[inline]
    fn add_moments(&mut self, m: &Moments, origin: [f64; 3], g0: f64) {
        let n = f64::from(m.n);
        let e = [m.c[0] - origin[0], m.c[1] - origin[1], m.c[2] - origin[2]];
        let dg = m.g_mean - g0;
        self.n += m.n;
        self.d[0] += n * e[0];
        self.d[1] += n * e[1];
        self.d[2] += n * e[2];
        self.dd[0] += m.m2[0] + n * e[0] * e[0];
        self.dd[1] += m.m2[1] + n * e[0] * e[1];
        self.dd[2] += m.m2[2] + n * e[0] * e[2];
        self.dd[3] += m.m2[3] + n * e[1] * e[1];
        self.dd[4] += m.m2[4] + n * e[1] * e[2];
        self.dd[5] += m.m2[5] + n * e[2] * e[2];
        self.g += n * dg;
        self.gg += m.g2 + n * dg * dg;
    }

    /// The same sums taken about a point `e` further and a grey `eg` further: every offset d
    /// becomes d + e and every δg becomes δg + eg.
    #[inline]
    fn shifted(&self, e: [f64; 3], eg: f64) -> Sums {
        let n = f64::from(self.n);
        let d = self.d;
        let mut shifted = Sums {
            n: self.n,
            d: [d[0] + n * e[0], d[1] + n * e[1], d[2] + n * e[2]],
            dd: [
                self.dd[0] + 2.0 * e[0] * d[0] + n * e[0] * e[0],
                self.dd[1] + e[0] * d[1] + e[1] * d[0] + n * e[0] * e[1],
                self.dd[2] + e[0] * d[2] + e[2] * d[0] + n * e[0] * e[2],
                self.dd[3] + 2.0 * e[1] * d[1] + n * e[1] * e[1],
                self.dd[4] + e[1] * d[2] + e[2] * d[1] + n * e[1] * e[2],
                self.dd[5] + 2.0 * e[2] * d[2] + n * e[2] * e[2],
            ],
            g: self.g,
            gg: self.gg,
        };
        shifted.shift_grey(eg);
        shifted
    }

    /// Takes the grey sums a grey `eg` further (every δg becomes δg + eg), the offsets' as they
    /// are.
    #[inline]
    fn shift_grey(&mut self, eg: f64) {
        let n = f64::from(self.n);
        self.gg = self.gg + 2.0 * eg * self.g + n * eg * eg;
        self.g += n * eg;
    }

    /// Adds other sums about the same query.
    #[inline]
    fn add(&mut self, o: &Sums) {
        self.n += o.n;
        for a in 0..3 {
            self.d[a] += o.d[a];
        }
        for a in 0..6 {
            self.dd[a] += o.dd[a];
        }
        self.g += o.g;
        self.gg += o.gg;
    }

    /// Takes off sums of points already counted (a subset of what was added).
    #[inline]
    fn subtract(&mut self, o: &Sums) {
        self.n -= o.n;
        for a in 0..3 {
            self.d[a] -= o.d[a];
        }
        for a in 0..6 {
            self.dd[a] -= o.dd[a];
        }
        self.g -= o.g;
        self.gg -= o.gg;
    }

    #[inline]
    fn add_point(&mut self, d: [f64; 3], dg: f64) {
        self.n += 1;
        self.d[0] += d[0];
        self.d[1] += d[1];
        self.d[2] += d[2];
        self.dd[0] += d[0] * d[0];
        self.dd[1] += d[0] * d[1];
        self.dd[2] += d[0] * d[2];
        self.dd[3] += d[1] * d[1];
        self.dd[4] += d[1] * d[2];
        self.dd[5] += d[2] * d[2];
        self.g += dg;
        self.gg += dg * dg;
    }
}

/// A node's moments about its own centroid.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    n: u32,
    c: [f64; 3],
    m2: [f64; 6],
    g_mean: f64,
    g2: f64,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f32; 3],
    hi: [f32; 3],
    /// Points `start..end` of the permuted arrays.
    start: u32,
    end: u32,
    /// Children (`u32::MAX` for a leaf).
    left: u32,
    right: u32,
    moments: Moments,
}

/// The tree: points permuted into node order (coordinates as structure of arrays), their grey
/// values and cloud indices, the nodes.
pub(crate) struct MomentTree {
    xyz: [Vec<f32>; 3],
    grey: Vec<f64>,
    /// `order[k]`: the cloud index of the k-th point in tree order.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

/// A run of nearby queries that share one descent: the points of one node, in tree order.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Group {
    node: u32,
    /// Number of points in the group.
    pub len: u32,
}

/// A leaf that crosses the sphere of some query of a group (its box is in
/// [`Scratch::boxes`], at the same position).
#[derive(Debug, Clone, Copy)]
struct Crossed {
    node: u32,
    /// The leaf's points `start..end` (tree order), kept here so that a scan of members
    /// reads no node.
    start: u32,
    end: u32,
    /// The leaf's extent is within twice the radius (see [`MomentTree::scan`]).
    compact: bool,
}

/// Per-thread buffers of [`MomentTree::group_sums`].
#[derive(Default)]
pub(crate) struct Scratch {
    stack: Vec<u32>,
    crossed: Vec<Crossed>,
    /// The crossed leaves' float32 boxes as structure of arrays (`lo` x, y, z, `hi` x, y, z),
    /// so that a block's tests against all of them run four at a time.
    boxes: [Vec<f32>; 6],
    /// One block's verdict per crossed leaf (see [`classify_leaves`]).
    verdicts: Vec<u8>,
    /// A block's crossed leaves to scan, as point ranges (see [`Gather`]).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    ranges: Vec<(u32, u32)>,
    /// The group's blocks (see [`split_blocks`]).
    blocks: Vec<(u32, u32)>,
    /// One block's band points (see [`MomentTree::block_sums`]).
    band: Band,
    /// One block's queries and their sums over the band, as lanes (see [`band_sums`]).
    lanes: Box<(Lanes, LaneSums)>,
    /// How the band is summed.
    pub kernel: BandKernel,
    /// Blocks done by their band, and by their leaves (for the tests).
    #[cfg(test)]
    paths: [usize; 2],
    /// Of the blocks done by their band, those as wide as the ball (for the tests).
    #[cfg(test)]
    wide: usize,
}

/// Points copied out of the tree, as structure of arrays: their coordinates in float64 for
/// [`BandKernel::Lanes`], in float32 for [`BandKernel::PerQuery`] (only one is written).
#[derive(Default)]
struct Band {
    xyz: [Vec<f64>; 3],
    xyz32: [Vec<f32>; 3],
    /// Their grey values: for [`BandKernel::Lanes`] less the block's mean grey, so that a lane
    /// adds a point's δg and δg² as they are (one subtraction less a point and pass, 6 % of the
    /// features at r = 0.02 and 0.05); as they are for [`BandKernel::PerQuery`].
    grey: Vec<f64>,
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
    fn reserve(&mut self, len: usize, kernel: BandKernel) {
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

/// Copies the points of `from..` (tree order) whose bits are set to `out` and `out_grey` from
/// `count` on, the coordinates converted by `convert`, the grey values less `grey_origin`;
/// returns how many.
#[inline(always)]
fn copy_points<T>(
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

/// The twelve running sums of a vector of lanes — count, Σd, Σddᵀ, Σδg, Σδg² — for
/// [`band_sums`] (a query a lane) and [`Gather`] (a point a lane).
#[derive(Clone, Copy)]
struct VectorSums<T> {
    n: T,
    d: [T; 3],
    dd: [T; 6],
    g: T,
    gg: T,
}

impl<T: Copy> VectorSums<T> {
    fn splat(zero: T) -> VectorSums<T> {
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
/// exact, so the result is the add's, bit for bit, but it runs where products do. AMD's Zen
/// cores add and multiply on separate pipes, two each; a point and pass of the band's loop had
/// thirteen adds and subtractions (the offsets, the distance, eight masked sums) to seven
/// products and fused adds, and waited on the adders (now nine to eleven). Interleaved A/B,
/// two threads, cup0226_raw, tree and features, best of 15 processes × 8 runs, on an AMD EPYC
/// Zen 5: r = 0.02 26.5 → 24.7 ms, r = 0.05 43.6 → 40.4 ms (medians 4 % better); labelled
/// PLYs byte-identical. Moving a fifth add (a square) as well was no better.
#[inline(always)]
fn add_masked<S: pulp::Simd>(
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
trait BandLanes: pulp::Simd {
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
const KEEP: [[u64; 4]; 16] = {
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
/// and the compare) instead of holding them in registers the sums need. On an AMD EPYC (Zen
/// 3), two threads, cup0226_raw, tree and features: r = 0.02 52.2 → 45.0 ms, r = 0.05
/// 102.5 → 89.1 ms against the one loop of twelve sums.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn band_sums_v3(op: BandSums<'_, pulp::x86::V3>) {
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
/// The points kept go to the lanes by their index in the band (one compress and store of
/// eight indices where the four coordinates were four of each). On cup0226_raw at r = 0.02
/// a pass keeps 181 of its band's 332 points and adds 53 as sure (of 777 at r = 0.05: 414
/// and 160). Interleaved A/B against the whole band in every pass, two threads, tree and
/// features, on an AMD EPYC Zen 5: r = 0.02 19.7 → 18.7 ms, r = 0.05 34.2 → 31.3 ms, cup_1
/// 1.71 → 1.65 ms, r = 0.01 within noise (−1 %); labelled PLYs with the same counts, labels
/// and float32 normals and variances. (Session 20's version, which compressed the kept
/// points' coordinates and took the squares through a closure — probably not built for
/// AVX-512 — was slower than the whole band; with the coordinates compressed and no closure,
/// r = 0.02 gained 3 %, with indices 6 %.)
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn band_sums_v4(op: BandSums<'_, pulp::x86::V4>) {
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

/// The centre of the bounding box of `points` (at least one): the centre about which a block
/// or pass measures its radius ρ. For the bounds of radius r ± ρ, the smaller ρ the better: the
/// band's count grows with ρ. About the box's centre ρ is smaller than about the centroid,
/// which a cluster's denser side pulls away from its far points: on cup0226_raw the passes of
/// eight queries have ρ 5.61 mm on average against 6.07 (their smallest enclosing spheres
/// ~5.4), and at r = 0.02 the blocks' bands hold 6.50 M points against 6.68 M, the passes'
/// lanes test 3.38 M against 3.48 M (−2.8 %; r = 0.05 −3.0 %, r = 0.01 −1.3 %). Labelled
/// PLYs byte-identical on six seed clouds at r = 0.01, 0.02, 0.05; the time saved (~1 %) is
/// below what these machines can show (AVX2, counted by cachegrind: 1.8 % fewer
/// instructions).
#[inline(always)]
fn box_centre(points: impl Iterator<Item = [f64; 3]>) -> [f64; 3] {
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
const GATHER: usize = 8;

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
struct Gather<'a, S> {
    /// The instruction set's token (`()` until [`Gather::on`] gives one).
    simd: S,
    tree: &'a MomentTree,
    /// The crossed leaves' point ranges to scan.
    ranges: &'a [(u32, u32)],
    /// The block's centre (a float32 point, see [`MomentTree::block_sums`]) and its mean grey.
    centre: ([f64; 3], f64),
    bounds: Prefilter,
    band: &'a mut Band,
}

#[cfg(target_arch = "x86_64")]
impl<'a> Gather<'a, ()> {
    /// The same gather, for the instruction set `simd`.
    fn on<S>(self, simd: S) -> Gather<'a, S> {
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
/// It replaced the scalar loop's bit masks, sums of the sure points one by one and copies of
/// the band's points one by one (~22 instructions a band point, the tree's arrays reloaded
/// around each store: ~6 % of one thread's samples at r = 0.02). Interleaved A/B on an AMD
/// EPYC Zen 3, two threads, cup0226_raw, tree and features, medians of the best of 15 runs
/// (eight rounds at r = 0.02, six at 0.05, four at 0.01): r = 0.02 64.3 → 57.4 ms, r = 0.05
/// 116.6 → 107.4 ms, r = 0.01 56.1 → 51.5 ms (this compiled for AVX2 as in
/// [`MomentTree::group_sums`], the base not); labelled PLYs byte-identical.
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
fn reduce_v4(v4: pulp::x86::V4, acc: &VectorSums<pulp::f64x8>) -> Sums {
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

/// Sums shared by several queries, kept about a centre `c` and a grey `g`: a group's (about
/// its centroid and mean grey) or a block's sure points (about the block's centre).
struct Shared {
    sums: Sums,
    c: [f64; 3],
    g: f64,
}

impl Shared {
    /// The same sums about a query.
    #[inline]
    fn about(&self, q64: [f64; 3], gq: f64) -> Sums {
        self.sums.shifted(
            [self.c[0] - q64[0], self.c[1] - q64[1], self.c[2] - q64[2]],
            self.g - gq,
        )
    }
}

/// The queries of one block, one per lane (float64 coordinates and grey values); lanes past
/// the block's queries are NaN, which no distance test passes.
struct Lanes {
    xyz: [[f64; LANES]; 3],
    grey: [f64; LANES],
}

impl Lanes {
    fn empty() -> Lanes {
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
struct LaneSums {
    n: [u32; LANES],
    d: [[f64; LANES]; 3],
    dd: [[f64; LANES]; 6],
    g: [f64; LANES],
    gg: [f64; LANES],
}

impl LaneSums {
    /// Lane `l`'s sums.
    fn lane(&self, l: usize) -> Sums {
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
    fn block_len(self) -> u32 {
        match self {
            BandKernel::Lanes(_) => LANES as u32,
            BandKernel::PerQuery => BLOCK,
        }
    }

    /// The faster kernel for this CPU (detected at run time): the lanes on AVX-512, and on
    /// AVX2 with FMA since their sums are cleared by `and` instead of blended (see
    /// [`band_sums_v3`]; blended they were no faster than the per-query kernel there). Two
    /// threads, cup0226_raw, r = 0.02, tree and features, on an AVX-512 machine with that set
    /// aside (session 17, before [`band_sums_v3`] split its sums): per-query 65.7 ms, AVX2
    /// lanes 43.5 ms (AVX-512 lanes 29.6 ms).
    pub fn detect() -> BandKernel {
        #[cfg(target_arch = "x86_64")]
        {
            let arch = pulp::Arch::new();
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
struct BandSums<'a, S> {
    simd: S,
    band: &'a mut Band,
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
    fn run(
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
/// [`add_bits`] (the products fused, see [`add_masked`]) for each query, but every band point
/// tested and summed for several of the block's queries at once, a lane each: one pass over
/// the band per vector of lanes that holds a query (on AVX-512 one pass of eight lanes for a
/// block of up to eight queries, four for 25–32), so that the twelve running sums of a pass
/// stay in registers. A lane whose query's ball does not hold the point keeps its sums as they
/// were, so each lane's sums are bit for bit those of adding its members only (in the band's
/// order, with the same kernel). The offsets are about each query, the grey sums about the
/// block's mean grey (the band's, see [`Band::grey`]): the caller shifts those to the query's.
/// Into `op.out`'s first `op.len` lanes (the rest as they were, up to a whole vector's worth).
#[inline(always)]
fn band_sums<S: BandLanes>(op: BandSums<'_, S>) {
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

/// The leaves' inner order goes down to blocks of at most this many points, and the
/// per-query kernel's blocks (and the lanes kernel's smallest) have as many queries (see
/// [`MomentTree::block_sums`]).
const BLOCK: u32 = 8;

/// Lanes of [`band_sums`]: one per query of a block, whose queries the lanes kernel takes
/// up to 32 at a time (its band is then wider, but the block's own work — the crossed leaves'
/// tests, the sure points' sums — is shared by four times as many queries).
const LANES: usize = 32;

/// Splits `start..end` in halves (the lower half the smaller) down to at most `max` points:
/// the same cuts ([`cut`]) as the tree's splits and the leaves' inner order (which goes down to
/// [`BLOCK`]), so each block is a compact cluster.
fn split_blocks(start: u32, end: u32, max: u32, out: &mut Vec<(u32, u32)>) {
    let len = end - start;
    if len <= max {
        out.push((start, end));
    } else {
        let mid = start + cut(len as usize) as u32;
        split_blocks(start, mid, max, out);
        split_blocks(mid, end, max, out);
    }
}

/// Where a run of `len` points is cut in two, for the tree, the leaves' inner order and the
/// blocks alike: at a multiple of [`BLOCK`] (the lower part the smaller, by at most eight)
/// where both parts hold at least that many, so that every node and block of a cloud whose
/// size is a multiple of eight is too and the lanes' passes of eight queries are full; in
/// the middle below that.
fn cut(len: usize) -> usize {
    let block = BLOCK as usize;
    if len >= 2 * block {
        block * (len / (2 * block))
    } else {
        len / 2
    }
}

const LEAF: u32 = u32::MAX;

/// Smallest leaf the tree uses.
pub(crate) const MIN_LEAF: usize = 16;

/// Membership mask words per leaf: leaves up to 256 points (the largest leaf size allowed).
const MASK_WORDS: usize = 4;

/// Subtrees at least this big are built in parallel.
const PARALLEL_BUILD: usize = 1 << 12;

/// [`MomentTree::group_sums`] as an operation that [`pulp::Simd::vectorize`] compiles for an
/// instruction set.
struct GroupSums<'a, F> {
    tree: &'a MomentTree,
    group: Group,
    radius_m: f64,
    scratch: &'a mut Scratch,
    visit: F,
}

impl<F: FnMut(usize, &Sums)> pulp::WithSimd for GroupSums<'_, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let GroupSums {
            tree,
            group,
            radius_m,
            scratch,
            visit,
        } = self;
        tree.group_sums_in(group, radius_m, scratch, visit);
    }
}

impl MomentTree {
    /// Builds the tree with at most `leaf_size` points per leaf (at least [`MIN_LEAF`]: smaller
    /// leaves would spend more memory on nodes than the budget of 64 bytes per point allows).
    pub fn build(points: &[[f32; 3]], grey: &[f64], leaf_size: usize) -> MomentTree {
        let leaf_size = leaf_size.max(MIN_LEAF);
        // The points travel with their indices while the tree is built (16 bytes each, freed
        // before any query): partitions then compare coordinates in place, not through an
        // index.
        // (In parallel, as every pass over the whole cloud here: on two cores, done one after
        // the other they were a fifth of the build.)
        let mut items: Vec<Item> = points
            .par_iter()
            .enumerate()
            .map(|(i, &p)| Item { p, i: i as u32 })
            .collect();
        let nodes = if points.is_empty() {
            Vec::new()
        } else {
            let input = Input { grey, leaf_size };
            build_subtree(&input, &mut items, 0)
        };
        let xyz = [0, 1, 2].map(|a| items.par_iter().map(|item| item.p[a]).collect());
        let order: Vec<u32> = items.par_iter().map(|item| item.i).collect();
        drop(items);
        let grey = order.par_iter().map(|&i| grey[i as usize]).collect();
        MomentTree {
            xyz,
            grey,
            order,
            nodes,
        }
    }

    /// The query groups, in tree order: the highest nodes of at most `max_len` points (or
    /// leaves). Their points tile the tree order.
    pub fn groups(&self, max_len: usize) -> Vec<Group> {
        let mut out = Vec::new();
        let mut stack = Vec::new();
        if !self.nodes.is_empty() {
            stack.push(0u32);
        }
        while let Some(k) = stack.pop() {
            let node = &self.nodes[k as usize];
            let len = node.end - node.start;
            if node.left == LEAF || len as usize <= max_len {
                out.push(Group { node: k, len });
            } else {
                // Left last, so that it is taken first: the groups come out in tree order.
                stack.push(node.right);
                stack.push(node.left);
            }
        }
        out
    }

    /// The ball sums of every point of `group`, as `visit(cloud index, sums)`: one shared
    /// descent for the group, then block by block (see the module's doc).
    ///
    /// With the AVX2 lanes, all of it (the descent, the leaves' verdicts, the blocks' gather
    /// and sums) is compiled for AVX2, BMI and FMA through [`pulp::Simd::vectorize`], not
    /// only the lanes: the same operations, so the same results bit for bit (Rust fuses no
    /// product by itself), in fewer instructions (VEX encodings, eight float32 lanes where
    /// the compiler vectorises, `tzcnt` and `shrx` natively). Single thread, cup0226_raw,
    /// r = 0.02, on an AMD EPYC Zen 3: 97.6 against 100.5 ms (best of six rounds of 15).
    pub fn group_sums(
        &self,
        group: Group,
        radius_m: f64,
        scratch: &mut Scratch,
        visit: impl FnMut(usize, &Sums),
    ) {
        #[cfg(target_arch = "x86_64")]
        if let BandKernel::Lanes(pulp::Arch::V3(v3)) = scratch.kernel {
            return pulp::Simd::vectorize(
                v3,
                GroupSums {
                    tree: self,
                    group,
                    radius_m,
                    scratch,
                    visit,
                },
            );
        }
        self.group_sums_in(group, radius_m, scratch, visit);
    }

    /// [`MomentTree::group_sums`], compiled for the instruction set it is inlined into.
    #[inline(always)]
    fn group_sums_in(
        &self,
        group: Group,
        radius_m: f64,
        scratch: &mut Scratch,
        mut visit: impl FnMut(usize, &Sums),
    ) {
        let r2 = radius_m * radius_m;
        let prefilter = Prefilter::new(r2);
        let g = &self.nodes[group.node as usize];
        let qlo = g.lo.map(f64::from);
        let qhi = g.hi.map(f64::from);
        // The shared sums are kept about the group's centroid and mean grey.
        let (c_ref, g_ref) = (g.moments.c, g.moments.g_mean);
        let mut shared = Sums::default();
        scratch.crossed.clear();
        for b in &mut scratch.boxes {
            b.clear();
        }
        scratch.stack.clear();
        scratch.stack.push(0);
        while let Some(k) = scratch.stack.pop() {
            let node = &self.nodes[k as usize];
            let lo = node.lo.map(f64::from);
            let hi = node.hi.map(f64::from);
            let (near, far) = box_distances(lo, hi, qlo, qhi);
            if near > r2 {
                continue;
            }
            if far <= r2 {
                shared.add_moments(&node.moments, c_ref, g_ref);
            } else if node.left == LEAF {
                let diagonal2: f64 = (0..3).map(|a| (hi[a] - lo[a]) * (hi[a] - lo[a])).sum();
                scratch.crossed.push(Crossed {
                    node: k,
                    start: node.start,
                    end: node.end,
                    compact: diagonal2 <= 4.0 * r2,
                });
                for a in 0..3 {
                    scratch.boxes[a].push(node.lo[a]);
                    scratch.boxes[3 + a].push(node.hi[a]);
                }
            } else {
                scratch.stack.push(node.right);
                scratch.stack.push(node.left);
            }
        }
        scratch.verdicts.resize(scratch.crossed.len(), OUTSIDE);
        let candidates = scratch.crossed.iter().map(|l| (l.end - l.start) as usize);
        scratch
            .band
            .reserve(candidates.sum::<usize>() + GATHER, scratch.kernel);
        let shared = Shared {
            sums: shared,
            c: c_ref,
            g: g_ref,
        };
        let mut blocks = std::mem::take(&mut scratch.blocks);
        blocks.clear();
        split_blocks(g.start, g.end, scratch.kernel.block_len(), &mut blocks);
        for &(b0, b1) in &blocks {
            let (b0, b1) = (b0 as usize, b1 as usize);
            let done = match prefilter {
                Some(pre) => self.block_sums(b0..b1, radius_m, pre, &shared, scratch, &mut visit),
                None => false,
            };
            #[cfg(test)]
            {
                scratch.paths[usize::from(!done)] += 1;
            }
            if !done {
                for i in b0..b1 {
                    let s = self.sums_by_leaves(i, r2, &shared, scratch);
                    visit(self.order[i] as usize, &s);
                }
            }
        }
        scratch.blocks = blocks;
    }

    /// One query's sums from the group's shared sums and its crossed leaves, each leaf
    /// judged by its box and scanned when the sphere crosses it, all in float64: for the
    /// blocks whose bounds float32 cannot hold (see [`MomentTree::block_sums`]).
    #[inline(always)]
    fn sums_by_leaves(&self, i: usize, r2: f64, shared: &Shared, scratch: &Scratch) -> Sums {
        let q64 = [0, 1, 2].map(|a| f64::from(self.xyz[a][i]));
        let gq = self.grey[i];
        let mut s = shared.about(q64, gq);
        for leaf in &scratch.crossed {
            let node = &self.nodes[leaf.node as usize];
            let (lo, hi) = (node.lo.map(f64::from), node.hi.map(f64::from));
            let (near, far) = box_distances(lo, hi, q64, q64);
            if near > r2 {
                continue;
            }
            if far <= r2 {
                s.add_moments(&node.moments, q64, gq);
            } else {
                self.scan(leaf, q64, gq, r2, &mut s);
            }
        }
        s
    }

    /// The sums of the queries `range` (a block of a few nearby points), visited in order:
    /// the block's crossed leaves are sorted once against the block's bounding sphere (centre
    /// c, radius ρ) — by the triangle inequality a point within r − ρ of c is in every
    /// query's ball and one beyond r + ρ in none — so that the points sure to be in are summed
    /// once for the block and only those of the band between are tested per query (a block
    /// as wide as the ball, ρ ≥ r, has no sure points: its band is everything within r + ρ).
    /// False (nothing visited) where float32 cannot hold the band's bounds (r + ρ beyond
    /// 10¹⁵, see [`Prefilter`]).
    #[inline(always)]
    fn block_sums(
        &self,
        range: std::ops::Range<usize>,
        radius_m: f64,
        pre: Prefilter,
        shared: &Shared,
        scratch: &mut Scratch,
        visit: &mut impl FnMut(usize, &Sums),
    ) -> bool {
        if range.is_empty() {
            return true;
        }
        let n = range.len() as f64;
        let gm = self.grey[range.clone()].iter().sum::<f64>() / n;
        let c = box_centre(
            range
                .clone()
                .map(|i| [0, 1, 2].map(|a| f64::from(self.xyz[a][i]))),
        );
        // The centre is a float32 point, so that float32 distances to it are those of
        // [`Prefilter`]'s bound.
        let c32 = c.map(|v| v as f32);
        let c64 = c32.map(f64::from);
        let mut rho2 = 0.0f64;
        for i in range.clone() {
            let d = self.offset(i, c64);
            rho2 = rho2.max(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        }
        // An upper bound of every query's exact distance to the centre.
        let rho = rho2.sqrt() * (1.0 + 1e-12);
        #[cfg(test)]
        {
            scratch.wide += usize::from(rho >= radius_m);
        }
        let Some(band) = Prefilter::band(radius_m - rho, radius_m + rho) else {
            return false;
        };
        let r2 = radius_m * radius_m;
        // Points sure to be in every query's ball, about the centre and the block's mean grey.
        let mut inner = Sums::default();
        // The band's buffers have room for every candidate (see `group_sums`).
        let kernel = scratch.kernel;
        let bp = &mut scratch.band;
        let mut count = 0;
        // The leaves' verdicts for the whole block, from their float32 boxes four at a time.
        classify_leaves(&scratch.boxes, c32, band, &mut scratch.verdicts);
        #[cfg(target_arch = "x86_64")]
        let gathered = match kernel {
            BandKernel::Lanes(arch @ (pulp::Arch::V4(_) | pulp::Arch::V3(_))) => {
                scratch.ranges.clear();
                for (leaf, &verdict) in scratch.crossed.iter().zip(&scratch.verdicts) {
                    match verdict {
                        OUTSIDE => {}
                        INSIDE => {
                            inner.add_moments(&self.nodes[leaf.node as usize].moments, c64, gm)
                        }
                        _ => scratch.ranges.push((leaf.start, leaf.end)),
                    }
                }
                let gather = Gather {
                    simd: (),
                    tree: self,
                    ranges: &scratch.ranges,
                    centre: (c64, gm),
                    bounds: band,
                    band: bp,
                };
                match arch {
                    pulp::Arch::V4(v4) => Some(pulp::Simd::vectorize(v4, gather.on(v4))),
                    pulp::Arch::V3(v3) => Some(pulp::Simd::vectorize(v3, gather.on(v3))),
                    _ => None,
                }
            }
            _ => None,
        };
        #[cfg(not(target_arch = "x86_64"))]
        let gathered = None;
        if let Some((sums, n)) = gathered {
            inner.add(&sums);
            count = n;
        } else {
            for (leaf, &verdict) in scratch.crossed.iter().zip(&scratch.verdicts) {
                if verdict == OUTSIDE {
                    continue;
                }
                if verdict == INSIDE {
                    inner.add_moments(&self.nodes[leaf.node as usize].moments, c64, gm);
                    continue;
                }
                let (start, end) = (leaf.start as usize, leaf.end as usize);
                for from in (start..end).step_by(64) {
                    let to = (from + 64).min(end);
                    let xyz = [0, 1, 2].map(|a| &self.xyz[a][from..to]);
                    let (sure, maybe) = sure_and_maybe(xyz, c32, band);
                    let between = maybe & !sure;
                    self.add_bits(sure, from..to, c64, gm, &mut inner);
                    let tree = (&self.xyz, &self.grey[..]);
                    count += match kernel {
                        BandKernel::Lanes(_) => {
                            let out = (&mut bp.xyz, &mut bp.grey[..]);
                            copy_points(tree, between, from, out, count, (f64::from, gm))
                        }
                        BandKernel::PerQuery => {
                            let out = (&mut bp.xyz32, &mut bp.grey[..]);
                            copy_points(tree, between, from, out, count, (|v| v, 0.0))
                        }
                    };
                }
            }
        }
        // The group's shared sums join the block's sure ones about the centre, once for the
        // block: each query then shifts one set of sums, not two.
        inner.add(&shared.about(c64, gm));
        let inner = Shared {
            sums: inner,
            c: c64,
            g: gm,
        };
        let (queries, lane_sums) = &mut *scratch.lanes;
        for (l, i) in range.clone().enumerate() {
            for a in 0..3 {
                queries.xyz[a][l] = f64::from(self.xyz[a][i]);
            }
            queries.grey[l] = self.grey[i];
        }
        // The lanes past this block's queries, which an earlier block may have filled.
        for l in range.len()..LANES {
            for a in 0..3 {
                queries.xyz[a][l] = f64::NAN;
            }
            queries.grey[l] = f64::NAN;
        }
        let parts = match kernel {
            BandKernel::Lanes(arch) => {
                let (band, len) = (&mut *bp, range.len());
                match arch {
                    #[cfg(target_arch = "x86_64")]
                    pulp::Arch::V4(v4) => {
                        BandSums::run(v4, band, count, queries, len, r2, lane_sums)
                    }
                    #[cfg(target_arch = "x86_64")]
                    pulp::Arch::V3(v3) => {
                        BandSums::run(v3, band, count, queries, len, r2, lane_sums)
                    }
                    _ => BandSums::run(pulp::Scalar, band, count, queries, len, r2, lane_sums),
                }
                Some(&*lane_sums)
            }
            BandKernel::PerQuery => None,
        };
        for (l, i) in range.enumerate() {
            let q64 = [0, 1, 2].map(|a| queries.xyz[a][l]);
            let gq = queries.grey[l];
            let mut s = inner.about(q64, gq);
            match &parts {
                Some(parts) => {
                    // The lane's grey sums are about the block's mean grey: to the query's.
                    let mut part = parts.lane(l);
                    part.shift_grey(gm - gq);
                    s.add(&part);
                }
                None => {
                    let q32 = [0, 1, 2].map(|a| self.xyz[a][i]);
                    let mut part = Sums::default();
                    for from in (0..count).step_by(64) {
                        let to = (from + 64).min(count);
                        let xyz = [0, 1, 2].map(|a| &bp.xyz32[a][from..to]);
                        let bits = membership_prefiltered(xyz, q32, q64, r2, pre);
                        add_bits(bits, xyz, &bp.grey[from..to], q64, gq, &mut part);
                    }
                    s.add(&part);
                }
            }
            visit(self.order[i] as usize, &s);
        }
        true
    }

    /// Adds the leaf's points that pass the exact float64 test. One branch-free pass decides
    /// membership into a bit mask; then only the smaller side is summed: the members, or the
    /// non-members taken off the leaf's moments.
    #[inline(always)]
    fn scan(&self, leaf: &Crossed, q64: [f64; 3], gq: f64, r2: f64, s: &mut Sums) {
        let (start, end) = (leaf.start as usize, leaf.end as usize);
        let len = end - start;
        if len > 64 * MASK_WORDS {
            // Only a leaf of identical points is this big, and a sphere never crosses it;
            // stay correct anyway.
            for i in start..end {
                let d = self.offset(i, q64);
                if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2 {
                    s.add_point(d, self.grey[i] - gq);
                }
            }
            return;
        }
        let mut masks = [0u64; MASK_WORDS];
        let mut members = 0;
        for (w, mask_word) in masks.iter_mut().enumerate().take(len.div_ceil(64)) {
            let (from, to) = (start + 64 * w, (start + 64 * w + 64).min(end));
            let xyz = [0, 1, 2].map(|a| &self.xyz[a][from..to]);
            let mask = membership(xyz, q64, r2);
            members += mask.count_ones() as usize;
            *mask_word = mask;
        }
        // Taking the non-members off the leaf's moments shifts those over the leaf's extent:
        // only where that extent is within the ball's scale, so that the cancellation costs
        // nothing beyond the sums' own rounding (a sparse leaf far wider than the ball is
        // summed member by member).
        let complement = 2 * members > len && leaf.compact;
        let mut part = Sums::default();
        for (w, &mask) in masks.iter().enumerate().take(len.div_ceil(64)) {
            let (from, to) = (start + 64 * w, (start + 64 * w + 64).min(end));
            let valid = if to - from == 64 {
                u64::MAX
            } else {
                (1u64 << (to - from)) - 1
            };
            let bits = if complement { !mask & valid } else { mask };
            self.add_bits(bits, from..to, q64, gq, &mut part);
        }
        if complement {
            s.add_moments(&self.nodes[leaf.node as usize].moments, q64, gq);
            s.subtract(&part);
        } else {
            s.add(&part);
        }
    }

    /// Adds the points of `range` (tree order, at most 64) whose bits are set, about `q64`
    /// and grey `gq`.
    #[inline(always)]
    fn add_bits(
        &self,
        bits: u64,
        range: std::ops::Range<usize>,
        q64: [f64; 3],
        gq: f64,
        sums: &mut Sums,
    ) {
        let xyz = [0, 1, 2].map(|a| &self.xyz[a][range.clone()]);
        add_bits(bits, xyz, &self.grey[range], q64, gq, sums);
    }

    /// Point `i` (tree order) minus the query.
    #[inline]
    fn offset(&self, i: usize, q64: [f64; 3]) -> [f64; 3] {
        [
            f64::from(self.xyz[0][i]) - q64[0],
            f64::from(self.xyz[1][i]) - q64[1],
            f64::from(self.xyz[2][i]) - q64[2],
        ]
    }

    /// Bytes held (for the memory budget).
    #[cfg(test)]
    pub fn heap_bytes(&self) -> usize {
        3 * self.order.len() * std::mem::size_of::<f32>()
            + self.grey.len() * std::mem::size_of::<f64>()
            + self.order.len() * std::mem::size_of::<u32>()
            + self.nodes.len() * std::mem::size_of::<Node>()
    }
}

/// Adds the points (at most 64; coordinates and grey values given) whose bits are set, about
/// `q64` and grey `gq`.
#[inline(always)]
fn add_bits(
    mut bits: u64,
    xyz: [&[f32]; 3],
    grey: &[f64],
    q64: [f64; 3],
    gq: f64,
    sums: &mut Sums,
) {
    while bits != 0 {
        let j = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        // All slices have one length: one test bounds every index.
        if j >= grey.len() {
            break;
        }
        let d = [
            f64::from(xyz[0][j]) - q64[0],
            f64::from(xyz[1][j]) - q64[1],
            f64::from(xyz[2][j]) - q64[2],
        ];
        sums.add_point(d, grey[j] - gq);
    }
}

/// The larger of two numbers, by a plain comparison: for the finite values of points, boxes
/// and queries the same as `f64::max` / `f32::max`, whose NaN rule costs a few instructions
/// more.
#[inline(always)]
fn larger<T: PartialOrd>(a: T, b: T) -> T {
    if a > b { a } else { b }
}

/// The smaller of two numbers, likewise (see [`larger`]).
#[inline(always)]
fn smaller<T: PartialOrd>(a: T, b: T) -> T {
    if a < b { a } else { b }
}

/// Squared distances between a box and a query box (a point when `qlo == qhi`): the nearest
/// pair's and the farthest pair's. By monotone rounding, no pair of points in the boxes computes
/// (in float64, as `|p − q|²`) a distance below the first or above the second.
#[inline(always)]
fn box_distances(lo: [f64; 3], hi: [f64; 3], qlo: [f64; 3], qhi: [f64; 3]) -> (f64, f64) {
    let (mut near, mut far) = (0.0f64, 0.0f64);
    for a in 0..3 {
        let gap = larger(larger(lo[a] - qhi[a], qlo[a] - hi[a]), 0.0);
        near += gap * gap;
        let span = larger((hi[a] - qlo[a]).abs(), (qhi[a] - lo[a]).abs());
        far += span * span;
    }
    (near, far)
}

/// A crossed leaf none of whose points is within a block's band (in none of its balls).
const OUTSIDE: u8 = 0;
/// A crossed leaf all of whose points are sure to be in every ball of a block.
const INSIDE: u8 = 1;
/// A crossed leaf that needs its points tested.
const SCAN: u8 = 2;

/// A block centre's verdict on each crossed leaf, from float32 box distances, four leaves at
/// a time: [`OUTSIDE`] when the box's nearest point is beyond `pre.sure_out`, [`INSIDE`] when
/// its farthest is within `pre.sure_in`, [`SCAN`] otherwise. The bounds are the block's band
/// ([`Prefilter::band`]), whose margins cover float32's rounding (the box distances are sums
/// of three squares of float32 differences of float32 values, like a point's); [`SCAN`],
/// whose points are then tested one by one, is right in every case.
#[inline(always)]
fn classify_leaves(boxes: &[Vec<f32>; 6], q: [f32; 3], pre: Prefilter, verdicts: &mut [u8]) {
    let [lx, ly, lz, hx, hy, hz] = boxes;
    let n = verdicts.len();
    let (lx, ly, lz, hx, hy, hz) = (&lx[..n], &ly[..n], &lz[..n], &hx[..n], &hy[..n], &hz[..n]);
    for j in 0..n {
        let gap = |lo: f32, hi: f32, q: f32| larger(larger(lo - q, q - hi), 0.0);
        let span = |lo: f32, hi: f32, q: f32| larger((hi - q).abs(), (q - lo).abs());
        let (gx, gy, gz) = (
            gap(lx[j], hx[j], q[0]),
            gap(ly[j], hy[j], q[1]),
            gap(lz[j], hz[j], q[2]),
        );
        let (sx, sy, sz) = (
            span(lx[j], hx[j], q[0]),
            span(ly[j], hy[j], q[1]),
            span(lz[j], hz[j], q[2]),
        );
        let near = gx * gx + gy * gy + gz * gz;
        let far = sx * sx + sy * sy + sz * sz;
        let outside = u8::from(near > pre.sure_out);
        let inside = u8::from(far <= pre.sure_in);
        verdicts[j] = SCAN - 2 * outside - inside * (1 - outside);
    }
}

/// float32 bounds that settle most points of the float64 test `d² ≤ r²` four at a time.
///
/// In float32, `d² = dx² + dy² + dz²` from f32 differences is within a relative 2⁻²¹ of the
/// exact value (six roundings of 2⁻²⁴, all terms positive; underflow adds at most 1e-44,
/// nothing against `r² ≥ 1e-30`), and the float64 test's own rounding is 2⁻⁵¹. So a float32
/// value at most `r²(1 − 2⁻²⁰)` passes the float64 test for sure, one above `r²(1 + 2⁻²⁰)`
/// fails it for sure, and only the rare point between is tested in float64.
#[derive(Debug, Clone, Copy)]
struct Prefilter {
    sure_in: f32,
    sure_out: f32,
}

impl Prefilter {
    /// None outside float32's comfortable range (the float64 test then does everything).
    fn new(r2: f64) -> Option<Prefilter> {
        Prefilter::bounds(r2, r2, 2f64.powi(-20))
    }

    /// float32 bounds for distances to a block's centre: below `sure_in`, a point is within
    /// `inner` of it (exactly, and by a relative 2⁻²² at least); above `sure_out`, beyond
    /// `outer` (likewise). Margins of 2⁻¹⁹ over the 2⁻²¹ of float32 distances (see the type's
    /// doc) leave room for the rounding of `inner` and `outer` themselves.
    /// An `inner` below 10⁻¹⁵ (a block as wide as the ball or wider) leaves nothing sure to
    /// be within it (`sure_in` −1: no squared distance is below).
    fn band(inner: f64, outer: f64) -> Option<Prefilter> {
        if inner < 1e-15 {
            let outer = Prefilter::bounds(outer * outer, outer * outer, 2f64.powi(-19))?;
            return Some(Prefilter {
                sure_in: -1.0,
                ..outer
            });
        }
        Prefilter::bounds(inner * inner, outer * outer, 2f64.powi(-19))
    }

    /// `inner2 (1 − margin)` rounded down and `outer2 (1 + margin)` rounded up to float32.
    fn bounds(inner2: f64, outer2: f64, margin: f64) -> Option<Prefilter> {
        let range = 1e-30..=1e30;
        if !range.contains(&inner2) || !range.contains(&outer2) {
            return None;
        }
        let below = inner2 * (1.0 - margin);
        let above = outer2 * (1.0 + margin);
        let mut sure_in = below as f32;
        if f64::from(sure_in) > below {
            sure_in = sure_in.next_down();
        }
        let mut sure_out = above as f32;
        if f64::from(sure_out) < above {
            sure_out = sure_out.next_up();
        }
        Some(Prefilter { sure_in, sure_out })
    }
}

/// Membership bits (`|p − q|² ≤ r²` in float64) of at most 64 points.
#[inline(always)]
fn membership(xyz: [&[f32]; 3], q64: [f64; 3], r2: f64) -> u64 {
    let mut mask = 0u64;
    for (bit, ((&x, &y), &z)) in xyz[0].iter().zip(xyz[1]).zip(xyz[2]).enumerate() {
        let d0 = f64::from(x) - q64[0];
        let d1 = f64::from(y) - q64[1];
        let d2 = f64::from(z) - q64[2];
        mask |= u64::from(d0 * d0 + d1 * d1 + d2 * d2 <= r2) << bit;
    }
    mask
}

/// The same bits as [`membership`], settled in float32 where that is certain.
#[inline(always)]
fn membership_prefiltered(
    xyz: [&[f32]; 3],
    q32: [f32; 3],
    q64: [f64; 3],
    r2: f64,
    pre: Prefilter,
) -> u64 {
    let (mut mask, maybe) = sure_and_maybe(xyz, q32, pre);
    let mut unsure = maybe & !mask;
    while unsure != 0 {
        let j = unsure.trailing_zeros() as usize;
        unsure &= unsure - 1;
        let d0 = f64::from(xyz[0][j]) - q64[0];
        let d1 = f64::from(xyz[1][j]) - q64[1];
        let d2 = f64::from(xyz[2][j]) - q64[2];
        mask |= u64::from(d0 * d0 + d1 * d1 + d2 * d2 <= r2) << j;
    }
    mask
}

/// Bits of the (at most 64) points whose float32 squared distance to `q32` is at most
/// `sure_in`, and of those at most `sure_out`, four at a time.
#[inline(always)]
fn sure_and_maybe(xyz: [&[f32]; 3], q32: [f32; 3], pre: Prefilter) -> (u64, u64) {
    let mut sure = [0u8; 64];
    let mut maybe = [0u8; 64];
    for ((((&x, &y), &z), s), m) in xyz[0]
        .iter()
        .zip(xyz[1])
        .zip(xyz[2])
        .zip(&mut sure)
        .zip(&mut maybe)
    {
        let (dx, dy, dz) = (x - q32[0], y - q32[1], z - q32[2]);
        let d2 = dx * dx + dy * dy + dz * dz;
        *s = u8::from(d2 <= pre.sure_in);
        *m = u8::from(d2 <= pre.sure_out);
    }
    let chunks = xyz[0].len().div_ceil(8);
    (pack_bits(&sure, chunks), pack_bits(&maybe, chunks))
}

/// The first `chunks` eight bytes of 0 or 1 as the bits of a word (byte j → bit j), eight at
/// a time.
#[inline(always)]
fn pack_bits(bytes: &[u8; 64], chunks: usize) -> u64 {
    let mut mask = 0u64;
    for (k, chunk) in bytes.chunks_exact(8).take(chunks).enumerate() {
        let mut word = [0u8; 8];
        word.copy_from_slice(chunk);
        // Multiplying gathers bit 0 of each byte into the top byte, byte j at bit 56 + j.
        let gathered = u64::from_le_bytes(word).wrapping_mul(0x0102_0408_1020_4080) >> 56;
        mask |= gathered << (8 * k);
    }
    mask
}

/// What the build reads.
struct Input<'a> {
    grey: &'a [f64],
    leaf_size: usize,
}

/// A point and its cloud index, as the build moves them.
#[derive(Debug, Clone, Copy)]
struct Item {
    p: [f32; 3],
    i: u32,
}

/// Builds the subtree over `items` (whose first is `start` in tree order), splitting at the
/// median of the widest axis, moments filled bottom-up; returns its nodes, root first,
/// children indexed within the returned vector. Big subtrees build their halves in parallel.
fn build_subtree(input: &Input<'_>, items: &mut [Item], start: usize) -> Vec<Node> {
    let mut nodes = Vec::with_capacity(node_count(items.len(), input.leaf_size));
    build_into(input, items, start, &mut nodes);
    nodes
}

/// The number of nodes of a tree over `len` points, halved down to leaves of at most
/// `leaf_size` (fewer where identical points end a branch early): so that the nodes' vector is
/// allocated once, at its final size.
fn node_count(len: usize, leaf_size: usize) -> usize {
    // The lengths of one depth's nodes differ by at most one: each depth is a few (length,
    // how many) pairs, so the count takes a few steps per depth, not one per node.
    let mut total = 0;
    let mut depth = vec![(len, 1usize)];
    while !depth.is_empty() {
        let mut next: Vec<(usize, usize)> = Vec::with_capacity(3);
        for (l, k) in depth {
            total += k;
            if l > leaf_size {
                for half in [cut(l), l - cut(l)] {
                    match next.iter_mut().find(|(m, _)| *m == half) {
                        Some((_, n)) => *n += k,
                        None => next.push((half, k)),
                    }
                }
            }
        }
        depth = next;
    }
    total
}

/// Appends the subtree over `items` to `nodes`; returns its root's index.
///
/// Only a leaf's box is taken from its points; an inner node's is the union of its children's
/// (the same box, without a pass over its points at every depth), and its split axis is the
/// widest of a sample of its points (see [`sampled_extent`]).
fn build_into(input: &Input<'_>, items: &mut [Item], start: usize, nodes: &mut Vec<Node>) -> u32 {
    let index = nodes.len() as u32;
    let len = items.len();
    nodes.push(Node {
        lo: [0.0; 3],
        hi: [0.0; 3],
        start: start as u32,
        end: (start + len) as u32,
        left: LEAF,
        right: LEAF,
        moments: Moments::default(),
    });
    let flat = |e: [f32; 3]| e.iter().all(|&e| e == 0.0);
    let mut spread = [0.0; 3];
    if len > input.leaf_size {
        spread = sampled_extent(items);
        if flat(spread) {
            // The sample cannot tell identical points from a few outliers: the whole can.
            spread = extent(bounding_box(&*items));
        }
    }
    // Identical points cannot be split further: they stay one leaf whatever its size.
    if len <= input.leaf_size || flat(spread) {
        let (lo, hi) = bounding_box(&*items);
        order_blocks(items, extent((lo, hi)));
        let node = &mut nodes[index as usize];
        node.lo = lo;
        node.hi = hi;
        node.moments = leaf_moments(input, items);
        return index;
    }
    let mid = median_split(items, spread);
    let (left_half, right_half) = items.split_at_mut(mid);
    let (left, right) = if len >= PARALLEL_BUILD {
        // The left half goes straight into `nodes` (which has room for the whole tree), the
        // right half into a vector of its own at the same time, appended after.
        let (l, r) = rayon::join(
            || build_into(input, left_half, start, nodes),
            || build_subtree(input, right_half, start + mid),
        );
        (l, append(nodes, r))
    } else {
        (
            build_into(input, left_half, start, nodes),
            build_into(input, right_half, start + mid, nodes),
        )
    };
    let m = combine(
        &nodes[left as usize].moments,
        &nodes[right as usize].moments,
    );
    let (l, r) = (&nodes[left as usize], &nodes[right as usize]);
    let lo = [0, 1, 2].map(|a| smaller(l.lo[a], r.lo[a]));
    let hi = [0, 1, 2].map(|a| larger(l.hi[a], r.hi[a]));
    let node = &mut nodes[index as usize];
    node.lo = lo;
    node.hi = hi;
    node.left = left;
    node.right = right;
    node.moments = m;
    index
}

/// The bounding box of `items`.
fn bounding_box<'a>(items: impl IntoIterator<Item = &'a Item>) -> ([f32; 3], [f32; 3]) {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    // (A NaN coordinate, which a cloud never holds, would be passed over, as by f32::min.)
    for item in items {
        for a in 0..3 {
            lo[a] = smaller(item.p[a], lo[a]);
            hi[a] = larger(item.p[a], hi[a]);
        }
    }
    (lo, hi)
}

/// The box's extent along each axis.
fn extent((lo, hi): ([f32; 3], [f32; 3])) -> [f32; 3] {
    [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]
}

/// The extent of at most [`SAMPLE`] of `items`, evenly spaced: enough to pick the widest axis
/// of a node (its points are in no particular order there, after its parent's split).
fn sampled_extent(items: &[Item]) -> [f32; 3] {
    let step = items.len().div_ceil(SAMPLE).max(1);
    extent(bounding_box(items.iter().step_by(step)))
}

/// Points whose extent picks a node's split axis (see [`sampled_extent`]).
const SAMPLE: usize = 256;

/// Puts the lower part of `items` (by the coordinate of the widest `extent`) first; returns
/// where the upper part starts ([`cut`]).
fn median_split(items: &mut [Item], extent: [f32; 3]) -> usize {
    let axis = (0..3)
        .max_by(|&a, &b| extent[a].total_cmp(&extent[b]))
        .unwrap_or(0);
    let mid = cut(items.len());
    if items.len() <= RANK_SORT {
        rank_sort(items, axis);
    } else {
        items.select_nth_unstable_by(mid, |a, b| a.p[axis].total_cmp(&b.p[axis]));
    }
    mid
}

/// Slices up to this long are split by [`rank_sort`].
const RANK_SORT: usize = 32;

/// Sorts at most [`RANK_SORT`] items by their coordinate on `axis` (in `f32::total_cmp`'s
/// order, ties by position), each moved once to its rank, counted against all the others.
/// The leaves' inner order splits thousands of slices of 16 and 32 points: there a selection
/// ends in an insertion sort whose moves were a fifth of the tree's build (one thread); the
/// counts are branch-free comparisons of integer keys, which the compiler vectorises.
fn rank_sort(items: &mut [Item], axis: usize) {
    let n = items.len().min(RANK_SORT);
    // The float's bits as a signed integer in the same order as `total_cmp`.
    let mut keys = [0i32; RANK_SORT];
    for (key, item) in keys.iter_mut().zip(&items[..n]) {
        let bits = item.p[axis].to_bits() as i32;
        *key = bits ^ (((bits >> 31) as u32) >> 1) as i32;
    }
    let keys = &keys[..n];
    let mut sorted = [Item { p: [0.0; 3], i: 0 }; RANK_SORT];
    for (i, (&key, item)) in keys.iter().zip(&items[..n]).enumerate() {
        let before = keys[..i].iter().filter(|&&k| k <= key).count();
        let after = keys[i + 1..].iter().filter(|&&k| k < key).count();
        sorted[before + after] = *item;
    }
    items[..n].copy_from_slice(&sorted[..n]);
}

/// Orders a leaf's points by the same splits as the tree's, down to blocks of at most
/// [`BLOCK`] points (see [`split_blocks`]); `spread` is their extent.
fn order_blocks(items: &mut [Item], spread: [f32; 3]) {
    if items.len() <= BLOCK as usize {
        return;
    }
    let mid = median_split(items, spread);
    let (left, right) = items.split_at_mut(mid);
    for half in [left, right] {
        if half.len() > BLOCK as usize {
            let spread = extent(bounding_box(&*half));
            order_blocks(half, spread);
        }
    }
}

/// Appends a subtree built on its own, re-indexing its children; returns its root's index.
fn append(nodes: &mut Vec<Node>, sub: Vec<Node>) -> u32 {
    let offset = nodes.len() as u32;
    nodes.extend(sub.into_iter().map(|mut n| {
        if n.left != LEAF {
            n.left += offset;
            n.right += offset;
        }
        n
    }));
    offset
}

/// A leaf's moments from its points (two-pass, about the centroid).
fn leaf_moments(input: &Input<'_>, items: &[Item]) -> Moments {
    let n = items.len() as f64;
    let mut c = [0.0f64; 3];
    let mut g_mean = 0.0;
    for item in items {
        for a in 0..3 {
            c[a] += f64::from(item.p[a]);
        }
        g_mean += input.grey[item.i as usize];
    }
    for v in &mut c {
        *v /= n;
    }
    g_mean /= n;
    let mut about = Sums::default();
    for item in items {
        let d = [0, 1, 2].map(|a| f64::from(item.p[a]) - c[a]);
        about.add_point(d, input.grey[item.i as usize] - g_mean);
    }
    Moments {
        n: items.len() as u32,
        c,
        m2: about.dd,
        g_mean,
        g2: about.gg,
    }
}

/// Two sets of moments as one (Chan et al.'s pairwise update, exact up to rounding).
fn combine(a: &Moments, b: &Moments) -> Moments {
    let (na, nb) = (f64::from(a.n), f64::from(b.n));
    let n = na + nb;
    let delta = [b.c[0] - a.c[0], b.c[1] - a.c[1], b.c[2] - a.c[2]];
    let f = na * nb / n;
    let c = [
        a.c[0] + delta[0] * nb / n,
        a.c[1] + delta[1] * nb / n,
        a.c[2] + delta[2] * nb / n,
    ];
    let pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
    let mut m2 = [0.0; 6];
    for (k, (i, j)) in pairs.iter().enumerate() {
        m2[k] = a.m2[k] + b.m2[k] + f * delta[*i] * delta[*j];
    }
    let dg = b.g_mean - a.g_mean;
    Moments {
        n: a.n + b.n,
        c,
        m2,
        g_mean: a.g_mean + dg * nb / n,
        g2: a.g2 + b.g2 + f * dg * dg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every point's sums through the groups, in cloud order, and how many blocks went by
    /// their band (of those, how many were as wide as the ball) and by their leaves.
    fn all_sums(tree: &MomentTree, n: usize, r: f64, group: usize) -> (Vec<Sums>, [usize; 3]) {
        all_sums_by(tree, n, r, group, BandKernel::detect())
    }

    /// [`all_sums`] with the band summed by `kernel`.
    fn all_sums_by(
        tree: &MomentTree,
        n: usize,
        r: f64,
        group: usize,
        kernel: BandKernel,
    ) -> (Vec<Sums>, [usize; 3]) {
        let mut out = vec![None; n];
        let mut scratch = Scratch {
            kernel,
            ..Scratch::default()
        };
        let mut covered = 0;
        for g in tree.groups(group) {
            assert!(g.len as usize <= group.max(tree_leaf_max(tree)));
            covered += g.len as usize;
            tree.group_sums(g, r, &mut scratch, |i, s| {
                assert!(out[i].is_none(), "point {i} visited twice");
                out[i] = Some(*s);
            });
        }
        assert_eq!(covered, n);
        let sums = out
            .into_iter()
            .map(|s| s.expect("every point visited"))
            .collect();
        let [by_band, by_leaves] = scratch.paths;
        (sums, [by_band, scratch.wide, by_leaves])
    }

    fn tree_leaf_max(tree: &MomentTree) -> usize {
        tree.nodes
            .iter()
            .filter(|n| n.left == LEAF)
            .map(|n| (n.end - n.start) as usize)
            .max()
            .unwrap_or(0)
    }

    #[test]
    fn group_sums_equal_point_by_point_sums_and_memory_stays_in_budget() {
        // A wavy sheet with a grey pattern, a distant cluster, and duplicates.
        let mut points = Vec::new();
        let mut grey = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                let (x, z) = (i as f32 * 0.002, j as f32 * 0.002);
                points.push([x, 0.01 * (x * 40.0).sin(), z]);
                grey.push(f64::from((i * 7 + j * 3) % 11) / 10.0);
            }
        }
        for k in 0..50 {
            points.push([1.0 + 0.001 * k as f32, 0.5, -0.3]);
            grey.push(0.7);
        }
        points.extend([[0.05, 0.0, 0.05]; 300]);
        grey.extend([0.3; 300]);
        for leaf in [8, 32, 256] {
            let tree = MomentTree::build(&points, &grey, leaf);
            // With the features' outputs, well inside the 64 bytes per point of issue 6.
            assert!(
                tree.heap_bytes() / points.len() <= 40,
                "{} B/point",
                tree.heap_bytes() / points.len()
            );
            for r in [1e-16, 0.003, 0.01, 0.05, 2.0] {
                for group in [1, 32, 100] {
                    let (sums, [by_band, wide, by_leaves]) =
                        all_sums(&tree, points.len(), r, group);
                    // Every block by its band, some as wide as the ball on this 2 mm grid at
                    // 3 mm (no sure points); all by their leaves only where float32 cannot
                    // hold the bounds (r² below 10⁻³⁰).
                    if r < 1e-15 {
                        assert_eq!(by_band, 0, "r {r}");
                        assert!(by_leaves > 0, "r {r}");
                    } else {
                        assert_eq!(by_leaves, 0, "r {r}: {by_band} by the band");
                        assert!(by_band > 0, "r {r}");
                    }
                    if r == 0.003 && group > 1 {
                        assert!(
                            wide > 0,
                            "r {r}, group {group}: no block as wide as the ball"
                        );
                    }
                    for (k, (&q, s)) in points.iter().zip(&sums).enumerate() {
                        let mut b = Sums::default();
                        for (p, g) in points.iter().zip(&grey) {
                            let d = [0, 1, 2].map(|a| f64::from(p[a]) - f64::from(q[a]));
                            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r * r {
                                b.add_point(d, g - grey[k]);
                            }
                        }
                        assert_eq!(s.n, b.n, "count at {k}, r {r}, leaf {leaf}");
                        let scale = r * r * f64::from(b.n);
                        let close = |x: f64, y: f64, s: f64| (x - y).abs() <= 1e-12 * s;
                        for a in 0..3 {
                            assert!(close(s.d[a], b.d[a], r * f64::from(b.n)), "{s:?} {b:?}");
                        }
                        for a in 0..6 {
                            assert!(close(s.dd[a], b.dd[a], scale), "{s:?} {b:?}");
                        }
                        assert!(close(s.g, b.g, f64::from(b.n)), "{s:?} {b:?}");
                        assert!(close(s.gg, b.gg, f64::from(b.n)), "{s:?} {b:?}");
                    }
                }
            }
        }
    }

    /// Uniform numbers in [−0.5, 0.5) from `seed`.
    fn centred_random(seed: u64) -> impl FnMut() -> f64 {
        let mut next = crate::texture::xorshift(seed);
        move || (next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_lanes_give_each_querys_fused_member_sums_bit_for_bit() {
        let Some(v3) = pulp::x86::V3::try_new() else {
            println!("skipped: this CPU has no AVX2 and FMA");
            return;
        };
        let mut random = centred_random(0x9e37_79b9_7f4a_7c15);
        let r = 0.25f64;
        let r2 = r * r;
        // Every number of queries a block can have passes of four for, so that each grey
        // pass (one to four passes' masks at a time) and the lanes past the queries are met.
        for queries in [1, 3, 4, 5, 8, 13, 16, 17, 24, 29, 32] {
            let mut lanes = Lanes::empty();
            for l in 0..queries {
                for a in 0..3 {
                    // On a grid of 1/64, so that points at exact offsets below are exact.
                    lanes.xyz[a][l] = (random() * 16.0).round() / 64.0;
                }
                lanes.grey[l] = random();
            }
            // Random points around the queries, about half of them in each ball, and points
            // exactly on a sphere (|d|² = r², which is in) or at a query (zero offsets).
            let mut band = Band::default();
            let len = 600;
            band.reserve(len, BandKernel::Lanes(pulp::Arch::V3(v3)));
            for i in 0..len {
                let l = i % queries;
                let p = match i % 7 {
                    0 => [lanes.xyz[0][l] + r, lanes.xyz[1][l], lanes.xyz[2][l]],
                    1 => [lanes.xyz[0][l], lanes.xyz[1][l], lanes.xyz[2][l] - r],
                    2 => [lanes.xyz[0][l], lanes.xyz[1][l], lanes.xyz[2][l]],
                    _ => [random() * 0.7, random() * 0.7, random() * 0.7],
                };
                for a in 0..3 {
                    band.xyz[a][i] = p[a];
                }
                band.grey[i] = random();
            }
            let mut out = LaneSums::default();
            BandSums::run(v3, &mut band, len, &lanes, queries, r2, &mut out);
            let mut members = 0;
            for l in 0..queries {
                // The query's members in the band's order, by the one float64 test, every
                // product by `f64::mul_add`.
                let mut e = Sums::default();
                for i in 0..len {
                    let o = [0, 1, 2].map(|a| band.xyz[a][i] - lanes.xyz[a][l]);
                    if o[0] * o[0] + o[1] * o[1] + o[2] * o[2] > r2 {
                        continue;
                    }
                    let g = band.grey[i];
                    e.n += 1;
                    for a in 0..3 {
                        e.d[a] += o[a];
                    }
                    let pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
                    for (sum, (a, b)) in e.dd.iter_mut().zip(pairs) {
                        *sum = o[a].mul_add(o[b], *sum);
                    }
                    e.g += g;
                    e.gg = g.mul_add(g, e.gg);
                }
                members += e.n;
                let lane = out.lane(l);
                let bits = |s: &Sums| {
                    let mut v = vec![u64::from(s.n), s.g.to_bits(), s.gg.to_bits()];
                    v.extend(s.d.iter().chain(&s.dd).map(|x| x.to_bits()));
                    v
                };
                assert_eq!(bits(&lane), bits(&e), "{queries} queries, lane {l}");
            }
            let share = f64::from(members) / (len * queries) as f64;
            assert!(share > 0.3 && share < 0.7, "{share}");
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_gather_finds_the_scalar_loops_sure_points_and_band() {
        let Some(v3) = pulp::x86::V3::try_new() else {
            println!("skipped: this CPU has no AVX2 and FMA");
            return;
        };
        // A cloud of 1,003 points (the last leaf ends short of eight at the tree's end, where
        // the gather pads), grey values at random.
        let mut random = centred_random(0xbb67_ae85_84ca_a73b);
        let points: Vec<[f32; 3]> = (0..1003)
            .map(|_| [random() as f32, random() as f32, 0.2 * random() as f32])
            .collect();
        let grey: Vec<f64> = (0..points.len()).map(|_| random() + 0.5).collect();
        let tree = MomentTree::build(&points, &grey, 16);
        let leaves: Vec<(u32, u32)> = tree
            .nodes
            .iter()
            .filter(|n| n.left == LEAF)
            .map(|n| (n.start, n.end))
            .collect();
        assert!(leaves.iter().any(|l| (l.1 - l.0) % 8 != 0), "no short leaf");
        assert!(leaves.iter().any(|l| l.1 as usize == points.len()));
        let kernel = BandKernel::Lanes(pulp::Arch::V3(v3));
        for (centre, inner, outer) in [
            ([0.0f32, 0.0, 0.0], 0.2, 0.3),
            ([0.31, -0.12, 0.05], 0.12, 0.4),
            ([-0.4, 0.4, 0.0], 0.0, 0.25),
            ([0.1, 0.1, 0.1], 0.5, 0.9),
        ] {
            let c64 = centre.map(f64::from);
            let gm = 0.45;
            let Some(bounds) = Prefilter::band(inner, outer) else {
                panic!("no bounds for {inner}, {outer}");
            };
            // Every leaf, the last included; and every other one.
            for ranges in [leaves.clone(), leaves.iter().copied().step_by(2).collect()] {
                let candidates: usize = ranges.iter().map(|r| (r.1 - r.0) as usize).sum();
                let mut band = Band::default();
                band.reserve(candidates + GATHER, kernel);
                let gather = Gather {
                    simd: v3,
                    tree: &tree,
                    ranges: &ranges,
                    centre: (c64, gm),
                    bounds,
                    band: &mut band,
                };
                let (sums, count) = pulp::Simd::vectorize(v3, gather);
                // The scalar loop of `block_sums`.
                let mut expected = Sums::default();
                let mut want = Band::default();
                want.reserve(candidates + GATHER, kernel);
                for a in 0..3 {
                    want.xyz[a].resize(candidates + GATHER, 0.0);
                }
                let mut n = 0;
                for &(start, end) in &ranges {
                    let (start, end) = (start as usize, end as usize);
                    for from in (start..end).step_by(64) {
                        let to = (from + 64).min(end);
                        let xyz = [0, 1, 2].map(|a| &tree.xyz[a][from..to]);
                        let (sure, maybe) = sure_and_maybe(xyz, centre, bounds);
                        tree.add_bits(sure, from..to, c64, gm, &mut expected);
                        let out = (&mut want.xyz, &mut want.grey[..]);
                        let source = (&tree.xyz, &tree.grey[..]);
                        n += copy_points(source, maybe & !sure, from, out, n, (f64::from, gm));
                    }
                }
                // Some points sure (none where the block is as wide as the ball), some in the band.
                assert!(n > 0, "{centre:?}: nothing in the band");
                assert_eq!(expected.n > 0, inner > 0.0, "{centre:?}: {expected:?}");
                assert_eq!(count, n, "{centre:?}");
                for a in 0..3 {
                    assert_eq!(band.xyz[a][..n], want.xyz[a][..n], "{centre:?}");
                }
                assert_eq!(band.grey[..n], want.grey[..n], "{centre:?}");
                assert_eq!(sums.n, expected.n, "{centre:?}");
                let scale = outer * outer * f64::from(expected.n);
                let close = |x: f64, y: f64, s: f64| (x - y).abs() <= 1e-13 * s;
                for a in 0..3 {
                    assert!(close(
                        sums.d[a],
                        expected.d[a],
                        outer * f64::from(expected.n)
                    ));
                }
                for a in 0..6 {
                    assert!(
                        close(sums.dd[a], expected.dd[a], scale),
                        "{sums:?} {expected:?}"
                    );
                }
                let n_sure = f64::from(expected.n);
                assert!(close(sums.g, expected.g, n_sure), "{sums:?} {expected:?}");
                assert!(close(sums.gg, expected.gg, n_sure), "{sums:?} {expected:?}");
            }
        }
    }

    #[test]
    fn avx512_passes_narrowed_to_their_queries_find_the_same_members() {
        let Some(v4) = pulp::x86::V4::try_new() else {
            println!("skipped: this CPU has no AVX-512");
            return;
        };
        let mut random = centred_random(0x6a09_e667_f3bc_c908);
        let r = 0.25f64;
        let r2 = r * r;
        // Clustered queries (each pass narrowed), spread ones (the whole band), one pass.
        for (queries, spread) in [
            (32, 0.1),
            (29, 0.1),
            (13, 0.1),
            (9, 0.1),
            (32, 0.7),
            (8, 0.1),
        ] {
            let mut lanes = Lanes::empty();
            for l in 0..queries {
                for a in 0..3 {
                    // On a grid of 1/256, so that points at exact offsets below are exact.
                    lanes.xyz[a][l] = (random() * spread * 256.0).round() / 256.0;
                }
                lanes.grey[l] = random();
            }
            // Points exactly on a query's sphere (in), a hair beyond it (out), at a query,
            // and at random around the queries, some sure to be in every ball and some in none.
            let mut band = Band::default();
            let len = 900;
            band.reserve(len + GATHER, BandKernel::Lanes(pulp::Arch::V4(v4)));
            for i in 0..len {
                let l = i % queries;
                let q = [0, 1, 2].map(|a| lanes.xyz[a][l]);
                let p = match i % 6 {
                    0 => [q[0] + r, q[1], q[2]],
                    1 => [q[0], q[1], q[2] - r],
                    2 => [q[0], q[1] + r + f64::powi(2.0, -40), q[2]],
                    3 => q,
                    _ => [random() * 0.9, random() * 0.9, random() * 0.9],
                };
                for a in 0..3 {
                    band.xyz[a][i] = p[a];
                }
                band.grey[i] = random();
            }
            let mut out = LaneSums::default();
            BandSums::run(v4, &mut band, len, &lanes, queries, r2, &mut out);
            for l in 0..queries {
                // The query's members by the one float64 test, their sums about the query.
                let mut e = Sums::default();
                for i in 0..len {
                    let o = [0, 1, 2].map(|a| band.xyz[a][i] - lanes.xyz[a][l]);
                    if o[0] * o[0] + o[1] * o[1] + o[2] * o[2] <= r2 {
                        e.add_point(o, band.grey[i]);
                    }
                }
                let lane = out.lane(l);
                assert_eq!(lane.n, e.n, "{queries} queries, lane {l}");
                assert!(e.n >= 50, "{}", e.n);
                let n = f64::from(e.n);
                let close = |x: f64, y: f64, scale: f64| (x - y).abs() <= 1e-12 * scale;
                for a in 0..3 {
                    assert!(close(lane.d[a], e.d[a], r * n), "{lane:?} {e:?}");
                }
                for a in 0..6 {
                    assert!(close(lane.dd[a], e.dd[a], r2 * n), "{lane:?} {e:?}");
                }
                assert!(
                    close(lane.g, e.g, n) && close(lane.gg, e.gg, n),
                    "{lane:?} {e:?}"
                );
            }
        }
    }

    /// Every kernel this CPU can run, the per-query one first.
    fn kernels() -> Vec<(&'static str, BandKernel)> {
        let mut k = vec![
            ("per query", BandKernel::PerQuery),
            ("lanes, scalar", BandKernel::Lanes(pulp::Arch::Scalar)),
        ];
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(v3) = pulp::x86::V3::try_new() {
                k.push(("lanes, AVX2", BandKernel::Lanes(pulp::Arch::V3(v3))));
            }
            if let Some(v4) = pulp::x86::V4::try_new() {
                k.push(("lanes, AVX-512", BandKernel::Lanes(pulp::Arch::V4(v4))));
            }
        }
        k
    }

    #[test]
    fn every_band_kernel_gives_the_same_sums() {
        // A noisy wavy sheet (the band's points at every distance from the sphere), with
        // duplicates, so that blocks of every size occur.
        let mut points = Vec::new();
        let mut grey = Vec::new();
        let mut next = crate::texture::xorshift(0x2545_f491_4f6c_dd1d);
        let mut noise = || (next() >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
        for i in 0..70 {
            for j in 0..70 {
                let (x, z) = (i as f32 * 0.0021, j as f32 * 0.0019);
                points.push([
                    x + 0.0004 * noise(),
                    0.01 * (x * 40.0).sin() + 0.0005 * noise(),
                    z,
                ]);
                grey.push(f64::from(noise() + 0.5));
            }
        }
        points.extend([[0.07, 0.0, 0.07]; 40]);
        grey.extend([0.25; 40]);
        let found = kernels();
        println!(
            "kernels: {:?}",
            found.iter().map(|k| k.0).collect::<Vec<_>>()
        );
        for leaf in [16, 32, 64] {
            let tree = MomentTree::build(&points, &grey, leaf);
            for r in [0.006, 0.02, 0.05] {
                let (per_query, [by_band, _, by_leaves]) =
                    all_sums_by(&tree, points.len(), r, 64, found[0].1);
                assert!(
                    by_band > 0 && by_leaves == 0,
                    "r {r}: {by_band} / {by_leaves}"
                );
                let mut lanes_blocks = None;
                for &(name, kernel) in &found[1..] {
                    let (sums, [lane_blocks, wide, _]) =
                        all_sums_by(&tree, points.len(), r, 64, kernel);
                    // Blocks of up to 32 queries, so fewer blocks than the per-query 8; at
                    // the smallest radius some as wide as the ball (their band without sure
                    // points, against the per-query kernel's narrower blocks).
                    assert!(
                        lane_blocks < by_band,
                        "{name}, r {r}: {lane_blocks} / {by_band}"
                    );
                    if r < 0.01 {
                        assert!(wide > 0, "{name}, r {r}: no block as wide as the ball");
                    }
                    // The same members; the sums to rounding (the blocks' shared sums are
                    // taken over other blocks than the per-query kernel's).
                    for (k, (a, b)) in per_query.iter().zip(&sums).enumerate() {
                        assert_eq!(a.n, b.n, "{name}, point {k}, r {r}, leaf {leaf}");
                        let n = f64::from(a.n);
                        let close = |x: f64, y: f64, s: f64| (x - y).abs() <= 1e-12 * s;
                        for i in 0..3 {
                            assert!(close(a.d[i], b.d[i], r * n), "{name}: {a:?} {b:?}");
                        }
                        for i in 0..6 {
                            assert!(close(a.dd[i], b.dd[i], r * r * n), "{name}: {a:?} {b:?}");
                        }
                        assert!(
                            close(a.g, b.g, n) && close(a.gg, b.gg, n),
                            "{name}: {a:?} {b:?}"
                        );
                    }
                    // Every lanes kernel, the same blocks (on AVX-512 the sure points are
                    // summed eight at a time, so their sums differ in rounding only).
                    assert_eq!(
                        *lanes_blocks.get_or_insert(lane_blocks),
                        lane_blocks,
                        "{name}, r {r}"
                    );
                }
            }
        }
    }

    #[test]
    fn blocks_whose_bounds_float32_cannot_hold_go_by_their_leaves() {
        // Points 2.5·10¹⁴ apart on a line (a cloud in absurd units): r² = 9·10²⁸ is within
        // float32's range, but every block's r + ρ is beyond 10¹⁵, so no block has a band;
        // each ball holds the point and its neighbours on either side.
        let points: Vec<[f32; 3]> = (0..16).map(|k| [k as f32 * 2.5e14, 0.0, 0.0]).collect();
        let grey: Vec<f64> = (0..16).map(|k| f64::from(k % 5) / 4.0).collect();
        let r = 3e14;
        let tree = MomentTree::build(&points, &grey, 16);
        for (name, kernel) in kernels() {
            let (sums, [by_band, _, by_leaves]) = all_sums_by(&tree, points.len(), r, 64, kernel);
            assert_eq!(by_band, 0, "{name}");
            assert!(by_leaves > 0, "{name}");
            for (k, s) in sums.iter().enumerate() {
                let neighbours: Vec<usize> = (k.saturating_sub(1)..(k + 2).min(16)).collect();
                assert_eq!(s.n as usize, neighbours.len(), "{name}, point {k}");
                let x = |j: usize| f64::from(points[j][0]);
                let d: f64 = neighbours.iter().map(|&j| x(j) - x(k)).sum();
                assert!((s.d[0] - d).abs() <= 1e-12 * r, "{name}, point {k}: {s:?}");
                let g: f64 = neighbours.iter().map(|&j| grey[j] - grey[k]).sum();
                assert!((s.g - g).abs() <= 1e-12, "{name}, point {k}: {s:?}");
            }
        }
    }

    #[test]
    fn boxes_are_tight_and_the_nodes_are_allocated_once() {
        // Distinct points: the node count is exactly `node_count`'s, in one allocation; with
        // a heap of identical points (one leaf whatever its size) and a few outliers (which a
        // sample of the points can miss), at most that many.
        let distinct: Vec<[f32; 3]> = (0..(PARALLEL_BUILD + 4321))
            .map(|k| {
                let t = k as f32 * 0.61;
                [t.sin(), (t * 0.7).cos() * 0.3, (k % 89) as f32 * 0.002]
            })
            .collect();
        let mut heaped = vec![[0.25f32, 0.5, 0.75]; 3000];
        heaped.extend([[0.3f32, 0.5, 0.75], [0.25, 0.1, 0.75], [0.25, 0.5, 0.0]]);
        for (points, exact) in [(distinct, true), (heaped, false)] {
            let grey: Vec<f64> = (0..points.len()).map(|k| (k % 7) as f64 / 6.0).collect();
            for leaf in [16, 32, 256] {
                let tree = MomentTree::build(&points, &grey, leaf);
                let count = node_count(points.len(), leaf);
                if exact {
                    assert_eq!(tree.nodes.len(), count, "leaf {leaf}");
                } else {
                    assert!(tree.nodes.len() < count, "leaf {leaf}");
                }
                assert_eq!(tree.nodes.capacity(), count, "leaf {leaf}: grown after all");
                for node in &tree.nodes {
                    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
                    for i in node.start as usize..node.end as usize {
                        for a in 0..3 {
                            lo[a] = lo[a].min(tree.xyz[a][i]);
                            hi[a] = hi[a].max(tree.xyz[a][i]);
                        }
                    }
                    assert_eq!((node.lo, node.hi), (lo, hi), "leaf {leaf}");
                }
                // The outliers are split off: no leaf holds more than its size but the heap's.
                let big = tree.nodes.iter().filter(|n| n.left == LEAF);
                let big = big.filter(|n| (n.end - n.start) as usize > leaf);
                for n in big {
                    let first = [0, 1, 2].map(|a| tree.xyz[a][n.start as usize]);
                    for i in n.start as usize..n.end as usize {
                        assert_eq!([0, 1, 2].map(|a| tree.xyz[a][i]), first);
                    }
                }
            }
        }
    }

    #[test]
    fn nodes_and_blocks_come_in_whole_eights() {
        // A cloud of 8k points (k not a power of two): every node, every leaf's inner block
        // and every block of every group is a multiple of eight points, so the lanes' passes
        // are full; with 8k + 5 points, all but the nodes on one path.
        assert_eq!(
            (cut(40), cut(48), cut(56), cut(15), cut(9)),
            (16, 24, 24, 7, 4)
        );
        for extra in [0usize, 5] {
            let len = 8 * 1237 + extra;
            let points: Vec<[f32; 3]> = (0..len)
                .map(|k| {
                    let t = k as f32 * 0.37;
                    [t.sin(), (t * 1.3).cos(), (k % 101) as f32 * 0.003]
                })
                .collect();
            let grey = vec![0.5; len];
            for leaf in [16, 32, 48] {
                let tree = MomentTree::build(&points, &grey, leaf);
                let odd = tree.nodes.iter().filter(|n| (n.end - n.start) % 8 != 0);
                let depth = (len as f64).log2().ceil() as usize;
                assert!(
                    odd.count() <= if extra == 0 { 0 } else { depth },
                    "leaf {leaf}, {len} points"
                );
                for group in tree.groups(64) {
                    let g = &tree.nodes[group.node as usize];
                    let mut blocks = Vec::new();
                    split_blocks(g.start, g.end, LANES as u32, &mut blocks);
                    let mut inner = Vec::new();
                    split_blocks(g.start, g.end, BLOCK, &mut inner);
                    if (g.end - g.start).is_multiple_of(8) {
                        assert!(blocks.iter().all(|&(a, b)| (b - a) % 8 == 0), "{blocks:?}");
                        assert!(inner.iter().all(|&(a, b)| b - a == BLOCK), "{inner:?}");
                    }
                }
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn rank_sort_is_a_stable_sort_by_total_order(
            values in proptest::collection::vec(
                proptest::prop_oneof![
                    (-1.0f32..1.0),
                    proptest::strategy::Just(0.0f32),
                    proptest::strategy::Just(-0.0f32),
                    proptest::strategy::Just(0.25f32),
                    proptest::strategy::Just(-7.5f32),
                    proptest::strategy::Just(f32::MIN_POSITIVE),
                ],
                0..=RANK_SORT,
            ),
            axis in 0usize..3,
        ) {
            // Ties (and −0 against +0) included: the order is a stable sort's by `total_cmp`.
            let mut items: Vec<Item> = values
                .iter()
                .zip(0u32..)
                .map(|(&v, i)| {
                    let mut p = [i as f32; 3];
                    p[axis] = v;
                    Item { p, i }
                })
                .collect();
            let mut expected = items.clone();
            expected.sort_by(|a, b| a.p[axis].total_cmp(&b.p[axis]));
            rank_sort(&mut items, axis);
            let order = |v: &[Item]| v.iter().map(|it| it.i).collect::<Vec<_>>();
            proptest::prop_assert_eq!(order(&items), order(&expected));
        }
    }

    #[test]
    fn a_parallel_build_gives_the_same_tree_as_a_serial_one() {
        // Big enough for the parallel branch: compare with a tree built under one thread.
        let n = 3 * PARALLEL_BUILD;
        let points: Vec<[f32; 3]> = (0..n)
            .map(|k| {
                let t = k as f32 * 0.37;
                [t.sin(), (t * 1.3).cos(), (k % 97) as f32 * 0.01]
            })
            .collect();
        let grey: Vec<f64> = (0..n).map(|k| (k % 13) as f64 / 12.0).collect();
        let parallel = MomentTree::build(&points, &grey, 32);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let serial = pool.install(|| MomentTree::build(&points, &grey, 32));
        assert_eq!(parallel.order, serial.order);
        assert_eq!(parallel.nodes.len(), serial.nodes.len());
        for (a, b) in parallel.nodes.iter().zip(&serial.nodes) {
            assert_eq!(
                (a.start, a.end, a.left, a.right),
                (b.start, b.end, b.left, b.right)
            );
            assert_eq!(a.moments.n, b.moments.n);
        }
        // Every child range lies within its parent's, and the root covers everything.
        let root = &parallel.nodes[0];
        assert_eq!((root.start, root.end), (0, n as u32));
        for node in &parallel.nodes {
            if node.left != LEAF {
                let (l, r) = (
                    &parallel.nodes[node.left as usize],
                    &parallel.nodes[node.right as usize],
                );
                assert_eq!((l.start, l.end, r.end), (node.start, r.start, node.end));
            }
        }
    }
}
