//! Eigen-decomposition of symmetric 3×3 matrices (f64): cyclic Jacobi, and the closed-form
//! cubic for the smallest eigenvalue's vector, several matrices at a time.
//!
//! Jacobi rotations are slower than the closed-form cubic but accurate to a few ulps in both
//! eigenvalues and eigenvectors even for nearly repeated eigenvalues, which is what a normal
//! estimate on a flat patch needs: the closed form answers only where the smallest eigenvalue
//! is well separated, and Jacobi decides everywhere else.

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

/// The eigenvalues (ascending) and the unit eigenvector of the smallest one, in closed form,
/// or `None` when the smallest eigenvalue is not separated from the middle one by at least
/// `1e-2` of the largest: there the closed form loses digits and [`sym3_eigen`] must decide.
/// One matrix of [`sym3_smallest_many`] (the same arithmetic, so the same bits).
pub fn sym3_smallest(m: &Sym3) -> Option<([f64; 3], [f64; 3])> {
    let mut out = Vec::with_capacity(1);
    sym3_smallest_many(std::slice::from_ref(m), &mut out);
    out.pop().flatten()
}

/// What [`sym3_smallest`] gives for each of `matrices`, into `out` (cleared first), several
/// matrices at a time, a SIMD lane each (eight with AVX-512, four with AVX2): about ten times
/// cheaper than Jacobi, and a fraction of the cost of one matrix at a time with library
/// trigonometry.
///
/// The characteristic cubic is taken in its normalised form: with q = tr A / 3 and
/// p = √(tr (A − qI)² / 6), B = (A − qI) / p has eigenvalues β with β³ − 3β − det B = 0, all in
/// [−2, 2], the smallest in [−2, −1]. That one is found by Newton's method from
/// β = −1 − √((2 − det B) / 3), below it (the cubic there is −t³ < 0 with t = √((2 − det B) / 3)),
/// where the cubic is increasing and concave, so that every step stays below the root and
/// comes closer; five steps reach it to rounding for every det B (the slowest case,
/// det B = −2, from 0.155 away: 1.6e-2, 1.7e-4, 2e-8, 3e-16, the fifth settling the last ulp;
/// a unit test fails with four). The other two follow from
/// it: β₁ + β₂ = −β₀ and β₁β₂ = β₀² − 3. The eigenvector is the best-conditioned cross product
/// of two rows of A − λ₀I. Lane by lane the same operations in the same order whatever the
/// instruction set or a matrix's position, so a matrix's answer never depends on its neighbours.
pub fn sym3_smallest_many(matrices: &[Sym3], out: &mut Vec<Option<([f64; 3], [f64; 3])>>) {
    out.clear();
    out.reserve(matrices.len());
    crate::texture::kernel::arch().dispatch(SmallestMany { matrices, out });
}

/// Newton steps for the smallest root of the normalised cubic (see [`sym3_smallest_many`]).
const NEWTON_STEPS: usize = 5;

/// The most lanes of a vector of float64 this handles (AVX-512 has eight). With more, every
/// lane would load zeros and answer `None`: slower (Jacobi decides), never wrong.
const MAX_LANES: usize = 16;

/// [`sym3_smallest_many`] as an operation that [`pulp::Arch::dispatch`] compiles for each
/// instruction set.
struct SmallestMany<'a> {
    matrices: &'a [Sym3],
    out: &'a mut Vec<Option<([f64; 3], [f64; 3])>>,
}

