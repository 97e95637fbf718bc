//! The rotation of eq. 5: argmin_R Σ w |R b_rest − b_curr|² over proper rotations, given the
//! moment matrix A = Σ w b_curr b_restᵀ. The minimiser maximises tr(Rᵀ A); it is the polar
//! factor of A when det A > 0 and U diag(1, 1, det UVᵀ) Vᵀ in general.
//!
//! Computed by Horn's closed form (J. Opt. Soc. Am. A 4:629, 1987): the unit quaternion is the
//! top eigenvector of a traceless symmetric 4×4 matrix N(A). Its top eigenvalue comes from
//! Newton on the characteristic polynomial started above the spectrum (monotone, as in
//! Theobald's QCP, Acta Cryst. A 61:478, 2005), the eigenvector from the adjugate of
//! N − λI. When the top eigenvalue is (nearly) repeated the rotation is not unique (collinear
//! or planar regions) and the adjugate vanishes: a Jacobi eigen-solver then picks one. A unit
//! quaternion always gives an orthonormal R with det +1, reflections and degenerate inputs
//! included.

use crate::lanes::{lane, F64x4, Lanes, Real, Scalar, LANES};
use crate::linalg::{frobenius, Mat3};

type Mat4 = [[f64; 4]; 4];

/// Horn's matrix N with qᵀ N q = tr(R(q)ᵀ A) for unit quaternions q = (w, x, y, z).
#[inline(always)]
fn horn_matrix<T: Real>(a: &[[T; 3]; 3]) -> [[T; 4]; 4] {
    // S = Aᵀ in Horn's notation (S_xy = Σ rest_x current_y).
    let s = |i: usize, j: usize| a[j][i];
    let (sxx, sxy, sxz) = (s(0, 0), s(0, 1), s(0, 2));
    let (syx, syy, syz) = (s(1, 0), s(1, 1), s(1, 2));
    let (szx, szy, szz) = (s(2, 0), s(2, 1), s(2, 2));
    [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ]
}

/// Coefficients (e2, e3, e4) of det(λI − N) = λ⁴ + e2 λ² − e3 λ + e4 for N = horn_matrix(A):
/// e2 = −2‖A‖², e3 = 8 det A (both closed forms), e4 = det N by complementary 2×2 minors.
#[inline(always)]
fn characteristic<T: Real>(a: &[[T; 3]; 3], n: &[[T; 4]; 4]) -> (T, T, T) {
    let mut norm2 = T::splat(0.0);
    for row in a {
        for &x in row {
            norm2 = norm2 + x * x;
        }
    }
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    let m = |r0: usize, r1: usize, c0: usize, c1: usize| n[r0][c0] * n[r1][c1] - n[r0][c1] * n[r1][c0];
    let e4 = m(0, 1, 0, 1) * m(2, 3, 2, 3) - m(0, 1, 0, 2) * m(2, 3, 1, 3)
        + m(0, 1, 0, 3) * m(2, 3, 1, 2)
        + m(0, 1, 1, 2) * m(2, 3, 0, 3)
        - m(0, 1, 1, 3) * m(2, 3, 0, 2)
        + m(0, 1, 2, 3) * m(2, 3, 0, 1);
    (T::splat(-2.0) * norm2, T::splat(8.0) * det, e4)
}

/// One Newton step on P(λ) = λ⁴ + e2 λ² − e3 λ + e4 towards its top root from above
/// (monotone: every root of P′ and P″ lies below the top root of the real-rooted P).
/// Returns (λ, P′ at the λ stepped from, converged).
#[inline(always)]
fn newton_step((e2, e3, e4): (f64, f64, f64), lambda: f64) -> (f64, f64, bool) {
    let p = ((lambda * lambda + e2) * lambda - e3) * lambda + e4;
    let dp = (4.0 * lambda * lambda + 2.0 * e2) * lambda - e3;
    if dp.is_nan() || dp <= 0.0 {
        return (lambda, dp, true);
    }
    let step = p / dp;
    let next = lambda - step;
    // Quadratic convergence: the error left after this step is about step² P″/(2P′). Stop
    // once that is below round-off, or when the step is itself round-off (tiny or negative).
    let ddp = 12.0 * lambda * lambda + 2.0 * e2;
    let tolerance = 1e-16 * next.abs().max(1e-3);
    (
        next,
        dp,
        step <= 1e-15 * next.abs().max(1e-3) || step * step * ddp <= 2.0 * dp * tolerance,
    )
}

const MAX_NEWTON_STEPS: usize = 100;

