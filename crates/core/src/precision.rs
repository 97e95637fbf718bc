//! The float type of the shape-matching iterations (`Precision`) and the instruction-set level
//! they are compiled for (`Isa`).
//!
//! The M iterations (moment gather, rotation and fit, blend: eq. 3–7) store and compute in
//! the chosen precision; the rotation's Newton and adjugate thresholds scale with its
//! epsilon. Everything else stays f64 in both: the state (positions, velocities) and the
//! sums over the whole mesh (rigid frame, volume), where f32 would lose digits.
//!
//! No level fuses multiply-adds (Rust never contracts `a * b + c`), so every level evaluates
//! the same IEEE operations in the same order and gives bit-identical results; the wider
//! levels only pack more of them per instruction.

use crate::error::{input, CoreError};
#[cfg(target_arch = "x86_64")]
use crate::quad::Avx64;
use crate::quad::{Quad, Quad32, Quad64};
use crate::rotation::RotationFloat;
use std::ops::AddAssign;

/// Storage and arithmetic of the shape-matching iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    F32,
    F64,
}

impl Precision {
    pub fn parse(name: &str) -> Result<Self, CoreError> {
        match name {
            "f32" => Ok(Precision::F32),
            "f64" => Ok(Precision::F64),
            other => input(format!("precision must be \"f32\" or \"f64\", got {other:?}")),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
}

/// `f32` or `f64`: what the generic kernel needs of its float type (its lanes' arithmetic and
/// rotation come with `RotationFloat`).
pub trait Float: RotationFloat + AddAssign {
    const PRECISION: Precision;
    /// Four of this type in SIMD registers: the kernel's `Point`, and what its baseline build
    /// computes in.
    type Quad: Quad<Elem = Self>;
    /// What the AVX2 builds compute in: a wider register where there is one (f64), loaded
    /// from and stored to `Quad`.
    type Wide: Quad<Elem = Self> + From<Self::Quad> + Into<Self::Quad>;
    /// The nearest value of this type.
    fn of(x: f64) -> Self;
}

impl Float for f64 {
    const PRECISION: Precision = Precision::F64;
    type Quad = Quad64;
    #[cfg(target_arch = "x86_64")]
    type Wide = Avx64;
    #[cfg(not(target_arch = "x86_64"))]
    type Wide = Quad64;
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
}

impl Float for f32 {
    const PRECISION: Precision = Precision::F32;
    type Quad = Quad32;
    type Wide = Quad32;
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
}

/// A point or vector of the kernel's float type: x, y, z and a zero, so that one point is one
/// 128-bit (f32) or 256-bit (f64) load and its three coordinates take packed arithmetic.
pub type Point<F> = <F as Float>::Quad;

#[inline(always)]
pub fn point_of<F: Float>(v: [f64; 3]) -> Point<F> {
    Point::<F>::new([F::of(v[0]), F::of(v[1]), F::of(v[2]), F::default()])
}

/// (x, y, z, 1): a rest position in homogeneous coordinates, so that a moment's rows gather
/// the weighted sum in their fourth entry and an affine map's rows (L_a, o_a) apply as one
/// dot product.
#[inline(always)]
pub fn homogeneous<F: Float>(v: [f64; 3]) -> Point<F> {
    Point::<F>::new([F::of(v[0]), F::of(v[1]), F::of(v[2]), F::of(1.0)])
}

#[inline(always)]
pub fn point_to_f64<F: Float>(p: Point<F>) -> [f64; 3] {
    let [x, y, z, _] = p.to_array();
    [x.to_f64(), y.to_f64(), z.to_f64()]
}

/// The instruction-set level the kernel runs on: the target's baseline (SSE2 on x86-64, NEON
/// on aarch64, simd128 or scalar in wasm) or, on x86-64 where the CPU has them, AVX2 + FMA or
/// AVX-512. Chosen at run time, so one build runs on any CPU of its architecture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    Baseline,
    Avx2,
    Avx512,
}

impl Isa {
    /// Every level, narrowest first.
    pub const ALL: [Isa; 3] = [Isa::Baseline, Isa::Avx2, Isa::Avx512];

    /// The widest level this CPU runs.
    pub fn best() -> Self {
        Isa::ALL
            .into_iter()
            .rev()
            .find(|isa| isa.available())
            .unwrap_or(Isa::Baseline)
    }

