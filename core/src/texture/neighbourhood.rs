//! Radius neighbourhoods through a `kiddo` KD tree, for a fixed set of bucket sizes.
//!
//! kiddo's bucket size is a const generic, so each allowed leaf size is its own tree type;
//! [`Neighbourhoods`] hides the choice. Membership is decided exactly: kiddo finds candidates in
//! f32 within a slightly larger radius, and each candidate is kept when its float64 squared
//! distance (on the stored f32 coordinates) is `<= r²`, as in the reference implementation.

use kiddo::leaf_strategies::VecOfArenas;
use kiddo::{Eytzinger, KdTree, SquaredEuclidean};

use crate::error::ParamError;

/// The KD-tree leaf sizes that are compiled in.
pub const ALLOWED_LEAF_SIZES: &[usize] = &[8, 16, 32, 64, 128, 256];

pub(crate) fn check_leaf_size(leaf_size: usize) -> Result<(), ParamError> {
    if ALLOWED_LEAF_SIZES.contains(&leaf_size) {
        Ok(())
    } else {
        Err(ParamError::LeafSize {
            value: leaf_size,
            allowed: ALLOWED_LEAF_SIZES,
        })
    }
}

type Tree<const B: usize> = KdTree<f32, u32, Eytzinger, VecOfArenas<f32, u32, 3, B>, 3, B>;

enum AnyTree {
    B8(Tree<8>),
    B16(Tree<16>),
    B32(Tree<32>),
    B64(Tree<64>),
    B128(Tree<128>),
    B256(Tree<256>),
}

/// A radius-neighbourhood index over a set of points.
pub struct Neighbourhoods<'a> {
    points: &'a [[f32; 3]],
    tree: AnyTree,
    leaf_size: usize,
}

impl<'a> Neighbourhoods<'a> {
    /// Builds the index with the given leaf size (one of [`ALLOWED_LEAF_SIZES`]).
    pub fn build(points: &'a [[f32; 3]], leaf_size: usize) -> Result<Self, ParamError> {
        check_leaf_size(leaf_size)?;
        if u32::try_from(points.len()).is_err() {
            return Err(ParamError::Invalid(format!(
                "{} points exceed the 2^32 limit",
                points.len()
            )));
        }
        let err =
            |e: kiddo::kd_tree::ConstructionError| ParamError::Invalid(format!("KD tree: {e}"));
        let tree = match leaf_size {
            8 => AnyTree::B8(Tree::<8>::new_from_slice(points).map_err(err)?),
            16 => AnyTree::B16(Tree::<16>::new_from_slice(points).map_err(err)?),
            32 => AnyTree::B32(Tree::<32>::new_from_slice(points).map_err(err)?),
            64 => AnyTree::B64(Tree::<64>::new_from_slice(points).map_err(err)?),
            128 => AnyTree::B128(Tree::<128>::new_from_slice(points).map_err(err)?),
            _ => AnyTree::B256(Tree::<256>::new_from_slice(points).map_err(err)?),
        };
        Ok(Neighbourhoods {
            points,
            tree,
            leaf_size,
        })
    }

    /// The leaf size the index was built with.
    pub fn leaf_size(&self) -> usize {
        self.leaf_size
    }

    /// The indexed points.
    pub fn points(&self) -> &'a [[f32; 3]] {
        self.points
    }

    /// Calls `visit(j, d)` for every point `j` with float64 distance `<= radius_m` from `q`,
    /// where `d = p_j − q` in float64. No allocation.
    #[inline]
    pub fn for_each_within(
        &self,
        q: [f32; 3],
        radius_m: f64,
        mut visit: impl FnMut(usize, [f64; 3]),
    ) {
        let r2 = radius_m * radius_m;
        // Candidates from a slightly larger f32 ball; exact f64 test below.
        let search = (radius_m * (1.0 + 1e-5) + 1e-9).powi(2) as f32;
        let pts = self.points;
        let q64 = [f64::from(q[0]), f64::from(q[1]), f64::from(q[2])];
        let mut check = |j: u32| {
            let j = j as usize;
            let p = pts[j];
            let d = [
                f64::from(p[0]) - q64[0],
                f64::from(p[1]) - q64[1],
                f64::from(p[2]) - q64[2],
            ];
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2 {
                visit(j, d);
            }
        };
        macro_rules! run {
            ($t:expr) => {
                $t.query(&q)
                    .within::<SquaredEuclidean<f32>>(search)
                    .unsorted()
                    .visit(|it| check(it.item))
            };
        }
        match &self.tree {
            AnyTree::B8(t) => run!(t),
            AnyTree::B16(t) => run!(t),
            AnyTree::B32(t) => run!(t),
            AnyTree::B64(t) => run!(t),
            AnyTree::B128(t) => run!(t),
            AnyTree::B256(t) => run!(t),
        }
    }

    /// The nearest point to `q` and its distance, metres (`None` for an empty tree).
    pub fn nearest_one(&self, q: [f32; 3]) -> Option<(usize, f64)> {
        macro_rules! run {
            ($t:expr) => {{
                let r = $t
                    .query(&q)
                    .nearest_one::<SquaredEuclidean<f32>>()
                    .execute();
                (r.distance.is_finite()).then(|| (r.item as usize, f64::from(r.distance).sqrt()))
            }};
        }
        if self.points.is_empty() {
            return None;
        }
        match &self.tree {
            AnyTree::B8(t) => run!(t),
            AnyTree::B16(t) => run!(t),
            AnyTree::B32(t) => run!(t),
            AnyTree::B64(t) => run!(t),
            AnyTree::B128(t) => run!(t),
            AnyTree::B256(t) => run!(t),
        }
    }

    /// The `k` nearest neighbours of `q` (excluding nothing), nearest first, as (index, distance).
    pub fn nearest(&self, q: [f32; 3], k: usize) -> Vec<(usize, f64)> {
        let Some(k) = std::num::NonZeroUsize::new(k) else {
            return Vec::new();
        };
        macro_rules! run {
            ($t:expr) => {
                $t.query(&q)
                    .nearest_n::<SquaredEuclidean<f32>>(k)
                    .execute()
                    .into_iter()
                    .map(|r| (r.item as usize, f64::from(r.distance).sqrt()))
                    .collect()
            };
        }
        match &self.tree {
            AnyTree::B8(t) => run!(t),
            AnyTree::B16(t) => run!(t),
            AnyTree::B32(t) => run!(t),
            AnyTree::B64(t) => run!(t),
            AnyTree::B128(t) => run!(t),
            AnyTree::B256(t) => run!(t),
        }
    }
}
