//! The tree's build: median splits of the widest axis, leaves ordered into blocks, moments
//! filled bottom-up.

use rayon::prelude::*;

use super::*;

/// Subtrees at least this big are built in parallel.
pub(super) const PARALLEL_BUILD: usize = 1 << 12;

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
}

/// What the build reads.
struct Input<'a> {
    grey: &'a [f64],
    leaf_size: usize,
}

/// A point and its cloud index, as the build moves them.
#[derive(Debug, Clone, Copy)]
pub(super) struct Item {
    pub(super) p: [f32; 3],
    pub(super) i: u32,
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
pub(super) fn node_count(len: usize, leaf_size: usize) -> usize {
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
pub(super) const RANK_SORT: usize = 32;

/// Sorts at most [`RANK_SORT`] items by their coordinate on `axis` (in `f32::total_cmp`'s
/// order, ties by position), each moved once to its rank, counted against all the others.
/// The leaves' inner order splits thousands of slices of 16 and 32 points: there a selection
/// ends in an insertion sort whose moves were a fifth of the tree's build (one thread); the
/// counts are branch-free comparisons of integer keys, which the compiler vectorises.
pub(super) fn rank_sort(items: &mut [Item], axis: usize) {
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
