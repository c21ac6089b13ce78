//! The few SIMD wrappers the packet traversals use, kept apart from the
//! algorithms (Embree's style) so the traversal code reads as the thesis's
//! VEC- operations. Everything goes through `wide`, which picks SSE, AVX or a
//! scalar fallback per target: there are no architecture-specific intrinsics here.

/// Byte vectors, for the byte shuffles `packet-fast` uses where SSSE3 has
/// them (without it `wide` shuffles lane by lane, slower than the scalar
/// arithmetic the traversal uses instead).
#[cfg(target_feature = "ssse3")]
pub use wide::u8x16;
pub use wide::{f32x16, f32x8, i32x16, i32x8};

/// What the packet set-up ([`super::packet::clip`]) asks of a float vector,
/// so that one clip serves packets of eight rays (`f32x8`) and of sixteen
/// (`f32x16`): each method is the `wide` operation of the same name, lane by
/// lane, and so gives each lane the same bits at either width.
pub(crate) trait Floats:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::BitAnd<Output = Self>
    + std::ops::BitOr<Output = Self>
{
    const ZERO: Self;
    const ONE: Self;
    fn splat(v: f32) -> Self;
    /// The vector of lanes `lane(0)`, `lane(1)`, ….
    fn from_fn(lane: impl Fn(usize) -> f32) -> Self;
    fn simd_eq(self, o: Self) -> Self;
    fn simd_ne(self, o: Self) -> Self;
    fn simd_lt(self, o: Self) -> Self;
    fn simd_le(self, o: Self) -> Self;
    fn simd_gt(self, o: Self) -> Self;
    fn simd_ge(self, o: Self) -> Self;
    /// `wide`'s `select` of this mask.
    fn select(self, t: Self, f: Self) -> Self;
    /// `wide`'s NaN-ignoring `max` and `min` (not [`vmax`]'s fast forms).
    fn max(self, o: Self) -> Self;
    fn min(self, o: Self) -> Self;
    fn abs(self) -> Self;
    /// The lane bits of a comparison mask.
    fn bits(self) -> u32;
    /// The mask of the lanes whose bit is set in `bits`.
    fn mask_of(bits: u32) -> Self;
}

macro_rules! floats {
    ($f:ident, $i:ident) => {
        impl Floats for $f {
            const ZERO: Self = $f::ZERO;
            const ONE: Self = $f::ONE;
            #[inline(always)]
            fn splat(v: f32) -> Self {
                $f::splat(v)
            }
            #[inline(always)]
            fn from_fn(lane: impl Fn(usize) -> f32) -> Self {
                $f::new(std::array::from_fn(lane))
            }
            #[inline(always)]
            fn simd_eq(self, o: Self) -> Self {
                $f::simd_eq(self, o)
            }
            #[inline(always)]
            fn simd_ne(self, o: Self) -> Self {
                $f::simd_ne(self, o)
            }
            #[inline(always)]
            fn simd_lt(self, o: Self) -> Self {
                $f::simd_lt(self, o)
            }
            #[inline(always)]
            fn simd_le(self, o: Self) -> Self {
                $f::simd_le(self, o)
            }
            #[inline(always)]
            fn simd_gt(self, o: Self) -> Self {
                $f::simd_gt(self, o)
            }
            #[inline(always)]
            fn simd_ge(self, o: Self) -> Self {
                $f::simd_ge(self, o)
            }
            #[inline(always)]
            fn select(self, t: Self, f: Self) -> Self {
                $f::select(self, t, f)
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                $f::max(self, o)
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                $f::min(self, o)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $f::abs(self)
            }
            #[inline(always)]
            fn bits(self) -> u32 {
                self.to_bitmask() as u32
            }
            #[inline(always)]
            fn mask_of(bits: u32) -> Self {
                let lane_bits = $i::new(std::array::from_fn(|k| 1 << k));
                bytemuck::cast(($i::splat(bits as i32) & lane_bits).simd_eq(lane_bits))
            }
        }
    };
}
floats!(f32x8, i32x8);
floats!(f32x16, i32x16);

/// The lane bits of a comparison mask (the thesis's bitfield result of a
/// VEC-COMPARE): bit k set when lane k compared true.
#[inline(always)]
pub fn bits(mask: f32x8) -> u8 {
    mask.to_bitmask() as u8
}

/// The same for an integer comparison mask.
#[inline(always)]
pub fn bits_i(mask: i32x8) -> u8 {
    mask.to_bitmask() as u8
}

/// The lanes of `v` as an array (a store; the compiler keeps it in registers
/// where it can).
#[inline(always)]
pub fn lanes(v: f32x8) -> [f32; 8] {
    v.to_array()
}

/// Lane `k` of a vector in memory: one load, where [`lanes`] stores all eight.
#[inline(always)]
pub fn lane(v: &f32x8, k: usize) -> f32 {
    bytemuck::cast_ref::<f32x8, [f32; 8]>(v)[k]
}

/// Lane `i` of `v`.
#[inline(always)]
pub fn lane_i(v: i32x8, i: u32) -> i32 {
    v.to_array()[i as usize]
}

/// A float mask reinterpreted as an integer mask of the same lanes.
#[inline(always)]
pub fn as_i(mask: f32x8) -> i32x8 {
    bytemuck::cast(mask)
}

/// Expands an 8-bit lane mask to a vector mask (all ones in the lanes whose bit
/// is set).
#[inline(always)]
pub fn mask_of(bits: u8) -> f32x8 {
    <f32x8 as Floats>::mask_of(bits as u32)
}

/// Lane-wise min and max. The traversals never feed them NaN in a lane whose
/// result is used, so the cheap forms (no NaN fix-up) are exact; on ties of +0
/// and −0 they may pick the other zero than `f32::min`, which no result can
/// observe: zeros compare equal, and a world distance t0 + t·len of a zero t
/// equals t0 either way.
#[inline(always)]
pub fn vmin(a: f32x8, b: f32x8) -> f32x8 {
    a.fast_min(b)
}

#[inline(always)]
pub fn vmax(a: f32x8, b: f32x8) -> f32x8 {
    a.fast_max(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_round_trip_through_bits() {
        for b in 0..=255u8 {
            assert_eq!(bits(mask_of(b)), b);
            assert_eq!(<f32x8 as Floats>::mask_of(b as u32).bits(), b as u32);
        }
        for b in (0..=u16::MAX).step_by(7) {
            assert_eq!(<f32x16 as Floats>::mask_of(b as u32).bits(), b as u32);
        }
    }

    #[test]
    fn min_and_max_match_f32_on_non_nan_values() {
        let vals =
            [0.0f32, -0.0, 1.0, -1.0, f32::MAX, -f32::MAX, f32::INFINITY, f32::NEG_INFINITY, 1e-30, 0.5];
        for &x in &vals {
            for &y in &vals {
                let (a, b) = (f32x8::splat(x), f32x8::splat(y));
                // Equal as numbers (±0 may differ in sign, see vmin).
                assert!(lanes(vmin(a, b))[0] == x.min(y), "min({x}, {y})");
                assert!(lanes(vmax(a, b))[0] == x.max(y), "max({x}, {y})");
            }
        }
    }
}