/// Top eigenvalue λ of N from an upper bound, and P′(λ) = Π_{k≠top}(λ − λ_k), the product of
/// the spectral gaps.
fn top_eigenvalue(coefficients: (f64, f64, f64), upper: f64) -> (f64, f64) {
    let (mut lambda, mut dp) = (upper, 0.0);
    for _ in 0..MAX_NEWTON_STEPS {
        let (next, slope, done) = newton_step(coefficients, lambda);
        (lambda, dp) = (next, slope);
        if done {
            break;
        }
    }
    (lambda, dp)
}

/// Column `c` of adj(P) for symmetric P: the cofactors of the rows other than c.
#[inline(always)]
fn adjugate_column<T: Real>(p: &[[T; 4]; 4], c: usize) -> [T; 4] {
    let rows: [usize; 3] = match c {
        0 => [1, 2, 3],
        1 => [0, 2, 3],
        2 => [0, 1, 3],
        _ => [0, 1, 2],
    };
    let [r0, r1, r2] = rows.map(|r| p[r]);
    // 2×2 minors of the last two rows, columns (j, k).
    let m = |j: usize, k: usize| r1[j] * r2[k] - r1[k] * r2[j];
    let (m01, m02, m03, m12, m13, m23) = (m(0, 1), m(0, 2), m(0, 3), m(1, 2), m(1, 3), m(2, 3));
    // Minor without column j, expanded along the first remaining row.
    let d0 = r0[1] * m23 - r0[2] * m13 + r0[3] * m12;
    let d1 = r0[0] * m23 - r0[2] * m03 + r0[3] * m02;
    let d2 = r0[0] * m13 - r0[1] * m03 + r0[3] * m01;
    let d3 = r0[0] * m12 - r0[1] * m02 + r0[2] * m01;
    if c.is_multiple_of(2) {
        [d0, -d1, d2, -d3]
    } else {
        [-d0, d1, -d2, d3]
    }
}

#[inline(always)]
fn shifted<T: Real>(n: &[[T; 4]; 4], lambda: T) -> [[T; 4]; 4] {
    let mut p = *n;
    for (i, row) in p.iter_mut().enumerate() {
        row[i] = row[i] - lambda;
    }
    p
}

/// With ‖A‖_F = 1 the gaps are O(1); below 1e-6 cancellation in the adjugate would cost more
/// digits than the Jacobi solver loses.
fn gaps_too_small(gaps: f64) -> bool {
    gaps.is_nan() || gaps <= 1e-6
}

/// The eigenvector from adj(N − λI) = P′(λ) v vᵀ: column c has norm P′(λ)|v_c| and some
/// |v_c| ≥ 1/2, so take the first column that is large enough (else the largest).
/// `column(c)` yields column c; None when it cannot be normalised.
fn pick_adjugate_column<T: Scalar>(gaps: T, column: impl Fn(usize) -> [T; 4]) -> Option<[T; 4]> {
    let mut best = [T::default(); 4];
    let mut best_norm2 = T::default();
    for c in 0..4 {
        let col = column(c);
        let n2 = ((col[0] * col[0] + col[1] * col[1]) + col[2] * col[2]) + col[3] * col[3];
        if n2 > best_norm2 {
            best_norm2 = n2;
            best = col;
        }
        if n2 >= T::splat(0.2) * gaps * gaps {
            break;
        }
    }
    let inv = T::splat(1.0) / best_norm2.sqrt();
    inv.is_finite().then(|| best.map(|x| x * inv))
}

/// Top eigenvector of a symmetric 4×4 matrix by cyclic Jacobi rotations.
fn jacobi_top_eigenvector(n: &Mat4) -> [f64; 4] {
    let mut a = *n;
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off < 1e-60 {
            break;
        }
        for p in 0..3 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (row_p, row_q) = (a[p], a[q]);
                for k in 0..4 {
                    a[p][k] = c * row_p[k] - s * row_q[k];
                    a[q][k] = s * row_p[k] + c * row_q[k];
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let top = (0..4).fold(0, |b, i| if a[i][i] > a[b][b] { i } else { b });
    let q = [v[0][top], v[1][top], v[2][top], v[3][top]];
    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| x / norm)
}

/// Rotation matrix of a unit quaternion (w, x, y, z).
pub fn quaternion_to_matrix(q: [f64; 4]) -> Mat3 {
    rotation_of_quaternion(q)
}