impl pulp::WithSimd for SmallestMany<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let lanes = S::F64_LANES.min(MAX_LANES);
        // A lane past the last matrix computes this one, and its answer is dropped.
        let padding: Sym3 = [3.0, 0.0, 0.0, 2.0, 0.0, 1.0];
        for chunk in self.matrices.chunks(lanes) {
            let mut entries = [[0.0f64; MAX_LANES]; 6];
            for l in 0..lanes {
                let m = chunk.get(l).unwrap_or(&padding);
                for (entry, &v) in entries.iter_mut().zip(m) {
                    entry[l] = v;
                }
            }
            let m = [
                load(simd, &entries[0][..lanes]),
                load(simd, &entries[1][..lanes]),
                load(simd, &entries[2][..lanes]),
                load(simd, &entries[3][..lanes]),
                load(simd, &entries[4][..lanes]),
                load(simd, &entries[5][..lanes]),
            ];
            let (values, vector, ok) = smallest_lanes(simd, m);
            let store = |v: S::f64s| {
                let mut a = [0.0f64; MAX_LANES];
                put(simd, &mut a[..lanes], v);
                a
            };
            let values = values.map(store);
            let vector = vector.map(store);
            let ok = store(ok);
            for l in 0..chunk.len() {
                self.out.push((ok[l] != 0.0).then(|| {
                    (
                        [values[0][l], values[1][l], values[2][l]],
                        [vector[0][l], vector[1][l], vector[2][l]],
                    )
                }));
            }
        }
    }
}

/// The smallest root of β³ − 3β − d (d in [−2, 2]) by `steps` of Newton's method from below
/// it (see [`sym3_smallest_many`]).
#[inline(always)]
fn smallest_root<S: pulp::Simd>(s: S, d: S::f64s, steps: usize) -> S::f64s {
    let k = |v: f64| s.splat_f64s(v);
    let t = s.sqrt_f64s(s.mul_f64s(s.sub_f64s(k(2.0), d), k(1.0 / 3.0)));
    let mut x = s.sub_f64s(k(-1.0), t);
    for _ in 0..steps {
        let xx = s.mul_f64s(x, x);
        let g = s.sub_f64s(s.mul_f64s(s.sub_f64s(xx, k(3.0)), x), d);
        let slope = s.mul_f64s(k(3.0), s.sub_f64s(xx, k(1.0)));
        x = s.sub_f64s(x, s.div_f64s(g, slope));
    }
    x
}

