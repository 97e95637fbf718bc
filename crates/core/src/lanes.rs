//! `F64x4`: four f64 lanes with element-wise arithmetic, so that one piece of generic code
//! computes either one region (`f64`) or four regions at once. The lanes are independent
//! and evaluate exactly the scalar operations in the same order (Rust never fuses a
//! multiply-add by itself), so both paths give bit-identical results; the lane path only
//! overlaps four latency chains and lets the compiler use SIMD registers.

use std::ops::{Add, Div, Mul, Neg, Sub};

pub const LANES: usize = 4;

/// Scalar arithmetic that both `f64` and `F64x4` provide.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    fn splat(x: f64) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
}

// Aligned to a 128-bit vector, so that packed instructions may take lanes straight from memory.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(align(16))]
pub struct F64x4(pub [f64; LANES]);

impl Real for F64x4 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64x4([x; LANES])
    }
}

macro_rules! lanewise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $method(self, rhs: F64x4) -> F64x4 {
                let mut out = [0.0; LANES];
                for l in 0..LANES {
                    out[l] = self.0[l] $op rhs.0[l];
                }
                F64x4(out)
            }
        }
    };
}

lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        F64x4(self.0.map(|x| -x))
    }
}

/// Lane `l` of a matrix of lanes.
#[inline(always)]
pub fn lane<const R: usize, const C: usize>(m: &[[F64x4; C]; R], l: usize) -> [[f64; C]; R] {
    // Loops rather than `map`, which the compiler left as out-of-line calls in the kernel.
    let mut out = [[0.0; C]; R];
    for i in 0..R {
        for j in 0..C {
            out[i][j] = m[i][j].0[l];
        }
    }
    out
}