#[inline(always)]
fn rotation_of_quaternion<T: Real>([w, x, y, z]: [T; 4]) -> [[T; 3]; 3] {
    let (one, two) = (T::splat(1.0), T::splat(2.0));
    [
        [
            one - two * (y * y + z * z),
            two * (x * y - w * z),
            two * (x * z + w * y),
        ],
        [
            two * (x * y + w * z),
            one - two * (x * x + z * z),
            two * (y * z - w * x),
        ],
        [
            two * (x * z - w * y),
            two * (y * z + w * x),
            one - two * (x * x + y * y),
        ],
    ]
}

/// The proper rotation R maximising tr(Rᵀ A); the identity for a zero or non-finite A.
pub fn nearest_rotation(a: &Mat3) -> Mat3 {
    nearest_rotation_warm(a, f64::NAN).0
}

/// λ_max(N) ≤ σ1 + σ2 + σ3 ≤ √3 ‖A‖_F = √3 after normalisation.
const SPECTRAL_BOUND: f64 = 1.732_050_807_568_877_2;

/// `guess` nudged up, if Budan–Fourier proves it an upper bound of the spectrum (P and all
/// its derivatives positive there); else the bound √3.
fn newton_start((e2, e3, e4): (f64, f64, f64), guess: f64) -> f64 {
    let x = (guess + 1e-4).min(SPECTRAL_BOUND);
    let p = ((x * x + e2) * x - e3) * x + e4;
    let dp = (4.0 * x * x + 2.0 * e2) * x - e3;
    let ddp = 12.0 * x * x + 2.0 * e2;
    if x > 0.0 && p > 0.0 && dp > 0.0 && ddp > 0.0 {
        x
    } else {
        SPECTRAL_BOUND
    }
}

/// `newton_start` on W lanes, the same operations and tests as selects.
#[inline(always)]
fn newton_starts<const W: usize>(
    (e2, e3, e4): (Lanes<f64, W>, Lanes<f64, W>, Lanes<f64, W>),
    guess: Lanes<f64, W>,
) -> Lanes<f64, W> {
    let splat = Lanes::<f64, W>::splat;
    let nudged = guess + splat(1e-4);
    let mut x = nudged;
    for l in 0..W {
        // `min` as f64::min: a NaN guess gives the bound.
        let g = nudged.0[l];
        x.0[l] = if g < SPECTRAL_BOUND { g } else { SPECTRAL_BOUND };
    }
    let p = ((x * x + e2) * x - e3) * x + e4;
    let dp = (splat(4.0) * x * x + splat(2.0) * e2) * x - e3;
    let ddp = splat(12.0) * x * x + splat(2.0) * e2;
    let mut start = x;
    for l in 0..W {
        let proven = (x.0[l] > 0.0) & (p.0[l] > 0.0) & (dp.0[l] > 0.0) & (ddp.0[l] > 0.0);
        start.0[l] = if proven { x.0[l] } else { SPECTRAL_BOUND };
    }
    start
}

/// `1/‖A‖_F` for a usable A, None for a zero or non-finite one. Outside the range where
/// squaring is safe the norm is taken of A scaled by its largest entry, so that it neither
/// overflows nor underflows at any magnitude.
#[inline]
fn normaliser(a: &Mat3) -> Option<f64> {
    let norm2: f64 = a.iter().flatten().map(|x| x * x).sum();
    if norm2 > 1e-280 && norm2 < 1e280 {
        return Some(1.0 / norm2.sqrt());
    }
    let largest = a.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    if !(largest.is_finite() && largest > 0.0) || a.iter().flatten().any(|x| x.is_nan()) {
        return None;
    }
    let shrink = 1.0 / largest;
    let unit = a.map(|row| row.map(|x| x * shrink));
    Some(shrink / frobenius(&unit))
}

/// As `nearest_rotation`, with a guess of the top eigenvalue of N(A/‖A‖) (the value returned
/// for a nearby A, e.g. the same region one iteration earlier); the guess only shortens the
/// Newton run. Returns (R, eigenvalue).
pub fn nearest_rotation_warm(a: &Mat3, guess: f64) -> (Mat3, f64) {
    let (q, lambda) = nearest_quaternion_warm(a, guess);
    (quaternion_to_matrix(q), lambda)
}

