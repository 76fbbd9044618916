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
//! each, [`band_sums`]), each pass first narrowed to its own queries ([`band_sums_v4`](avx512::band_sums_v4)); with
//! AVX2 and FMA the same blocks sort their leaves eight points at a time too ([`Gather`]),
//! pass the band once per four queries ([`band_sums_v3`](avx2::band_sums_v3)), and the whole of a group's work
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
//!
//! Here: the sums, the tree's nodes and the per-thread buffers; in `build` the tree's build, in
//! `query` the groups' descents and their blocks, in `gather` a block's sort of its crossed
//! leaves, in `band` the band's sums (the lanes, and the kernel choice), in `prefilter` the
//! float32 bounds. Each instruction set's kernels have a module of their own: `avx2` and
//! `avx512` (x86-64 only); the scalar path is the generic code in `band`, `gather` and `query`,
//! complete on every architecture. [`crate::texture::kernel`] picks one for the process.

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod band;
mod build;
mod gather;
mod prefilter;
mod query;
#[cfg(test)]
mod tests;

use band::*;
use gather::*;
use prefilter::*;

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
    /// One block's verdict per crossed leaf (see [`classify_leaves`](query::classify_leaves)).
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
