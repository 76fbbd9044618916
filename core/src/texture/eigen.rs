//! Eigen-decomposition of symmetric 3×3 matrices (cyclic Jacobi, f64).
//!
//! Jacobi rotations are slower than the closed-form cubic but accurate to a few ulps in both
//! eigenvalues and eigenvectors even for nearly repeated eigenvalues, which is what a normal
//! estimate on a flat patch needs.

/// A symmetric 3×3 matrix given by its upper triangle: `[xx, xy, xz, yy, yz, zz]`.
pub type Sym3 = [f64; 6];

/// Eigenvalues in ascending order with their unit eigenvectors (`vectors[k]` belongs to
/// `values[k]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigen3 {
    /// Eigenvalues, ascending.
    pub values: [f64; 3],
    /// Unit eigenvectors, one per eigenvalue.
    pub vectors: [[f64; 3]; 3],
}

/// Decomposes a symmetric matrix. Non-finite input gives non-finite output, never a panic.
pub fn sym3_eigen(m: &Sym3) -> Eigen3 {
    let mut a = [[m[0], m[1], m[2]], [m[1], m[3], m[4]], [m[2], m[4], m[5]]];
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..32 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off <= 1e-36 * diag || off == 0.0 || !off.is_finite() {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            let apq = a[p][q];
            if apq == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A' = Jᵀ A J with the rotation in the (p, q) plane.
            for k in 0..3 {
                let akp = a[k][p];
                let akq = a[k][q];
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let apk = a[p][k];
                let aqk = a[q][k];
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in &mut v {
                let vp = row[p];
                let vq = row[q];
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    let d = [a[0][0], a[1][1], a[2][2]];
    order.sort_by(|&i, &j| d[i].total_cmp(&d[j]));
    let column = |k: usize| {
        let c = [v[0][k], v[1][k], v[2][k]];
        let n = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        [c[0] / n, c[1] / n, c[2] / n]
    };
    Eigen3 {
        values: [d[order[0]], d[order[1]], d[order[2]]],
        vectors: [column(order[0]), column(order[1]), column(order[2])],
    }
}

/// The eigenvalues (ascending) and the unit eigenvector of the smallest one, in closed form
/// (trigonometric solution of the characteristic cubic, eigenvector from the best-conditioned
/// cross product of two rows of `A − λ₀I`), or `None` when the smallest eigenvalue is not
/// separated from the middle one by at least `1e-2` of the largest: there the closed form loses
/// digits and [`sym3_eigen`] must decide. About ten times cheaper than Jacobi.
pub fn sym3_smallest(m: &Sym3) -> Option<([f64; 3], [f64; 3])> {
    let [a00, a01, a02, a11, a12, a22] = *m;
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (a00 + a11 + a22) * (1.0 / 3.0);
    let (b00, b11, b22) = (a00 - q, a11 - q, a22 - q);
    let p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1;
    // A NaN or an infinity anywhere makes p2 NaN or infinite.
    if !p2.is_finite() || p2 <= 0.0 {
        return None;
    }
    // B = (A − qI) / p with p = √(p2 / 6) has eigenvalues 2 cos(φ + 2πk/3).
    let inv = (6.0 / p2).sqrt();
    let p = p2 * inv * (1.0 / 6.0);
    let (c00, c11, c22, c01, c02, c12) = (
        b00 * inv,
        b11 * inv,
        b22 * inv,
        a01 * inv,
        a02 * inv,
        a12 * inv,
    );
    let det = c00 * (c11 * c22 - c12 * c12) - c01 * (c01 * c22 - c12 * c02)
        + c02 * (c01 * c12 - c11 * c02);
    let r = (det * 0.5).clamp(-1.0, 1.0);
    let phi = r.acos() * (1.0 / 3.0);
    // One sine and cosine for all three: cos(φ ± 2π/3) = −cos φ / 2 ∓ sin φ · √3 / 2.
    let (sin, cos) = phi.sin_cos();
    let h = 0.5 * 3f64.sqrt() * sin;
    let l2 = q + 2.0 * p * cos;
    let l0 = q + 2.0 * p * (-0.5 * cos - h);
    let l1 = q + 2.0 * p * (-0.5 * cos + h);
    // (Written so that NaN falls through to Jacobi.)
    let separated = l2 > 0.0 && l1 - l0 >= 1e-2 * l2;
    if !separated {
        return None;
    }
    let rows = [
        [a00 - l0, a01, a02],
        [a01, a11 - l0, a12],
        [a02, a12, a22 - l0],
    ];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let norm2 = |v: &[f64; 3]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let (x, y, z) = (
        cross(rows[0], rows[1]),
        cross(rows[0], rows[2]),
        cross(rows[1], rows[2]),
    );
    let (nx, ny, nz) = (norm2(&x), norm2(&y), norm2(&z));
    let (best, n2) = if nx >= ny && nx >= nz {
        (x, nx)
    } else if ny >= nz {
        (y, ny)
    } else {
        (z, nz)
    };
    if n2.is_nan() || n2 <= 0.0 {
        return None;
    }
    let k = 1.0 / n2.sqrt();
    Some(([l0, l1, l2], [best[0] * k, best[1] * k, best[2] * k]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn the_closed_form_agrees_with_jacobi_where_it_answers(m in proptest::array::uniform6(-1.0f64..1.0)) {
            closed_form_agrees(&m)?;
        }
    }

    /// The closed form's values within 1e-12 of the largest eigenvalue's magnitude (for an
    /// indefinite matrix the algebraically largest can be near zero while the others are not)
    /// and its vector along Jacobi's.
    fn closed_form_agrees(m: &Sym3) -> Result<(), TestCaseError> {
        if let Some((values, v)) = sym3_smallest(m) {
            let e = sym3_eigen(m);
            let scale = e.values.iter().fold(1e-300f64, |a, b| a.max(b.abs()));
            for k in 0..3 {
                prop_assert!(
                    (values[k] - e.values[k]).abs() <= 1e-12 * scale,
                    "{values:?} {:?}",
                    e.values
                );
            }
            let dot: f64 = (0..3).map(|k| v[k] * e.vectors[0][k]).sum();
            prop_assert!((dot.abs() - 1.0).abs() < 1e-10, "{dot}");
        }
        Ok(())
    }

    #[test]
    fn the_closed_form_agrees_on_an_indefinite_matrix_with_a_small_top_eigenvalue() {
        // Found by the property test above (which then scaled by the largest signed value).
        let m = [
            -0.7955769563474384,
            0.1721342086551163,
            0.08875836093215997,
            -0.9780123592878924,
            0.8035085595876895,
            -0.7292644586449131,
        ];
        assert!(sym3_smallest(&m).is_some(), "the closed form answers here");
        closed_form_agrees(&m).expect("agrees");
    }

    fn apply(m: &Sym3, x: [f64; 3]) -> [f64; 3] {
        [
            m[0] * x[0] + m[1] * x[1] + m[2] * x[2],
            m[1] * x[0] + m[3] * x[1] + m[4] * x[2],
            m[2] * x[0] + m[4] * x[1] + m[5] * x[2],
        ]
    }

    #[test]
    fn diagonal_and_repeated() {
        let e = sym3_eigen(&[3.0, 0.0, 0.0, 1.0, 0.0, 2.0]);
        assert_eq!(e.values, [1.0, 2.0, 3.0]);
        assert_eq!(e.vectors[0], [0.0, 1.0, 0.0]);
        let z = sym3_eigen(&[0.0; 6]);
        assert_eq!(z.values, [0.0; 3]);
    }

    #[test]
    fn plane_normal() {
        // Points spread in x and z: the normal is y.
        let e = sym3_eigen(&[1.0, 0.0, 0.2, 1e-9, 0.0, 0.5]);
        assert!((e.vectors[0][1].abs() - 1.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn residuals_are_tiny(m in proptest::array::uniform6(-1.0f64..1.0)) {
            let e = sym3_eigen(&m);
            let scale = m.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-300);
            for k in 0..3 {
                let ax = apply(&m, e.vectors[k]);
                for i in 0..3 {
                    prop_assert!((ax[i] - e.values[k] * e.vectors[k][i]).abs() <= 1e-12 * scale);
                }
            }
            prop_assert!(e.values[0] <= e.values[1] && e.values[1] <= e.values[2]);
            // Orthonormal.
            for i in 0..3 {
                for j in 0..3 {
                    let d: f64 = (0..3).map(|k| e.vectors[i][k] * e.vectors[j][k]).sum();
                    let want = if i == j { 1.0 } else { 0.0 };
                    prop_assert!((d - want).abs() < 1e-12);
                }
            }
        }
    }
}
