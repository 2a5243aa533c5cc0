//! The floating-point types the electrical fields run in: `f64` (the default
//! everywhere) and `f32`.
//!
//! [`Real`] is [`num_traits::Float`] (arithmetic, fused multiply–add, `sqrt`, ...)
//! plus what the vector kernels need per type: the conversions at the `f64` boundary of
//! the crate, the default subnormal flush threshold of the ionic kernels, and the seed
//! and Newton-step count of the division-free reciprocal. It is sealed: implemented for
//! `f32` and `f64` only.
//!
//! Generic over `T: Real` (with `T = f64` as default type parameter): the ionic models
//! ([`crate::ionic::IonicModel`], [`crate::ionic::AlievPanfilov`]), the 5-point
//! diffusion ([`crate::fd::ConstantDiagonal`], [`crate::fd::DiffusionOperator`]), the
//! tensor diffusion of a deformed tissue ([`crate::fd::TensorDiffusion`]), the
//! stretch-activated source ([`crate::coupled::SacSource`]), the tissue stepper
//! ([`crate::electrics::TissueStepper`], [`crate::electrics::TissueState`]) and the
//! electrics of the coupled stepper ([`crate::coupled::CoupledStepper`]). Everything
//! else — time, parameters, the coupled state, the mechanics, the transfer, observables
//! and files — is `f64` only. `f32` halves the memory traffic and doubles
//! the SIMD lanes of the semi-implicit Aliev–Panfilov kernel (see `docs/electrics.md`
//! for its speed and accuracy).

use std::fmt::{Debug, Display};
use std::iter::Sum;

use num_traits::{Float, NumAssignOps};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// A floating-point type of the rigid electrical path (`f32` or `f64`; sealed).
pub trait Real:
    Float + NumAssignOps + Default + Debug + Display + Sum + Send + Sync + 'static + sealed::Sealed
{
    /// `"f32"` or `"f64"` (for messages and output metadata).
    const NAME: &'static str;

    /// Default flush-to-zero threshold of the ionic kernels: new values below it in
    /// magnitude are set to zero, so that subnormal numbers (about a hundred times
    /// slower on x86) never appear. Chosen so that the product of two stored values
    /// stays normal: `f64` `1e-150` (`1e-300 > 2.2e-308`), `f32` `1e-18`
    /// (`1e-36 > 1.18e-38`). Both are far below the round-off of `O(1)` values.
    const DEFAULT_FLUSH_BELOW: Self;

    /// Largest accepted flush threshold: `f64` `1e-100`, `f32` `1e-15` (a threshold
    /// must only remove values far below the round-off of `O(1)` values).
    const MAX_FLUSH_BELOW: f64;

    /// Newton steps `y <- y + y (1 - x y)` after [`Real::recip_seed`] that bring the
    /// division-free reciprocal within one ulp: the seed error `0.0506` squares to
    /// `2.6e-3, 6.5e-6, 4.2e-11, 1.8e-21`, so `f32` (half-ulp `6.0e-8`) needs 3 and
    /// `f64` (half-ulp `1.1e-16`) needs 4.
    const RECIP_NEWTON_STEPS: usize;

    /// The nearest value of this type to `x` (rounding; `f64` is the identity).
    fn narrow(x: f64) -> Self;

    /// The exact `f64` value of `self`.
    fn widen(self) -> f64;

    /// The exponent-negating bit trick `bits^-1(M - bits(x))`: an approximation of
    /// `1 / x` within `|x y0 - 1| <= 0.0506` for every normal `x` whose seed is normal
    /// (`|x| < 2^125` in `f32`, `2^1021` in `f64`; `M` per type, with the sign carried
    /// through the wrapping subtraction).
    fn recip_seed(self) -> Self;

    /// The unsigned integer of the type's width ([`Real::abs_bits`]).
    type Bits: Copy + Ord + Default + Send + Sync + std::fmt::Debug;

    /// The bits of `|x|` as an unsigned integer: for every non-NaN `x` they order as
    /// `|x|` does, and a NaN's are above those of infinity, so `|x| <= b` is
    /// `abs_bits(x) <= abs_bits(b)` for every `x` and finite `b` (a comparison that
    /// reduces with an integer `max`, NaN included).
    fn abs_bits(self) -> Self::Bits;

    /// The slices as their concrete type: lets a kernel written per precision with
    /// explicit SIMD (the AVX-512 tensor diffusion row of [`crate::fd`]) take generic
    /// fields.
    fn slices<const K: usize>(x: [&[Self]; K]) -> RealSlices<'_, K>;

    /// The mutable slice as its concrete type (see [`Real::slices`]).
    fn slice_mut(x: &mut [Self]) -> RealSliceMut<'_>;
}

