//! `Quad`: four floats held in the target's SIMD registers (SSE2 on x86-64, simd128 in wasm;
//! f64 as two 128-bit halves), with element-wise arithmetic, for the kernel's points
//! (`precision::Point`). The compiler does not pack the per-pair sums of 4-entry arrays by
//! itself (it kept every entry in its own scalar register), so the kernel states the vectors.
//! Every operation is the IEEE operation of each entry on its own, so a `Quad` computes
//! exactly what four scalars would, on every target; other targets use plain arrays.

use std::ops::{Add, Mul, Sub};

/// Four floats of type `Elem` with element-wise arithmetic.
pub trait Quad:
    Copy + Send + Sync + std::fmt::Debug + PartialEq + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self>
{
    type Elem;
    fn new(v: [Self::Elem; 4]) -> Self;
    fn to_array(self) -> [Self::Elem; 4];
    fn splat(x: Self::Elem) -> Self;
    /// Entry `a` (0..4) in all four entries.
    fn broadcast(self, a: usize) -> Self;
}

/// Add, Sub and Mul of a quad type from the intrinsics of its registers: one register
/// (`one`) or two halves (`two`), called in an `unsafe` block where the target requires it
/// (x86-64, whose baseline instructions every CPU of the target has).
#[cfg(any(target_arch = "x86_64", all(target_arch = "wasm32", target_feature = "simd128")))]
macro_rules! quad_ops {
    ($t:ident, $kind:ident $($unsafe:ident)?: $add:path, $sub:path, $mul:path) => {
        quad_ops!(@op $t, $kind, Add, add, $add, $($unsafe)?);
        quad_ops!(@op $t, $kind, Sub, sub, $sub, $($unsafe)?);
        quad_ops!(@op $t, $kind, Mul, mul, $mul, $($unsafe)?);
        impl std::fmt::Debug for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                self.to_array().fmt(f)
            }
        }
        impl PartialEq for $t {
            fn eq(&self, other: &Self) -> bool {
                self.to_array() == other.to_array()
            }
        }
    };
    (@op $t:ident, one, $trait:ident, $method:ident, $f:path, $($unsafe:ident)?) => {
        impl $trait for $t {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                $t($($unsafe)? { $f(self.0, rhs.0) })
            }
        }
    };
    (@op $t:ident, two, $trait:ident, $method:ident, $f:path, $($unsafe:ident)?) => {
        impl $trait for $t {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                let ([a0, a1], [b0, b1]) = (self.0, rhs.0);
                $t($($unsafe)? { [$f(a0, b0), $f(a1, b1)] })
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Quad;
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Sub};

    // SAFETY (every `unsafe` below): SSE2 is part of every x86-64 CPU, and the stores write
    // into arrays of the stored length.

    /// Four f32 in one SSE register.
    #[derive(Clone, Copy)]
    #[repr(transparent)]
    pub struct Quad32(__m128);
    quad_ops!(Quad32, one unsafe: _mm_add_ps, _mm_sub_ps, _mm_mul_ps);

    impl Quad for Quad32 {
        type Elem = f32;
        #[inline(always)]
        fn new(v: [f32; 4]) -> Self {
            Quad32(unsafe { _mm_setr_ps(v[0], v[1], v[2], v[3]) })
        }
        #[inline(always)]
        fn to_array(self) -> [f32; 4] {
            let mut out = [0.0; 4];
            unsafe { _mm_storeu_ps(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        fn splat(x: f32) -> Self {
            Quad32(unsafe { _mm_set1_ps(x) })
        }
        #[inline(always)]
        fn broadcast(self, a: usize) -> Self {
            let v = self.0;
            Quad32(unsafe {
                match a {
                    0 => _mm_shuffle_ps::<0x00>(v, v),
                    1 => _mm_shuffle_ps::<0x55>(v, v),
                    2 => _mm_shuffle_ps::<0xAA>(v, v),
                    _ => _mm_shuffle_ps::<0xFF>(v, v),
                }
            })
        }
    }

    /// Four f64 in two SSE2 registers.
    #[derive(Clone, Copy)]
    pub struct Quad64(pub(super) [__m128d; 2]);
    quad_ops!(Quad64, two unsafe: _mm_add_pd, _mm_sub_pd, _mm_mul_pd);

    impl Quad for Quad64 {
        type Elem = f64;
        #[inline(always)]
        fn new(v: [f64; 4]) -> Self {
            Quad64(unsafe { [_mm_setr_pd(v[0], v[1]), _mm_setr_pd(v[2], v[3])] })
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            unsafe {
                _mm_storeu_pd(out.as_mut_ptr(), self.0[0]);
                _mm_storeu_pd(out.as_mut_ptr().add(2), self.0[1]);
            }
            out
        }
        #[inline(always)]
        fn splat(x: f64) -> Self {
            Quad64([unsafe { _mm_set1_pd(x) }; 2])
        }
        #[inline(always)]
        fn broadcast(self, a: usize) -> Self {
            let h = self.0[a / 2];
            Quad64(
                [unsafe {
                    if a.is_multiple_of(2) {
                        _mm_unpacklo_pd(h, h)
                    } else {
                        _mm_unpackhi_pd(h, h)
                    }
                }; 2],
            )
        }
    }
}

/// Four f64 in one AVX register, for the code compiled for AVX2 alone: the kernel computes
/// in it where `dispatch!` runs an AVX2 build, and keeps its points as `Quad64`.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::x86::Quad64;
    use super::Quad;
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Sub};

    // SAFETY (every `unsafe` below): only the AVX2 builds of `dispatch!` and `dispatch_wide!`
    // name this type (as `Float::Wide`; `Float` and this module are private to the crate), and
    // they run only where `Isa::available` found AVX2 (which implies AVX).

    #[derive(Clone, Copy)]
    #[repr(transparent)]
    pub struct Avx64(__m256d);
    quad_ops!(Avx64, one unsafe: _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd);

    impl Quad for Avx64 {
        type Elem = f64;
        #[inline(always)]
        fn new(v: [f64; 4]) -> Self {
            Avx64(unsafe { _mm256_setr_pd(v[0], v[1], v[2], v[3]) })
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        fn splat(x: f64) -> Self {
            Avx64(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn broadcast(self, a: usize) -> Self {
            let v = self.0;
            Avx64(unsafe {
                match a {
                    0 => _mm256_permute4x64_pd::<0x00>(v),
                    1 => _mm256_permute4x64_pd::<0x55>(v),
                    2 => _mm256_permute4x64_pd::<0xAA>(v),
                    _ => _mm256_permute4x64_pd::<0xFF>(v),
                }
            })
        }
    }

    impl From<Quad64> for Avx64 {
        #[inline(always)]
        fn from(q: Quad64) -> Self {
            let [lo, hi] = q.0;
            Avx64(unsafe { _mm256_set_m128d(hi, lo) })
        }
    }

    impl From<Avx64> for Quad64 {
        #[inline(always)]
        fn from(q: Avx64) -> Self {
            Quad64(unsafe { [_mm256_castpd256_pd128(q.0), _mm256_extractf128_pd::<1>(q.0)] })
        }
    }
}

#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod wasm {
    use super::Quad;
    use std::arch::wasm32::*;
    use std::ops::{Add, Mul, Sub};

    /// Four f32 in one simd128 register.
    #[derive(Clone, Copy)]
    #[repr(transparent)]
    pub struct Quad32(v128);
    quad_ops!(Quad32, one: f32x4_add, f32x4_sub, f32x4_mul);

    impl Quad for Quad32 {
        type Elem = f32;
        #[inline(always)]
        fn new(v: [f32; 4]) -> Self {
            Quad32(f32x4(v[0], v[1], v[2], v[3]))
        }
        #[inline(always)]
        fn to_array(self) -> [f32; 4] {
            let v = self.0;
            [
                f32x4_extract_lane::<0>(v),
                f32x4_extract_lane::<1>(v),
                f32x4_extract_lane::<2>(v),
                f32x4_extract_lane::<3>(v),
            ]
        }
        #[inline(always)]
        fn splat(x: f32) -> Self {
            Quad32(f32x4_splat(x))
        }
        #[inline(always)]
        fn broadcast(self, a: usize) -> Self {
            let v = self.0;
            Quad32(match a {
                0 => i32x4_shuffle::<0, 0, 0, 0>(v, v),
                1 => i32x4_shuffle::<1, 1, 1, 1>(v, v),
                2 => i32x4_shuffle::<2, 2, 2, 2>(v, v),
                _ => i32x4_shuffle::<3, 3, 3, 3>(v, v),
            })
        }
    }

    /// Four f64 in two simd128 registers.
    #[derive(Clone, Copy)]
    pub struct Quad64([v128; 2]);
    quad_ops!(Quad64, two: f64x2_add, f64x2_sub, f64x2_mul);

    impl Quad for Quad64 {
        type Elem = f64;
        #[inline(always)]
        fn new(v: [f64; 4]) -> Self {
            Quad64([f64x2(v[0], v[1]), f64x2(v[2], v[3])])
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            let [a, b] = self.0;
            [
                f64x2_extract_lane::<0>(a),
                f64x2_extract_lane::<1>(a),
                f64x2_extract_lane::<0>(b),
                f64x2_extract_lane::<1>(b),
            ]
        }
        #[inline(always)]
        fn splat(x: f64) -> Self {
            Quad64([f64x2_splat(x); 2])
        }
        #[inline(always)]
        fn broadcast(self, a: usize) -> Self {
            let h = self.0[a / 2];
            Quad64(
                [if a.is_multiple_of(2) {
                    i64x2_shuffle::<0, 0>(h, h)
                } else {
                    i64x2_shuffle::<1, 1>(h, h)
                }; 2],
            )
        }
    }
}

// Built for the tests everywhere, so that the fallback is checked on this machine too.
#[cfg(any(
    test,
    not(any(target_arch = "x86_64", all(target_arch = "wasm32", target_feature = "simd128")))
))]
mod plain {
    use super::Quad;
    use std::ops::{Add, Mul, Sub};

