//! The child order one packet shares where its rays move the same way along
//! each axis (the `packet-fast` loops of eight and sixteen rays, thesis 2.2
//! without regrouping): children by index with the direction's sign bits
//! flipped, and for rays that cross two planes at one parameter the scalar
//! traversal's own list (appendix A.1.2's sort bits).

use super::scalar::{push_back_to_front, sort_bits};
use super::simd::{f32x8, lanes};

#[cfg(test)]
thread_local! {
    /// Tied rays seen by this thread, so a test can show it reached them.
    pub(crate) static TIED: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Moves bit c of `mask` to bit c ⊕ `flip`, for a 3-bit `flip`: one load from a
/// 2 KB table rather than three conditional shuffles per node visit.
#[inline(always)]
pub(crate) fn flip_bits(mask: u8, flip: usize) -> u8 {
    static TABLE: [[u8; 256]; 8] = {
        let mut t = [[0u8; 256]; 8];
        let mut flip = 0;
        while flip < 8 {
            let mut mask = 0;
            while mask < 256 {
                let mut c = 0;
                while c < 8 {
                    if mask & (1 << c) != 0 {
                        t[flip][mask] |= 1 << (c ^ flip);
                    }
                    c += 1;
                }
                mask += 1;
            }
            flip += 1;
        }
        t
    };
    TABLE[flip & 7][mask as usize]
}

/// For the tied rays, the scalar's child list (A, A ⊕ P_first, B ⊕ P_last, B by
/// crossings), with its sort-bit tie rule; returns per child, by flipped index
/// (child c in byte c ⊕ `flip`), the mask of rays that may enter it (all
/// untied rays, and the tied rays that list it).
#[cold]
#[inline(never)]
pub(crate) fn scalar_lists(tied: u8, cross: [u8; 3], lin: [u8; 3], t: [f32x8; 3], flip: usize) -> [u8; 8] {
    let (c, l) = (cross, lin);
    let t = t.map(lanes);
    #[cfg(test)]
    TIED.with(|n| n.set(n.get() + tied.count_ones() as u64));
    let mut keep = [!tied; 8];
    let mut q = tied;
    while q != 0 {
        let k = q.trailing_zeros() as usize;
        q &= q - 1;
        let bit = |m: [u8; 3]| -> usize { (0..3).map(|a| (((m[a] >> k) & 1) as usize) << (2 - a)).sum() };
        let ma = bit(l);
        let mb = ma ^ bit(c);
        // Uncrossed planes sort last, as FLT_MAX.
        let t = |axis: usize| if (c[axis] >> k) & 1 != 0 { t[axis][k] } else { f32::MAX };
        let (tx, ty, tz) = (t(0), t(1), t(2));
        let (tmin, tmax) = (tx.min(ty).min(tz), tx.max(ty).max(tz));
        let (pfirst, plast) = sort_bits([tx, ty, tz], tmin, tmax);
        push_back_to_front(ma, mb, pfirst, plast, [(); 5], |child, (), ()| keep[child ^ flip] |= 1 << k);
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flip_bits_moves_each_bit_to_its_mirrored_index() {
        for flip in 0..8 {
            for c in 0..8 {
                assert_eq!(flip_bits(1 << c, flip), 1 << (c ^ flip), "flip {flip}, bit {c}");
            }
            for mask in 0..=255u8 {
                let want = (0..8).filter(|c| mask & (1 << c) != 0).fold(0u8, |m, c| m | 1 << (c ^ flip));
                assert_eq!(flip_bits(mask, flip), want);
            }
        }
    }
}