/// `nearest_rotation_warm` as the unit quaternion of R: (1, 0, 0, 0) and NaN for a zero or
/// non-finite A.
fn nearest_quaternion_warm(a: &Mat3, guess: f64) -> ([f64; 4], f64) {
    let Some(inv) = normaliser(a) else {
        return ([1.0, 0.0, 0.0, 0.0], f64::NAN);
    };
    // Normalising makes every threshold scale-free and keeps the quartic far from overflow.
    let an = a.map(|row| row.map(|x| x * inv));
    let n = horn_matrix(&an);
    let coefficients = characteristic(&an, &n);
    let (lambda, gaps) = top_eigenvalue(coefficients, newton_start(coefficients, guess));
    let p = shifted(&n, lambda);
    let q = if gaps_too_small(gaps) {
        None
    } else {
        pick_adjugate_column(gaps, |c| adjugate_column(&p, c))
    };
    (q.unwrap_or_else(|| jacobi_top_eigenvector(&n)), lambda)
}

/// `nearest_rotation_warm` for four matrices at once, lane by lane bit-identical to it.
pub fn nearest_rotations(a: &[Mat3; LANES], guess: [f64; LANES]) -> ([Mat3; LANES], [f64; LANES]) {
    let lanes: [[F64x4; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| Lanes(std::array::from_fn(|l| a[l][i][j]))));
    let (r, eigenvalues) = nearest_rotations_lanes(&lanes, guess);
    (std::array::from_fn(|l| lane(&r, l)), eigenvalues)
}

/// What the lane rotation needs of its float type: the round-off thresholds of the Newton and
/// adjugate tests, and what a lane does when the fast path cannot resolve it.
pub trait RotationFloat: Scalar {
    /// A Newton step at most this times max(|λ|, 1e-3) is round-off (or negative): stop.
    const ROUND_OFF_STEP: Self;
    /// Newton also stops once the error its next step would leave, step² P″/(2P′), is below
    /// this times max(|λ|, 1e-3).
    const TOLERANCE: Self;
    /// Below this product of spectral gaps P′(λ) the adjugate is not trusted.
    const MIN_GAPS: Self;
    /// ‖A‖² strictly inside this range is normalised by 1/√‖A‖² directly.
    const NORM2_RANGE: (Self, Self);
    /// Newton starts at or above the top eigenvalue of each lane, from its coefficients and
    /// guess: `newton_start` packed.
    fn newton_starts<const W: usize>(
        coefficients: (Lanes<Self, W>, Lanes<Self, W>, Lanes<Self, W>),
        guess: [Self; W],
    ) -> Lanes<Self, W>;
    /// The quaternion and eigenvalue of a lane outside the fast path: `a` its moment, `n` its
    /// normalised Horn matrix and `lambda` its Newton result where `normalised`.
    fn unresolved(
        a: &[[Self; 3]; 3],
        n: &[[Self; 4]; 4],
        lambda: Self,
        guess: Self,
        normalised: bool,
    ) -> ([Self; 4], Self);
    /// 1/‖A‖_F outside `NORM2_RANGE`, None where this type gives it up.
    fn slow_normaliser(a: &[[Self; 3]; 3]) -> Option<Self>;
}

/// The reference: the thresholds and fallbacks of the scalar `nearest_rotation_warm`.
impl RotationFloat for f64 {
    const ROUND_OFF_STEP: f64 = 1e-15;
    const TOLERANCE: f64 = 1e-16;
    const MIN_GAPS: f64 = 1e-6;
    const NORM2_RANGE: (f64, f64) = (1e-280, 1e280);

    #[inline(always)]
    fn newton_starts<const W: usize>(
        coefficients: (Lanes<f64, W>, Lanes<f64, W>, Lanes<f64, W>),
        guess: [f64; W],
    ) -> Lanes<f64, W> {
        newton_starts(coefficients, Lanes(guess))
    }

    fn unresolved(_: &Mat3, n: &Mat4, lambda: f64, _: f64, normalised: bool) -> ([f64; 4], f64) {
        if normalised {
            (jacobi_top_eigenvector(n), lambda)
        } else {
            ([1.0, 0.0, 0.0, 0.0], f64::NAN)
        }
    }

    fn slow_normaliser(a: &Mat3) -> Option<f64> {
        normaliser(a)
    }
}