    pub fn available(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                Isa::Avx2.available() && is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// "sse2", "avx2", "avx512"; the baseline is named after the target ("neon", "simd128",
    /// "scalar").
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => BASELINE_NAME,
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// A level by name ("baseline" is the target's baseline under any name); an error names a
    /// level this CPU lacks.
    pub fn parse(name: &str) -> Result<Self, CoreError> {
        let isa = match name {
            "baseline" => Isa::Baseline,
            n if n == BASELINE_NAME => Isa::Baseline,
            "avx2" => Isa::Avx2,
            "avx512" => Isa::Avx512,
            other => {
                return input(format!(
                    "isa must be one of \"baseline\", \"{BASELINE_NAME}\", \"avx2\", \"avx512\", got {other:?}"
                ))
            }
        };
        if !isa.available() {
            return input(format!("isa {name:?} is not supported by this CPU"));
        }
        Ok(isa)
    }
}

#[cfg(target_arch = "x86_64")]
const BASELINE_NAME: &str = "sse2";
#[cfg(target_arch = "aarch64")]
const BASELINE_NAME: &str = "neon";
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
const BASELINE_NAME: &str = "simd128";
#[cfg(not(any(
    target_arch = "x86_64",
    target_arch = "aarch64",
    all(target_arch = "wasm32", target_feature = "simd128")
)))]
const BASELINE_NAME: &str = "scalar";

/// Defines `$name::<F>(isa, args…)`, which runs the `#[inline(always)]` function `$body` compiled
/// for the level `isa` (the same generic code, built once per level), computing its points in
/// `F::Quad` on the baseline and in `F::Wide` on the AVX levels.
macro_rules! dispatch {
    ($(#[$doc:meta])* fn $name:ident => $body:ident ($($arg:ident: $ty:ty),* $(,)?)) => {
        $(#[$doc])*
        #[inline]
        fn $name<F: Float>(isa: Isa, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                fn avx2<F: Float>($($arg: $ty),*) {
                    $body::<F, F::Wide>($($arg),*)
                }
                #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
                fn avx512<F: Float>($($arg: $ty),*) {
                    $body::<F, F::Wide>($($arg),*)
                }
                match isa {
                    // SAFETY: a solver holds a level only after `Isa::available` confirmed it.
                    Isa::Avx2 => return unsafe { avx2::<F>($($arg),*) },
                    Isa::Avx512 => return unsafe { avx512::<F>($($arg),*) },
                    Isa::Baseline => {}
                }
            }
            let _ = isa;
            $body::<F, F::Quad>($($arg),*)
        }
    };
}
pub(crate) use dispatch;
/// As `dispatch!`, for a `$body::<F, W, Q>` generic over its lane width too: W regions per group,
/// 4 in f64 and on the baseline, 8 in f32 on AVX2 (a lane's result does not depend on W, so
/// every level still gives the same numbers). The AVX-512 level runs the AVX2 build of this
/// loop in both precisions: on the CPU measured (an AMD EPYC of family 26h) its AVX-512 builds were
/// slower, f32 16 wide by 8-10 % and f64 by 7-10 % a frame (docs/performance.md).
macro_rules! dispatch_wide {
    ($(#[$doc:meta])* fn $name:ident => $body:ident ($($arg:ident: $ty:ty),* $(,)?)) => {
        $(#[$doc])*
        #[inline]
        fn $name<F: Float>(isa: Isa, $($arg: $ty),*) {
            use $crate::lanes::LANES;
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                fn avx2<F: Float, const W: usize>($($arg: $ty),*) {
                    $body::<F, W, F::Wide>($($arg),*)
                }
                let f32 = F::PRECISION == $crate::precision::Precision::F32;
                // SAFETY: a solver holds a level only after `Isa::available` confirmed it, and
                // AVX-512 implies AVX2 and FMA there.
                match isa {
                    Isa::Avx2 | Isa::Avx512 if f32 => return unsafe { avx2::<F, 8>($($arg),*) },
                    Isa::Avx2 | Isa::Avx512 => return unsafe { avx2::<F, LANES>($($arg),*) },
                    Isa::Baseline => {}
                }
            }
            let _ = isa;
            $body::<F, LANES, F::Quad>($($arg),*)
        }
    };
}
pub(crate) use dispatch_wide;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_are_errors() {
        for p in [Precision::F32, Precision::F64] {
            assert_eq!(Precision::parse(p.name()).unwrap(), p);
        }
        assert!(Precision::parse("f16").unwrap_err().to_string().contains("f16"));
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            assert_eq!(Isa::parse(isa.name()).unwrap(), isa);
        }
        assert_eq!(Isa::parse("baseline").unwrap(), Isa::Baseline);
        assert!(Isa::parse("mmx").unwrap_err().to_string().contains("mmx"));
        assert!(Isa::best().available());
    }
}
