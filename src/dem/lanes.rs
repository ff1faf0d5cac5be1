//! Several contacts side by side: the number type of the contact law.
//!
//! The contact law ([`super::contact`]) is written once, generic over [`Lane`]. `f64` is the
//! one-contact instantiation; [`F64s<L>`] carries L independent contacts, one per lane, through
//! the same sequence of IEEE operations (add, sub, mul, div and sqrt are correctly rounded
//! lane by lane), so every lane is bit-for-bit the `f64` result. Branches that differ from
//! contact to contact (stick or slip) are written as [`Lane::select`] of both outcomes.
//!
//! The lane operations are plain loops over fixed-length arrays: inside a function compiled
//! with `#[target_feature(enable = "avx2")]` LLVM turns each into one 256-bit instruction
//! (the SSE2 baseline gets two 128-bit ones), without intrinsics or unsafe code here.

use num_traits::Zero;
use std::ops::{
    Add, AddAssign, BitAnd, BitOr, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign,
};

/// True when the CPU has AVX2 and FMA (std caches the check).
pub fn wide_vectors() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Define `$wide`: the function `$f` (generic over the dimension only) compiled for AVX2 and
/// FMA, which the default x86-64 target (SSE2) lacks; [`wide_call!`] calls whichever the CPU
/// runs. `$f` must be `#[inline(always)]`, so that its body is compiled inside `$wide` (a
/// closure would not be inlined there). Rust never contracts a multiply and an add into an
/// FMA on its own, so both give the same bits.
macro_rules! wide_variant {
    (fn $wide:ident<const $d:ident: usize>($($a:ident: $t:ty),* $(,)?) $(-> $r:ty)? = $f:ident) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn $wide<const $d: usize>($($a: $t),*) $(-> $r)? {
            $f::<$d>($($a),*)
        }
    };
}
pub(crate) use wide_variant;

/// `$wide(args)` when the CPU has AVX2 and FMA, else `$f(args)` (see [`wide_variant!`]).
macro_rules! wide_call {
    ($wide:ident, $f:ident, $($a:expr),* $(,)?) => {{
        #[cfg(target_arch = "x86_64")]
        let r = if $crate::dem::lanes::wide_vectors() {
            // SAFETY: `wide_vectors` checked at run time that the CPU has AVX2 and FMA.
            unsafe { $wide($($a),*) }
        } else {
            $f($($a),*)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let r = $f($($a),*);
        r
    }};
}
pub(crate) use wide_call;

/// A number type the contact law can run on: one contact (`f64`) or several ([`F64s`]).
pub trait Lane:
    nalgebra::Scalar
    + Copy
    + Zero
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// Per-lane truth value.
    type Mask: Copy + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask>;
    /// Number of lanes.
    const WIDTH: usize;
    /// Lanes from `a[0..WIDTH]`.
    fn load(a: &[f64]) -> Self;
    /// Lanes into `a[0..WIDTH]`.
    fn store(self, a: &mut [f64]);
    /// Every lane set to `x`.
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// self > other, lane by lane.
    fn gt(self, other: Self) -> Self::Mask;
    /// self ≠ 0, lane by lane.
    fn nonzero(self) -> Self::Mask;
    /// `a` where `mask` holds, else `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
}

impl Lane for f64 {
    type Mask = bool;
    const WIDTH: usize = 1;
    #[inline(always)]
    fn load(a: &[f64]) -> Self {
        a[0]
    }
    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        a[0] = self;
    }
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn nonzero(self) -> bool {
        self != 0.0
    }
    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask {
            a
        } else {
            b
        }
    }
}

/// L contacts, one per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct F64s<const L: usize>(pub [f64; L]);

/// Lane mask of [`F64s`]: all bits set (true) or clear (false), as vector compares produce,
/// so that [`Lane::select`] is a bitwise blend.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Mask64s<const L: usize>(pub [u64; L]);