/// The f32 thresholds, scaled from f64's by the unit round-off (u = 2⁻²⁴ ≈ 6.0e-8 against
/// 2⁻⁵³ ≈ 1.1e-16):
/// - `ROUND_OFF_STEP`: f64 stops at 1e-15 ≈ 4.5 ulp of λ; 4.5 ulp in f32 is 5.4e-7.
/// - `TOLERANCE`: f64 asks for a left-over error of 1e-16 ≈ 0.9 u; f32 the same 0.9 u, 5.4e-8.
/// - `MIN_GAPS`: the adjugate column's relative error is about ε_P/P′² + ε/P′, where ε_P ≈ 10 u
///   is the round-off of evaluating P (terms up to λ⁴ ≈ 9 at ‖A‖ = 1), which moves λ by
///   ε_P/P′. f32 keeps it at 1e-4 (half the f32 path's budget of 0.01 mm on a 50 mm heart):
///   P′² ≥ 6e-7 / 1e-4, P′ ≥ 0.08, so 0.1. P′ = 8(σ2+σ3)(σ1+σ3)(σ1+σ2) at ‖A‖ = 1, det A > 0
///   is below 0.1 only for nearly collinear regions (σ2 + σ3 ≲ 0.01), which go to f64.
/// - `NORM2_RANGE`: ‖A‖² summed in f32 neither overflows (3.4e38) nor loses digits to
///   subnormals (1.2e-38) with 8 orders to spare either side.
///
/// A lane the fast path cannot resolve (gaps below `MIN_GAPS`, ‖A‖² outside the range, zero
/// or non-finite A) is rotated by the scalar f64 path on its moment widened to f64: rare, and
/// guarded exactly as in f64. The Newton start is proven an upper bound in f64 (Budan–Fourier
/// on the lane's f32 coefficients, widened exactly) and rounded up to f32, so the f32 Newton
/// descends onto the top root and not another one.
impl RotationFloat for f32 {
    const ROUND_OFF_STEP: f32 = 5.4e-7;
    const TOLERANCE: f32 = 5.4e-8;
    const MIN_GAPS: f32 = 0.1;
    const NORM2_RANGE: (f32, f32) = (1e-30, 1e30);

    #[inline(always)]
    fn newton_starts<const W: usize>(
        (e2, e3, e4): (Lanes<f32, W>, Lanes<f32, W>, Lanes<f32, W>),
        guess: [f32; W],
    ) -> Lanes<f32, W> {
        let wide = |x: [f32; W]| {
            let mut out = [0.0; W];
            for l in 0..W {
                out[l] = f64::from(x[l]);
            }
            Lanes(out)
        };
        let upper = newton_starts((wide(e2.0), wide(e3.0), wide(e4.0)), wide(guess));
        let mut start = [0.0f32; W];
        for l in 0..W {
            let rounded = upper.0[l] as f32;
            // The next f32 up (the start is positive and finite), if rounding went below.
            let up = f32::from_bits(rounded.to_bits() + 1);
            start[l] = if f64::from(rounded) < upper.0[l] { up } else { rounded };
        }
        Lanes(start)
    }

    fn unresolved(a: &[[f32; 3]; 3], _: &[[f32; 4]; 4], _: f32, guess: f32, _: bool) -> ([f32; 4], f32) {
        let (q, lambda) = nearest_quaternion_warm(&a.map(|row| row.map(f64::from)), f64::from(guess));
        (q.map(|x| x as f32), lambda as f32)
    }

    fn slow_normaliser(_: &[[f32; 3]; 3]) -> Option<f32> {
        None
    }
}

/// 1/‖A‖_F per lane; the squares are summed in the scalar path's order, so an f64 lane agrees
/// bit for bit with `normaliser` whenever it takes this fast range.
#[inline(always)]
fn normalisers<T: RotationFloat, const W: usize>(a: &[[Lanes<T, W>; 3]; 3]) -> [Option<T>; W] {
    let mut norm2 = Lanes::<T, W>::splat(0.0);
    for row in a {
        for &x in row {
            norm2 = norm2 + x * x;
        }
    }
    let (low, high) = T::NORM2_RANGE;
    // Packed, then kept per lane where in range: the same 1/√ of each lane.
    let fast = Lanes::<T, W>::splat(1.0) / norm2.sqrt();
    let mut inv = [None; W];
    for (l, x) in inv.iter_mut().enumerate() {
        let n2 = norm2.0[l];
        *x = if n2 > low && n2 < high {
            Some(fast.0[l])
        } else {
            T::slow_normaliser(&lane(a, l))
        };
    }
    inv
}