/// The closed form of [`sym3_smallest_many`] on one vector of matrices (entries `m`, upper
/// triangle): the eigenvalues, the smallest's unit eigenvector, and 1.0 in the lanes where
/// they hold (0.0 where [`sym3_eigen`] must decide). (Every operation a call of `s`, no
/// closure: a closure would not be compiled for `s`'s instruction set.)
#[inline(always)]
fn smallest_lanes<S: pulp::Simd>(s: S, m: [S::f64s; 6]) -> ([S::f64s; 3], [S::f64s; 3], S::f64s) {
    let [a00, a01, a02, a11, a12, a22] = m;
    let p1 = s.add_f64s(
        s.add_f64s(s.mul_f64s(a01, a01), s.mul_f64s(a02, a02)),
        s.mul_f64s(a12, a12),
    );
    let q = s.mul_f64s(
        s.add_f64s(s.add_f64s(a00, a11), a22),
        s.splat_f64s(1.0 / 3.0),
    );
    let (b00, b11, b22) = (s.sub_f64s(a00, q), s.sub_f64s(a11, q), s.sub_f64s(a22, q));
    let p2 = s.add_f64s(norm2(s, [b00, b11, b22]), s.mul_f64s(s.splat_f64s(2.0), p1));
    // A NaN or an infinity anywhere makes p2 NaN or infinite: both fail this.
    let finite = s.and_m64s(
        s.greater_than_f64s(p2, s.splat_f64s(0.0)),
        s.less_than_f64s(p2, s.splat_f64s(f64::INFINITY)),
    );
    let inv = s.sqrt_f64s(s.div_f64s(s.splat_f64s(6.0), p2));
    let p = s.mul_f64s(s.mul_f64s(p2, inv), s.splat_f64s(1.0 / 6.0));
    let (c00, c01, c02) = (
        s.mul_f64s(b00, inv),
        s.mul_f64s(a01, inv),
        s.mul_f64s(a02, inv),
    );
    let (c11, c12, c22) = (
        s.mul_f64s(b11, inv),
        s.mul_f64s(a12, inv),
        s.mul_f64s(b22, inv),
    );
    let det = s.add_f64s(
        s.sub_f64s(
            s.mul_f64s(c00, minor(s, c11, c22, c12, c12)),
            s.mul_f64s(c01, minor(s, c01, c22, c12, c02)),
        ),
        s.mul_f64s(c02, minor(s, c01, c12, c11, c02)),
    );
    let d = s.min_f64s(s.max_f64s(det, s.splat_f64s(-2.0)), s.splat_f64s(2.0));
    let x = smallest_root(s, d, NEWTON_STEPS);
    let spread = s.sqrt_f64s(s.max_f64s(
        s.sub_f64s(
            s.splat_f64s(12.0),
            s.mul_f64s(s.splat_f64s(3.0), s.mul_f64s(x, x)),
        ),
        s.splat_f64s(0.0),
    ));
    let minus = s.sub_f64s(s.splat_f64s(0.0), x);
    let half = s.splat_f64s(0.5);
    let beta1 = s.mul_f64s(s.sub_f64s(minus, spread), half);
    let beta2 = s.mul_f64s(s.add_f64s(minus, spread), half);
    let l0 = s.add_f64s(q, s.mul_f64s(p, x));
    let l1 = s.add_f64s(q, s.mul_f64s(p, beta1));
    let l2 = s.add_f64s(q, s.mul_f64s(p, beta2));
    // (Written so that NaN fails.)
    let separated = s.and_m64s(
        s.greater_than_f64s(l2, s.splat_f64s(0.0)),
        s.greater_than_or_equal_f64s(s.sub_f64s(l1, l0), s.mul_f64s(s.splat_f64s(1e-2), l2)),
    );
    let rows = [
        [s.sub_f64s(a00, l0), a01, a02],
        [a01, s.sub_f64s(a11, l0), a12],
        [a02, a12, s.sub_f64s(a22, l0)],
    ];
    let (vx, vy, vz) = (
        cross(s, rows[0], rows[1]),
        cross(s, rows[0], rows[2]),
        cross(s, rows[1], rows[2]),
    );
    let (nx, ny, nz) = (norm2(s, vx), norm2(s, vy), norm2(s, vz));
    let take_x = s.and_m64s(
        s.greater_than_or_equal_f64s(nx, ny),
        s.greater_than_or_equal_f64s(nx, nz),
    );
    let take_y = s.greater_than_or_equal_f64s(ny, nz);
    let best = [
        pick(s, take_x, take_y, [vx[0], vy[0], vz[0]]),
        pick(s, take_x, take_y, [vx[1], vy[1], vz[1]]),
        pick(s, take_x, take_y, [vx[2], vy[2], vz[2]]),
    ];
    let n2 = pick(s, take_x, take_y, [nx, ny, nz]);
    let ok = s.and_m64s(
        s.and_m64s(finite, separated),
        s.greater_than_f64s(n2, s.splat_f64s(0.0)),
    );
    let scale = s.div_f64s(s.splat_f64s(1.0), s.sqrt_f64s(n2));
    let vector = [
        s.mul_f64s(best[0], scale),
        s.mul_f64s(best[1], scale),
        s.mul_f64s(best[2], scale),
    ];
    let flag = s.select_f64s(ok, s.splat_f64s(1.0), s.splat_f64s(0.0));
    ([l0, l1, l2], vector, flag)
}

/// One vector from exactly its lanes' worth of `values`.
#[inline(always)]
fn load<S: pulp::Simd>(s: S, values: &[f64]) -> S::f64s {
    let (head, _) = S::as_simd_f64s(values);
    match head.first() {
        Some(&v) => v,
        None => s.splat_f64s(0.0),
    }
}

