//! A block's gather: its crossed leaves' points sorted into the sure points (summed once for
//! the block) and the band (copied out for the lanes), eight points at a time.

#[cfg(target_arch = "x86_64")]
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
pub(super) fn gather_slices<'a>(
    tree: &'a MomentTree,
    band: &'a mut Band,
) -> (Source<'a>, [&'a mut [f64]; 4]) {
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
pub(super) struct Source<'a> {
    xyz: [&'a [f32]; 3],
    grey: &'a [f64],
}

#[cfg(target_arch = "x86_64")]
impl Source<'_> {
    /// The eight points from `from` (of which the first `len` are wanted): read even past a
    /// leaf's end (the next leaf's, which the caller masks off), padded with zeros only at the
    /// end of the tree.
    #[inline(always)]
    pub(super) fn eight(&self, from: usize, len: usize) -> ([[f32; 8]; 3], [f64; 8]) {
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