/// The Newton step of `newton_step` on W lanes, the same operations and tests written without
/// branches (selects and non-short-circuit `|`), so that the compiler keeps them packed.
#[inline(always)]
fn newton_steps<T: RotationFloat, const W: usize>(
    (e2, e3, e4): (Lanes<T, W>, Lanes<T, W>, Lanes<T, W>),
    lambda: Lanes<T, W>,
) -> (Lanes<T, W>, Lanes<T, W>, [bool; W]) {
    let splat = Lanes::<T, W>::splat;
    let p = ((lambda * lambda + e2) * lambda - e3) * lambda + e4;
    let dp = (splat(4.0) * lambda * lambda + splat(2.0) * e2) * lambda - e3;
    let step = p / dp;
    let next = lambda - step;
    let ddp = splat(12.0) * lambda * lambda + splat(2.0) * e2;
    let (zero, floor, two) = (T::splat(0.0), T::splat(1e-3), T::splat(2.0));
    let mut out = next;
    let mut done = [false; W];
    for l in 0..W {
        let (dp, step, next) = (dp.0[l], step.0[l], next.0[l]);
        // The select below is `next.abs().max(1e-3)`.
        let bad = dp.is_nan() | (dp <= zero);
        let magnitude = if next.abs() > floor { next.abs() } else { floor };
        let tolerance = T::TOLERANCE * magnitude;
        let converged = (step <= T::ROUND_OFF_STEP * magnitude) | (step * step * ddp.0[l] <= two * dp * tolerance);
        out.0[l] = if bad { lambda.0[l] } else { next };
        done[l] = bad | converged;
    }
    (out, dp, done)
}

