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
//! Membership is exact: a box is "inside" when its farthest corner passes the same float64
//! test, and since every coordinate difference of f32 values is exact in f64 and rounding is
//! monotone, every point in it passes too (likewise "outside" with the nearest corner). Only
//! the sums' rounding differs from point-by-point accumulation (relative 1e-15).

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

/// The tree: points permuted into node order, their grey values, the nodes.
pub(crate) struct MomentTree {
    points: Vec<[f32; 3]>,
    grey: Vec<f64>,
    nodes: Vec<Node>,
}

const LEAF: u32 = u32::MAX;

/// Smallest leaf the tree uses.
pub(crate) const MIN_LEAF: usize = 16;

impl MomentTree {
    /// Builds the tree with at most `leaf_size` points per leaf (at least [`MIN_LEAF`]: smaller
    /// leaves would spend more memory on nodes than the budget of 64 bytes per point allows).
    pub fn build(points: &[[f32; 3]], grey: &[f64], leaf_size: usize) -> MomentTree {
        let leaf_size = leaf_size.max(MIN_LEAF);
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / leaf_size + 2);
        if !points.is_empty() {
            build_node(points, &mut order, 0, leaf_size, &mut nodes);
        }
        let points_sorted: Vec<[f32; 3]> = order.iter().map(|&i| points[i as usize]).collect();
        let grey_sorted: Vec<f64> = order.iter().map(|&i| grey[i as usize]).collect();
        let mut tree = MomentTree {
            points: points_sorted,
            grey: grey_sorted,
            nodes,
        };
        if !tree.nodes.is_empty() {
            tree.fill_moments(0);
        }
        tree
    }

    /// Moments bottom-up: leaves from their points (two-pass, about the centroid), inner
    /// nodes by the exact parallel-axis combination of their children.
    fn fill_moments(&mut self, k: usize) -> Moments {
        let node = self.nodes[k];
        let m = if node.left == LEAF {
            let (s, e) = (node.start as usize, node.end as usize);
            let n = (e - s) as f64;
            let mut c = [0.0f64; 3];
            let mut g_mean = 0.0;
            for i in s..e {
                for a in 0..3 {
                    c[a] += f64::from(self.points[i][a]);
                }
                g_mean += self.grey[i];
            }
            for v in &mut c {
                *v /= n;
            }
            g_mean /= n;
            let mut m2 = [0.0f64; 6];
            let mut g2 = 0.0;
            for i in s..e {
                let d = [
                    f64::from(self.points[i][0]) - c[0],
                    f64::from(self.points[i][1]) - c[1],
                    f64::from(self.points[i][2]) - c[2],
                ];
                m2[0] += d[0] * d[0];
                m2[1] += d[0] * d[1];
                m2[2] += d[0] * d[2];
                m2[3] += d[1] * d[1];
                m2[4] += d[1] * d[2];
                m2[5] += d[2] * d[2];
                let dg = self.grey[i] - g_mean;
                g2 += dg * dg;
            }
            Moments {
                n: (e - s) as u32,
                c,
                m2,
                g_mean,
                g2,
            }
        } else {
            let a = self.fill_moments(node.left as usize);
            let b = self.fill_moments(node.right as usize);
            combine(&a, &b)
        };
        self.nodes[k].moments = m;
        m
    }

    /// The sums over the ball of `radius_m` around `q` (grey `gq`).
    #[inline]
    pub fn ball_sums(&self, q: [f32; 3], gq: f64, radius_m: f64) -> Sums {
        let mut s = Sums::default();
        if self.nodes.is_empty() {
            return s;
        }
        let r2 = radius_m * radius_m;
        let q64 = [f64::from(q[0]), f64::from(q[1]), f64::from(q[2])];
        // Median splits keep the depth under 33 for 2^32 points; the DFS stack needs one slot
        // per level plus one.
        let mut stack = [0u32; 96];
        let mut top = 1usize;
        stack[0] = 0;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            let (mut near, mut far) = (0.0f64, 0.0f64);
            for a in 0..3 {
                let lo = f64::from(node.lo[a]) - q64[a];
                let hi = f64::from(node.hi[a]) - q64[a];
                let nearest = if lo > 0.0 {
                    lo
                } else if hi < 0.0 {
                    hi
                } else {
                    0.0
                };
                near += nearest * nearest;
                let farthest = lo.abs().max(hi.abs());
                far += farthest * farthest;
            }
            if near > r2 {
                continue;
            }
            if far <= r2 {
                let m = &node.moments;
                let n = f64::from(m.n);
                let e = [m.c[0] - q64[0], m.c[1] - q64[1], m.c[2] - q64[2]];
                let dg = m.g_mean - gq;
                s.n += m.n;
                s.d[0] += n * e[0];
                s.d[1] += n * e[1];
                s.d[2] += n * e[2];
                s.dd[0] += m.m2[0] + n * e[0] * e[0];
                s.dd[1] += m.m2[1] + n * e[0] * e[1];
                s.dd[2] += m.m2[2] + n * e[0] * e[2];
                s.dd[3] += m.m2[3] + n * e[1] * e[1];
                s.dd[4] += m.m2[4] + n * e[1] * e[2];
                s.dd[5] += m.m2[5] + n * e[2] * e[2];
                s.g += n * dg;
                s.gg += m.g2 + n * dg * dg;
                continue;
            }
            if node.left == LEAF {
                self.scan(node, q64, gq, r2, &mut s);
            } else if top + 2 <= stack.len() {
                stack[top] = node.left;
                stack[top + 1] = node.right;
                top += 2;
            } else {
                // Unreachable with median splits; stay correct anyway: test the node's points.
                self.scan(node, q64, gq, r2, &mut s);
            }
        }
        s
    }

    /// Adds the node's points that pass the exact float64 test, one by one.
    #[inline]
    fn scan(&self, node: &Node, q64: [f64; 3], gq: f64, r2: f64, s: &mut Sums) {
        for i in node.start as usize..node.end as usize {
            let p = self.points[i];
            let d = [
                f64::from(p[0]) - q64[0],
                f64::from(p[1]) - q64[1],
                f64::from(p[2]) - q64[2],
            ];
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2 {
                s.add_point(d, self.grey[i] - gq);
            }
        }
    }

    /// Bytes held (for the memory budget).
    #[cfg(test)]
    pub fn heap_bytes(&self) -> usize {
        self.points.len() * std::mem::size_of::<[f32; 3]>()
            + self.grey.len() * std::mem::size_of::<f64>()
            + self.nodes.len() * std::mem::size_of::<Node>()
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

/// Builds the subtree over `order[start..end]`, splitting at the median of the widest axis;
/// returns its index.
fn build_node(
    points: &[[f32; 3]],
    order: &mut [u32],
    start: usize,
    leaf_size: usize,
    nodes: &mut Vec<Node>,
) -> u32 {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for &i in order.iter() {
        let p = points[i as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let index = nodes.len() as u32;
    nodes.push(Node {
        lo,
        hi,
        start: start as u32,
        end: (start + order.len()) as u32,
        left: LEAF,
        right: LEAF,
        moments: Moments::default(),
    });
    let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    // Identical points cannot be split further: they stay one leaf whatever its size.
    if order.len() <= leaf_size || extent.iter().all(|&e| e == 0.0) {
        return index;
    }
    let axis = (0..3)
        .max_by(|&a, &b| extent[a].total_cmp(&extent[b]))
        .unwrap_or(0);
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        points[a as usize][axis].total_cmp(&points[b as usize][axis])
    });
    let (left_half, right_half) = order.split_at_mut(mid);
    let left = build_node(points, left_half, start, leaf_size, nodes);
    let right = build_node(points, right_half, start + mid, leaf_size, nodes);
    nodes[index as usize].left = left;
    nodes[index as usize].right = right;
    index
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ball_sums_equal_point_by_point_sums_and_memory_stays_in_budget() {
        // A wavy sheet with a grey pattern, and duplicates.
        let mut points = Vec::new();
        let mut grey = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                let (x, z) = (i as f32 * 0.002, j as f32 * 0.002);
                points.push([x, 0.01 * (x * 40.0).sin(), z]);
                grey.push(f64::from((i * 7 + j * 3) % 11) / 10.0);
            }
        }
        points.extend([[0.05, 0.0, 0.05]; 40]);
        grey.extend([0.3; 40]);
        for leaf in [8, 32, 256] {
            let tree = MomentTree::build(&points, &grey, leaf);
            // With the features' outputs, well inside the 64 bytes per point of issue 6.
            assert!(
                tree.heap_bytes() / points.len() <= 48,
                "{} B/point",
                tree.heap_bytes() / points.len()
            );
            for (k, &q) in points.iter().enumerate().step_by(37) {
                for r in [0.003, 0.01, 0.05] {
                    let s = tree.ball_sums(q, grey[k], r);
                    let mut b = Sums::default();
                    for (p, g) in points.iter().zip(&grey) {
                        let d = [0, 1, 2].map(|a| f64::from(p[a]) - f64::from(q[a]));
                        if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r * r {
                            b.add_point(d, g - grey[k]);
                        }
                    }
                    assert_eq!(s.n, b.n, "count at {k}, r {r}");
                    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * (1.0 + y.abs());
                    for a in 0..3 {
                        assert!(close(s.d[a], b.d[a]), "{:?} {:?}", s.d, b.d);
                    }
                    for a in 0..6 {
                        assert!(close(s.dd[a], b.dd[a]), "{:?} {:?}", s.dd, b.dd);
                    }
                    assert!(close(s.g, b.g) && close(s.gg, b.gg));
                }
            }
        }
    }
}