impl<const L: usize> F64s<L> {
    #[inline(always)]
    fn map2(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut r = self.0;
        for x in &mut r {
            *x = f(*x);
        }
        Self(r)
    }

    #[inline(always)]
    fn mask(self, o: Self, f: impl Fn(f64, f64) -> bool) -> Mask64s<L> {
        Mask64s(std::array::from_fn(|l| {
            if f(self.0[l], o.0[l]) {
                u64::MAX
            } else {
                0
            }
        }))
    }
}

macro_rules! lane_binary_op {
    ($tr:ident, $f:ident, $tra:ident, $fa:ident, $op:tt) => {
        impl<const L: usize> $tr for F64s<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.map2(o, |a, b| a $op b)
            }
        }
        impl<const L: usize> $tra for F64s<L> {
            #[inline(always)]
            fn $fa(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}
lane_binary_op!(Add, add, AddAssign, add_assign, +);
lane_binary_op!(Sub, sub, SubAssign, sub_assign, -);
lane_binary_op!(Mul, mul, MulAssign, mul_assign, *);
lane_binary_op!(Div, div, DivAssign, div_assign, /);

impl<const L: usize> Neg for F64s<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const L: usize> Zero for F64s<L> {
    #[inline(always)]
    fn zero() -> Self {
        Self([0.0; L])
    }
    fn is_zero(&self) -> bool {
        self.0.iter().all(|&a| a == 0.0)
    }
}

macro_rules! mask_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> $tr for Mask64s<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut m = self.0;
                for l in 0..L {
                    m[l] $op o.0[l];
                }
                Self(m)
            }
        }
    };
}
mask_op!(BitAnd, bitand, &=);
mask_op!(BitOr, bitor, |=);

impl<const L: usize> Lane for F64s<L> {
    type Mask = Mask64s<L>;
    const WIDTH: usize = L;
    #[inline(always)]
    fn load(a: &[f64]) -> Self {
        let mut r = [0.0; L];
        r.copy_from_slice(&a[..L]);
        Self(r)
    }
    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        a[..L].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self([x; L])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> Mask64s<L> {
        self.mask(other, |a, b| a > b)
    }
    #[inline(always)]
    fn nonzero(self) -> Mask64s<L> {
        self.mask(Self::zero(), |a, b| a != b)
    }
    #[inline(always)]
    fn select(mask: Mask64s<L>, a: Self, b: Self) -> Self {
        Self(std::array::from_fn(|l| {
            let m = mask.0[l];
            f64::from_bits((a.0[l].to_bits() & m) | (b.0[l].to_bits() & !m))
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_follow_the_scalar_operations() {
        // Each lane must be the f64 result of the same operation, to the bit, including the
        // select of both outcomes and the masks (values chosen to hit both sides).
        let a = F64s([2.0, 0.5, 1e-300, 3.0]);
        let b = F64s([3.0, 0.5, 7.0, 0.0]);
        type Op<T> = fn(T, T) -> T;
        let ops: [(Op<f64>, Op<F64s<4>>); 4] = [
            (|x, y| x + y, |x, y| x + y),
            (|x, y| x - y, |x, y| x - y),
            (|x, y| x * y, |x, y| x * y),
            (|x, y| x / y, |x, y| x / y),
        ];
        for (scalar, lanes) in ops {
            let r = lanes(a, b);
            for l in 0..4 {
                assert_eq!(r.0[l].to_bits(), scalar(a.0[l], b.0[l]).to_bits());
            }
        }
        let m = a.gt(b) | b.nonzero();
        let s = F64s::select(m & a.nonzero(), a.sqrt(), -b.abs());
        for l in 0..4 {
            let (x, y) = (a.0[l], b.0[l]);
            let ms = (x.gt(y) | y.nonzero()) & x.nonzero();
            assert_eq!(
                s.0[l].to_bits(),
                f64::select(ms, x.sqrt(), -y.abs()).to_bits()
            );
        }
    }
}