/// As `nearest_rotations`, for matrices already in lanes (entry [i][j] holds A_ij of the W
/// matrices), which is how the moment gather produces them; the rotations come back in lanes.
/// In f64 every lane is bit-identical to `nearest_rotation_warm`; in either type a lane's
/// result does not depend on W or on the other lanes. Always inlined, so that it is compiled
/// for the instruction set of the kernel calling it.
#[inline(always)]
pub fn nearest_rotations_lanes<T: RotationFloat, const W: usize>(
    a: &[[Lanes<T, W>; 3]; 3],
    guess: [T; W],
) -> ([[Lanes<T, W>; 3]; 3], [T; W]) {
    // Plain loops rather than `from_fn` and `map`, which were left as out-of-line calls.
    let inv = normalisers(a);
    let mut scale = Lanes::<T, W>::splat(0.0);
    for l in 0..W {
        scale.0[l] = inv[l].unwrap_or_default();
    }
    let mut an = *a;
    for row in an.iter_mut() {
        for x in row.iter_mut() {
            *x = *x * scale;
        }
    }
    let n = horn_matrix(&an);
    let coefficients = characteristic(&an, &n);
    let mut lambda = T::newton_starts(coefficients, guess);
    let mut gaps = Lanes::<T, W>::splat(0.0);
    let mut active = [true; W];
    // All chains step together (packed, their divisions overlapped); a finished lane keeps its
    // values, so each lane follows exactly the scalar sequence.
    for _ in 0..MAX_NEWTON_STEPS {
        let (next, slope, done) = newton_steps(coefficients, lambda);
        for l in 0..W {
            let a = active[l];
            lambda.0[l] = if a { next.0[l] } else { lambda.0[l] };
            gaps.0[l] = if a { slope.0[l] } else { gaps.0[l] };
            active[l] = a & !done[l];
        }
        if !active.iter().any(|&a| a) {
            break;
        }
    }
    let p = shifted(&n, lambda);
    // Column 0 nearly always qualifies; the other columns only where it does not.
    let first = adjugate_column(&p, 0);
    let mut quaternion = [Lanes::<T, W>::splat(0.0); 4];
    let mut eigenvalues = [T::splat(f64::NAN); W];
    for l in 0..W {
        let (q, eigenvalue) = if inv[l].is_none() {
            T::unresolved(&lane(a, l), &lane(&n, l), lambda.0[l], guess[l], false)
        } else {
            let g = gaps.0[l];
            let q = if g.is_nan() || g <= T::MIN_GAPS {
                None
            } else {
                pick_adjugate_column(g, |c| {
                    if c == 0 {
                        [first[0].0[l], first[1].0[l], first[2].0[l], first[3].0[l]]
                    } else {
                        adjugate_column(&lane(&p, l), c)
                    }
                })
            };
            match q {
                Some(q) => (q, lambda.0[l]),
                None => T::unresolved(&lane(a, l), &lane(&n, l), lambda.0[l], guess[l], true),
            }
        };
        eigenvalues[l] = eigenvalue;
        for k in 0..4 {
            quaternion[k].0[l] = q[k];
        }
    }
    (rotation_of_quaternion(quaternion), eigenvalues)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{det, mat_mul, transpose};

    /// Deterministic uniform numbers in [-1, 1] (xorshift64).
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state as f64 / u64::MAX as f64) * 2.0 - 1.0
        }
    }

    fn assert_rotation(r: &Mat3) {
        let rtr = mat_mul(&transpose(r), r);
        for i in 0..3 {
            for j in 0..3 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((rtr[i][j] - e).abs() < 1e-12, "not orthonormal: {r:?}");
            }
        }
        assert!((det(r) - 1.0).abs() < 1e-12, "det {}", det(r));
    }

    fn objective(r: &Mat3, a: &Mat3) -> f64 {
        (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| r[i][j] * a[i][j])
            .sum()
    }

    fn rot(axis: [f64; 3], angle: f64) -> Mat3 {
        let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        let (s, c) = (angle / 2.0).sin_cos();
        quaternion_to_matrix([c, s * axis[0] / n, s * axis[1] / n, s * axis[2] / n])
    }

    #[test]
    fn recovers_rotation_of_stretched_shape() {
        let r0 = rot([1.0, 2.0, -0.5], 2.1);
        let k = [[2.0, 0.3, 0.1], [0.3, 1.0, -0.2], [0.1, -0.2, 0.05]]; // SPD
        let r = nearest_rotation(&mat_mul(&r0, &k));
        for i in 0..3 {
            for j in 0..3 {
                assert!((r[i][j] - r0[i][j]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn reflections_and_degenerate_inputs_give_proper_rotations() {
        let cases: [Mat3; 6] = [
            [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            [[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 0.0]],
            [[0.0; 3]; 3],
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]],
            [[1e-200, 0.0, 0.0], [0.0, -3e-200, 0.0], [0.0, 0.0, 2e-200]],
        ];
        for a in cases.iter() {
            assert_rotation(&nearest_rotation(a));
        }
    }

    #[test]
    fn four_lanes_match_the_scalar_path_bit_for_bit() {
        let mut next = uniform(0x9E3779B97F4A7C15);
        for round in 0..500 {
            let mut a: [Mat3; LANES] = std::array::from_fn(|_| {
                [
                    [next(), next(), next()],
                    [next(), next(), next()],
                    [next(), next(), next()],
                ]
            });
            a[round % LANES] = match round % 3 {
                0 => [[0.0; 3]; 3],
                1 => [[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 0.0]],
                _ => [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            };
            let guess: [f64; LANES] = std::array::from_fn(|l| if l == 1 { f64::NAN } else { 1.0 + 0.3 * next() });
            let (r, e) = nearest_rotations(&a, guess);
            for l in 0..LANES {
                let (rs, es) = nearest_rotation_warm(&a[l], guess[l]);
                assert_eq!(r[l], rs);
                assert!(e[l] == es || (e[l].is_nan() && es.is_nan()));
            }
        }
    }

    #[test]
    fn maximises_the_objective_against_perturbations() {
        // Deterministic pseudo-random matrices, including reflections.
        let mut next = uniform(0x2545F4914F6CDD1D);
        for _ in 0..2000 {
            let a: Mat3 = [
                [next(), next(), next()],
                [next(), next(), next()],
                [next(), next(), next()],
            ];
            let r = nearest_rotation(&a);
            assert_rotation(&r);
            let best = objective(&r, &a);
            for axis in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]] {
                for angle in [1e-3, -1e-3] {
                    let perturbed = mat_mul(&rot(axis, angle), &r);
                    assert!(objective(&perturbed, &a) <= best + 1e-12);
                }
            }
        }
    }

    /// The f32 lane rotation of W matrices (rounded to f32), widened back for checking.
    fn rotations_f32<const W: usize>(a: &[Mat3], guess: f32) -> ([Mat3; W], [f32; W]) {
        let lanes: [[Lanes<f32, W>; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| Lanes(std::array::from_fn(|l| a[l][i][j] as f32))));
        let (r, e) = nearest_rotations_lanes(&lanes, [guess; W]);
        (std::array::from_fn(|l| lane(&r, l).map(|row| row.map(f64::from))), e)
    }

    fn random_matrices(seed: u64, count: usize) -> Vec<Mat3> {
        let mut next = uniform(seed);
        (0..count)
            .map(|_| {
                [
                    [next(), next(), next()],
                    [next(), next(), next()],
                    [next(), next(), next()],
                ]
            })
            .collect()
    }

    /// Orthonormal with det +1 to f32 round-off: the quaternion is unit to a few u = 2⁻²⁴ ≈
    /// 6e-8 after its f32 normalisation and RᵀR − I inherits about twice that plus R's own
    /// rounding (1.1e-6 seen); 4e-6 allows 64 u.
    fn assert_rotation_f32(r: &Mat3) {
        let rtr = mat_mul(&transpose(r), r);
        for i in 0..3 {
            for j in 0..3 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((rtr[i][j] - e).abs() < 4e-6, "not orthonormal: {r:?}");
            }
        }
        assert!((det(r) - 1.0).abs() < 4e-6, "det {}", det(r));
    }

    #[test]
    fn f32_lanes_give_proper_rotations_for_any_input() {
        let mut a = random_matrices(0x5851F42D4C957F2D, 4000);
        // Reflections, rank 0–2, both ends of the f32 range, non-finite.
        a.extend([
            [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            [[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 0.0]],
            [[0.0; 3]; 3],
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]],
            [[1e-20, 0.0, 0.0], [0.0, -3e-20, 0.0], [0.0, 0.0, 2e-20]],
            [[1e-40, 0.0, 0.0], [0.0, 1e-40, 0.0], [0.0, 0.0, 0.0]],
            [[3e18, 1e18, 0.0], [0.0, 2e18, 0.0], [0.0, 0.0, -1e18]],
            [[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [[f64::INFINITY, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ]);
        for chunk in a.chunks_exact(8) {
            for r in rotations_f32::<8>(chunk, f32::NAN).0 {
                assert_rotation_f32(&r);
            }
        }
    }

    #[test]
    fn f32_lanes_follow_the_f64_rotation() {
        // Random matrices and nearly collinear ones (σ2, σ3 down to 1e-3 of σ1, where the
        // top eigenvalue's gaps shrink towards `MIN_GAPS`).
        let mut a = random_matrices(0x2545F4914F6CDD1D, 2000);
        let mut next = uniform(7);
        for k in 0..400 {
            let thin = 10f64.powf(-3.0 * (k as f64 / 400.0));
            let stretch = [
                [1.0, 0.0, 0.0],
                [0.0, thin * next().abs(), 0.0],
                [0.0, 0.0, thin * next().abs()],
            ];
            let r0 = rot([next(), next(), next()], 3.0 * next());
            a.push(mat_mul(
                &r0,
                &mat_mul(&stretch, &transpose(&rot([next(), 1.0, next()], next()))),
            ));
        }
        let mut worst: f64 = 0.0;
        for chunk in a.chunks_exact(4) {
            let (r32, _) = rotations_f32::<4>(chunk, f32::NAN);
            for (m, r) in chunk.iter().zip(&r32) {
                // The reference rotates the same (rounded) input in f64.
                let r64 = nearest_rotation(&m.map(|row| row.map(|x| x as f32 as f64)));
                for i in 0..3 {
                    for j in 0..3 {
                        worst = worst.max((r[i][j] - r64[i][j]).abs());
                    }
                }
            }
        }
        // Well-conditioned rotations agree to ~2e-7 (f32 round-off); at the gap threshold
        // `MIN_GAPS` = 0.1 the error model gives ε_P/P′² ≈ 1e-4, its constant ε_P ≈ 10 u known
        // to a factor of about 2: 2.5e-4 (1.6e-4 seen over these matrices).
        assert!(worst < 2.5e-4, "worst entry difference {worst:e}");
    }

    #[test]
    fn f32_lanes_do_not_depend_on_the_width() {
        let a = random_matrices(0x9E3779B97F4A7C15, 16 * 64);
        for chunk in a.chunks_exact(16) {
            let (r16, e16) = rotations_f32::<16>(chunk, 1.2);
            for (k, part) in chunk.chunks_exact(4).enumerate() {
                let (r4, e4) = rotations_f32::<4>(part, 1.2);
                assert_eq!(r4[..], r16[4 * k..4 * k + 4]);
                assert_eq!(e4.map(f32::to_bits)[..], e16.map(f32::to_bits)[4 * k..4 * k + 4]);
            }
        }
    }

    #[test]
    fn f32_lanes_maximise_the_objective_against_perturbations() {
        for chunk in random_matrices(0x853C49E6748FEA9B, 2000).chunks_exact(8) {
            let (r32, _) = rotations_f32::<8>(chunk, f32::NAN);
            for (a, r) in chunk.iter().zip(&r32) {
                let best = objective(r, a);
                for axis in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]] {
                    for angle in [1e-2, -1e-2] {
                        // A 1e-2 turn costs at least ~1e-4 × the gap of tr(RᵀA) unless the
                        // optimum is flat; f32 round-off of R costs ~1e-6 (‖A‖ ≤ 3).
                        let perturbed = mat_mul(&rot(axis, angle), r);
                        assert!(objective(&perturbed, a) <= best + 1e-5, "{a:?}");
                    }
                }
            }
        }
    }
}
