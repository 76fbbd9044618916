//! The queries: a group's shared descent, its blocks and their sums (see the parent module).

use super::*;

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

/// [`MomentTree::group_sums`] as an operation that [`pulp::Simd::vectorize`] compiles for an
/// instruction set (AVX2: see [`MomentTree::group_sums`]).
#[cfg(target_arch = "x86_64")]
struct GroupSums<'a, F> {
    tree: &'a MomentTree,
    group: Group,
    radius_m: f64,
    scratch: &'a mut Scratch,
    visit: F,
}

#[cfg(target_arch = "x86_64")]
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
    /// the compiler vectorises, `tzcnt` and `shrx` natively).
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
    pub(super) fn add_bits(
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
pub(super) fn add_bits(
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
pub(super) fn classify_leaves(
    boxes: &[Vec<f32>; 6],
    q: [f32; 3],
    pre: Prefilter,
    verdicts: &mut [u8],
) {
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