    macro_rules! plain_quad {
        ($t:ident, $e:ty) => {
            /// Four floats in an array, for targets without the registers above.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct $t([$e; 4]);
            impl Add for $t {
                type Output = Self;
                #[inline(always)]
                fn add(self, rhs: Self) -> Self {
                    $t(std::array::from_fn(|k| self.0[k] + rhs.0[k]))
                }
            }
            impl Sub for $t {
                type Output = Self;
                #[inline(always)]
                fn sub(self, rhs: Self) -> Self {
                    $t(std::array::from_fn(|k| self.0[k] - rhs.0[k]))
                }
            }
            impl Mul for $t {
                type Output = Self;
                #[inline(always)]
                fn mul(self, rhs: Self) -> Self {
                    $t(std::array::from_fn(|k| self.0[k] * rhs.0[k]))
                }
            }
            impl Quad for $t {
                type Elem = $e;
                #[inline(always)]
                fn new(v: [$e; 4]) -> Self {
                    $t(v)
                }
                #[inline(always)]
                fn to_array(self) -> [$e; 4] {
                    self.0
                }
                #[inline(always)]
                fn splat(x: $e) -> Self {
                    $t([x; 4])
                }
                #[inline(always)]
                fn broadcast(self, a: usize) -> Self {
                    $t([self.0[a]; 4])
                }
            }
        };
    }
    plain_quad!(Quad32, f32);
    plain_quad!(Quad64, f64);
}