/// Stores one vector into exactly its lanes' worth of `to`.
#[inline(always)]
fn put<S: pulp::Simd>(_: S, to: &mut [f64], v: S::f64s) {
    let (head, _) = S::as_mut_simd_f64s(to);
    if let Some(slot) = head.first_mut() {
        *slot = v;
    }
}

/// ab − cd, lane by lane.
#[inline(always)]
fn minor<S: pulp::Simd>(s: S, a: S::f64s, b: S::f64s, c: S::f64s, d: S::f64s) -> S::f64s {
    s.sub_f64s(s.mul_f64s(a, b), s.mul_f64s(c, d))
}

/// The first of `v` where `first` holds, else the second where `second` holds, else the
/// third, lane by lane.
#[inline(always)]
fn pick<S: pulp::Simd>(s: S, first: S::m64s, second: S::m64s, v: [S::f64s; 3]) -> S::f64s {
    s.select_f64s(first, v[0], s.select_f64s(second, v[1], v[2]))
}

/// a × b, lane by lane.
#[inline(always)]
fn cross<S: pulp::Simd>(s: S, a: [S::f64s; 3], b: [S::f64s; 3]) -> [S::f64s; 3] {
    [
        s.sub_f64s(s.mul_f64s(a[1], b[2]), s.mul_f64s(a[2], b[1])),
        s.sub_f64s(s.mul_f64s(a[2], b[0]), s.mul_f64s(a[0], b[2])),
        s.sub_f64s(s.mul_f64s(a[0], b[1]), s.mul_f64s(a[1], b[0])),
    ]
}

