//! `Lanes<T, W>`: W floats (f32 or f64) with element-wise arithmetic, so that one piece of
//! generic code computes either one region (`f64`) or W regions at once. The lanes are
//! independent and evaluate exactly the scalar operations in the same order (Rust never fuses
//! a multiply-add by itself), so a lane's result does not depend on the width or on which
//! lanes share its group; the lane path only overlaps W latency chains and lets the compiler
//! use SIMD registers.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Regions per group in f64 (at every level) and in f32 on the 128-bit baselines.
pub const LANES: usize = 4;
/// The widest group: f32 on AVX2 and AVX-512 (8 lanes of 32 bits).
pub const MAX_LANES: usize = 8;

/// Scalar arithmetic that `f32`, `f64` and their lanes provide.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// `x` rounded to this type (exact for the small constants the kernel uses).
    fn splat(x: f64) -> Self;
}

/// A lane's own type: what the per-lane tests and selects of the lane code need.
pub trait Scalar: Real + PartialOrd + Default + Send + Sync + std::fmt::Debug + 'static {
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    fn is_nan(self) -> bool;
    fn is_finite(self) -> bool;
    fn to_f64(self) -> f64;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
}

impl Real for f32 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x as f32
    }
}

macro_rules! scalar {
    ($t:ty) => {
        impl Scalar for $t {
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn is_nan(self) -> bool {
                <$t>::is_nan(self)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
        }
    };
}

scalar!(f64);
scalar!(f32);

// Aligned to a 128-bit vector, so that packed instructions may take lanes straight from memory.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(align(16))]
pub struct Lanes<T, const W: usize>(pub [T; W]);

/// Four f64 lanes, the rotation's group in f64.
pub type F64x4 = Lanes<f64, LANES>;

impl<T: Scalar, const W: usize> Real for Lanes<T, W> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Lanes([T::splat(x); W])
    }
}

macro_rules! lanewise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<T: Scalar, const W: usize> $trait for Lanes<T, W> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                let mut out = self.0;
                for l in 0..W {
                    out[l] = self.0[l] $op rhs.0[l];
                }
                Lanes(out)
            }
        }
    };
}

lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl<T: Scalar, const W: usize> Neg for Lanes<T, W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut out = self.0;
        for x in out.iter_mut() {
            *x = -*x;
        }
        Lanes(out)
    }
}

impl<T: Scalar, const W: usize> Lanes<T, W> {
    /// √x per lane.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        let mut out = self.0;
        for x in out.iter_mut() {
            *x = x.sqrt();
        }
        Lanes(out)
    }
}

/// Lane `l` of a matrix of lanes.
#[inline(always)]
pub fn lane<T: Scalar, const W: usize, const R: usize, const C: usize>(
    m: &[[Lanes<T, W>; C]; R],
    l: usize,
) -> [[T; C]; R] {
    // Loops rather than `map`, which the compiler left as out-of-line calls in the kernel.
    let mut out = [[T::default(); C]; R];
    for i in 0..R {
        for j in 0..C {
            out[i][j] = m[i][j].0[l];
        }
    }
    out
}