#[cfg(target_arch = "x86_64")]
pub use avx::Avx64;
#[cfg(not(any(target_arch = "x86_64", all(target_arch = "wasm32", target_feature = "simd128"))))]
pub use plain::{Quad32, Quad64};
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
pub use wasm::{Quad32, Quad64};
#[cfg(target_arch = "x86_64")]
pub use x86::{Quad32, Quad64};

#[cfg(test)]
mod tests {
    use super::*;

    fn check<T, Q>(a: [T; 4], b: [T; 4])
    where
        T: Copy + PartialEq + std::fmt::Debug + Add<Output = T> + Sub<Output = T> + Mul<Output = T>,
        Q: Quad<Elem = T>,
    {
        let (qa, qb) = (Q::new(a), Q::new(b));
        assert_eq!(qa.to_array(), a);
        assert_eq!((qa + qb).to_array(), std::array::from_fn(|k| a[k] + b[k]));
        assert_eq!((qa - qb).to_array(), std::array::from_fn(|k| a[k] - b[k]));
        assert_eq!((qa * qb).to_array(), std::array::from_fn(|k| a[k] * b[k]));
        for k in 0..4 {
            assert_eq!(qa.broadcast(k).to_array(), [a[k]; 4]);
        }
        assert_eq!(Q::splat(a[1]).to_array(), [a[1]; 4]);
    }

    /// Every entry by itself, with values whose products and sums round (and underflow).
    #[test]
    fn quads_compute_what_their_entries_would() {
        let (a32, b32) = ([1.1, -2.3, 3.0e-30, 7.7], [0.1, 4.9, -1.0e-20, 1.0e30]);
        let (a64, b64) = ([1.1, -2.3, 3.0e-300, 7.7], [0.1, 4.9, -1.0e-200, 1.0e300]);
        check::<f32, Quad32>(a32, b32);
        check::<f64, Quad64>(a64, b64);
        check::<f32, plain::Quad32>(a32, b32);
        check::<f64, plain::Quad64>(a64, b64);
        #[cfg(target_arch = "x86_64")]
        if crate::Isa::Avx2.available() {
            check::<f64, Avx64>(a64, b64);
            let q = Quad64::new(a64);
            assert_eq!(Quad64::from(Avx64::from(q)).to_array(), a64);
        }
    }
}