impl Real for f64 {
    const NAME: &'static str = "f64";
    const DEFAULT_FLUSH_BELOW: f64 = 1e-150;
    const MAX_FLUSH_BELOW: f64 = 1e-100;
    const RECIP_NEWTON_STEPS: usize = 4;

    #[inline(always)]
    fn narrow(x: f64) -> f64 {
        x
    }

    #[inline(always)]
    fn widen(self) -> f64 {
        self
    }

    /// `M = 0x7FDE_6238_22FC_16E6`, error `<= 0.05061`.
    #[inline(always)]
    fn recip_seed(self) -> f64 {
        f64::from_bits(0x7FDE_6238_22FC_16E6_u64.wrapping_sub(self.to_bits()))
    }

    type Bits = u64;

    #[inline(always)]
    fn abs_bits(self) -> u64 {
        self.to_bits() & !(1 << 63)
    }

    #[inline(always)]
    fn slices<const K: usize>(x: [&[f64]; K]) -> RealSlices<'_, K> {
        RealSlices::F64(x)
    }

    #[inline(always)]
    fn slice_mut(x: &mut [f64]) -> RealSliceMut<'_> {
        RealSliceMut::F64(x)
    }
}

impl Real for f32 {
    const NAME: &'static str = "f32";
    const DEFAULT_FLUSH_BELOW: f32 = 1e-18;
    const MAX_FLUSH_BELOW: f64 = 1e-15;
    const RECIP_NEWTON_STEPS: usize = 3;

    #[inline(always)]
    fn narrow(x: f64) -> f32 {
        x as f32
    }

    #[inline(always)]
    fn widen(self) -> f64 {
        f64::from(self)
    }

    /// `M = 0x7EF3_11C2`, error `<= 0.05052` (measured over every mantissa of a binade;
    /// marginally better than the classic `0x7EF311C3` among the constants tried).
    #[inline(always)]
    fn recip_seed(self) -> f32 {
        f32::from_bits(0x7EF3_11C2_u32.wrapping_sub(self.to_bits()))
    }

    type Bits = u32;

    #[inline(always)]
    fn abs_bits(self) -> u32 {
        self.to_bits() & !(1 << 31)
    }

    #[inline(always)]
    fn slices<const K: usize>(x: [&[f32]; K]) -> RealSlices<'_, K> {
        RealSlices::F32(x)
    }

    #[inline(always)]
    fn slice_mut(x: &mut [f32]) -> RealSliceMut<'_> {
        RealSliceMut::F32(x)
    }
}

/// Slices of [`Real`] values as their concrete type ([`Real::slices`]).
#[derive(Debug)]
pub enum RealSlices<'a, const K: usize> {
    /// `f64` values.
    F64([&'a [f64]; K]),
    /// `f32` values.
    F32([&'a [f32]; K]),
}

/// A mutable slice of [`Real`] values as its concrete type ([`Real::slice_mut`]).
#[derive(Debug)]
pub enum RealSliceMut<'a> {
    /// `f64` values.
    F64(&'a mut [f64]),
    /// `f32` values.
    F32(&'a mut [f32]),
}

/// A choice of [`Real`] at run time (configuration key `precision`, CLI
/// `--precision`): `"f64"` (default) or `"f32"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Double precision.
    #[default]
    F64,
    /// Single precision.
    F32,
}

impl Precision {
    /// `"f64"` or `"f32"`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => f64::NAME,
            Precision::F32 => f32::NAME,
        }
    }

    /// Whether this is the default, `f64` (to leave it out of serialised configurations).
    pub fn is_f64(&self) -> bool {
        *self == Precision::F64
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Precision {
    type Err = Error;

    /// Parses `"f64"` or `"f32"`.
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "f64" => Ok(Precision::F64),
            "f32" => Ok(Precision::F32),
            other => Err(Error::Config(format!(
                "unknown precision `{other}` (expected f64 or f32)"
            ))),
        }
    }
}