/// |v|², lane by lane.
#[inline(always)]
fn norm2<S: pulp::Simd>(s: S, v: [S::f64s; 3]) -> S::f64s {
    s.add_f64s(
        s.add_f64s(s.mul_f64s(v[0], v[0]), s.mul_f64s(v[1], v[1])),
        s.mul_f64s(v[2], v[2]),
    )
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
        closed_form_agrees_within(m, 1e-12)
    }

    /// As [`closed_form_agrees`], the two larger values within `upper` (relative to the
    /// largest's magnitude).
    fn closed_form_agrees_within(m: &Sym3, upper: f64) -> Result<(), TestCaseError> {
        if let Some((values, v)) = sym3_smallest(m) {
            let e = sym3_eigen(m);
            let scale = e.values.iter().fold(1e-300f64, |a, b| a.max(b.abs()));
            for k in 0..3 {
                let tolerance = if k == 0 { 1e-12 } else { upper };
                prop_assert!(
                    (values[k] - e.values[k]).abs() <= tolerance * scale,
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
    fn newton_reaches_the_smallest_root_to_rounding_for_every_determinant() {
        // The root in closed form, β₀ = 2 cos((acos(d / 2) + 2π) / 3), against the Newton
        // steps taken, across d in [−2, 2) and closer and closer to the double root at d = 2.
        let s = pulp::Scalar::new();
        let mut ds: Vec<f64> = (0..=40_000)
            .map(|i| -2.0 + 4.0 * f64::from(i) / 40_001.0)
            .collect();
        ds.extend((1..=12).map(|e| 2.0 - 10f64.powi(-e)));
        for d in ds {
            let exact = 2.0 * ((0.5 * d).acos() / 3.0 + 2.0 * std::f64::consts::PI / 3.0).cos();
            let root = smallest_root(s, d, NEWTON_STEPS);
            let more = smallest_root(s, d, NEWTON_STEPS + 10);
            // Near the double root the cubic is flat and the root itself is ill-conditioned
            // (a change of one ulp in d moves it by about √(ulp)): there the closed form and
            // Newton may differ by that much, but one more step changes nothing.
            let conditioning = 1e-15 / (2.0 - d).sqrt().max(1e-8);
            assert!(
                (root - exact).abs() <= 4e-16 * exact.abs() + conditioning,
                "d = {d}: {root} against {exact}"
            );
            assert!(
                (root - more).abs() <= 4e-16 * exact.abs(),
                "d = {d}: {root} then {more}"
            );
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        // Flat to round covariances and some arbitrary symmetric matrices, more than a
        // vector's worth, through each instruction set this CPU has.
        let mut next = crate::texture::xorshift(0x2545_f491_4f6c_dd1d);
        let mut random = || (next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        let ms: Vec<Sym3> = (0..203)
            .map(|k| {
                let m = [(); 6].map(|_| random());
                if k % 3 == 0 {
                    [
                        1e-4 + m[0].abs(),
                        1e-3 * m[1],
                        1e-3 * m[2],
                        0.5 + m[3],
                        1e-3 * m[4],
                        1e-6,
                    ]
                } else {
                    m
                }
            })
            .collect();
        let run = |arch: pulp::Arch| {
            let mut out = Vec::new();
            arch.dispatch(SmallestMany {
                matrices: &ms,
                out: &mut out,
            });
            out
        };
        let scalar = run(pulp::Arch::Scalar);
        assert!(scalar.iter().filter(|a| a.is_some()).count() > 100);
        let mut sets = 1;
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(v3) = pulp::x86::V3::try_new() {
                assert_eq!(run(pulp::Arch::V3(v3)), scalar, "AVX2");
                sets += 1;
            }
            if let Some(v4) = pulp::x86::V4::try_new() {
                assert_eq!(run(pulp::Arch::V4(v4)), scalar, "AVX-512");
                sets += 1;
            }
        }
        println!("{sets} instruction sets compared");
    }

    proptest! {
        #[test]
        fn many_at_once_give_the_bits_of_one_at_a_time(
            ms in proptest::collection::vec(proptest::array::uniform6(-1.0f64..1.0), 0..40),
            skip in 0usize..8,
        ) {
            // A matrix's answer is the same whatever its neighbours and its lane.
            let mut many = Vec::new();
            sym3_smallest_many(&ms[skip.min(ms.len())..], &mut many);
            for (m, answer) in ms[skip.min(ms.len())..].iter().zip(&many) {
                prop_assert_eq!(*answer, sym3_smallest(m));
            }
        }

        #[test]
        fn the_closed_form_agrees_with_jacobi_on_covariances_of_flat_patches(
            spread in proptest::array::uniform3(1e-4f64..1.0),
            angles in proptest::array::uniform3(0.0f64..std::f64::consts::TAU),
        ) {
            // diag(spread) rotated: the shapes a neighbourhood's covariance takes, flat
            // (one spread tiny) to round.
            let (a, b, c) = (angles[0], angles[1], angles[2]);
            let rx = [[1.0, 0.0, 0.0], [0.0, a.cos(), -a.sin()], [0.0, a.sin(), a.cos()]];
            let ry = [[b.cos(), 0.0, b.sin()], [0.0, 1.0, 0.0], [-b.sin(), 0.0, b.cos()]];
            let rz = [[c.cos(), -c.sin(), 0.0], [c.sin(), c.cos(), 0.0], [0.0, 0.0, 1.0]];
            let mul = |x: [[f64; 3]; 3], y: [[f64; 3]; 3]| {
                let mut z = [[0.0; 3]; 3];
                for i in 0..3 {
                    for j in 0..3 {
                        z[i][j] = (0..3).map(|k| x[i][k] * y[k][j]).sum();
                    }
                }
                z
            };
            let r = mul(mul(rx, ry), rz);
            let e = |i: usize, j: usize| (0..3).map(|k| r[i][k] * spread[k] * r[j][k]).sum::<f64>();
            let m = [e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2)];
            // Where the two larger are nearly repeated, the cubic holds them only to about
            // √ε of the largest (with the trigonometric form as with this one); only the
            // smallest and its vector are used, and they stay within 1e-12.
            closed_form_agrees_within(&m, 1e-9)?;
        }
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
