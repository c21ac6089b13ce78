//! Morton (Z-order) codes for voxel coordinates.
//!
//! The octree's child index convention (thesis 2.1, figure 2.4) sets a bit when a
//! point lies on the *negative* side of a splitting plane, x being the highest bit.
//! Morton codes here are plain coordinate interleavings (x highest, z lowest, per
//! level) so that sorting by code sorts by voxel position; [`child_slot`] converts
//! one level's three bits into the thesis's child index.

/// The deepest tree a 64-bit Morton code can address (3 × 21 = 63 bits).
pub const MAX_LEVELS: u32 = 21;

#[inline]
fn spread(v: u64) -> u64 {
    // Insert two zero bits between each of the low 21 bits.
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f00000000ffff;
    x = (x | (x << 16)) & 0x1f0000ff0000ff;
    x = (x | (x << 8)) & 0x100f00f00f00f00f;
    x = (x | (x << 4)) & 0x10c30c30c30c30c3;
    x = (x | (x << 2)) & 0x1249249249249249;
    x
}

#[inline]
fn compact(v: u64) -> u64 {
    let mut x = v & 0x1249249249249249;
    x = (x | (x >> 2)) & 0x10c30c30c30c30c3;
    x = (x | (x >> 4)) & 0x100f00f00f00f00f;
    x = (x | (x >> 8)) & 0x1f0000ff0000ff;
    x = (x | (x >> 16)) & 0x1f00000000ffff;
    x = (x | (x >> 32)) & 0x1f_ffff;
    x
}

/// Interleaves integer voxel coordinates (each < 2²¹) into a Morton code.
#[inline]
pub fn encode(x: u32, y: u32, z: u32) -> u64 {
    (spread(x as u64) << 2) | (spread(y as u64) << 1) | spread(z as u64)
}

/// Inverse of [`encode`].
#[inline]
pub fn decode(code: u64) -> [u32; 3] {
    [compact(code >> 2) as u32, compact(code >> 1) as u32, compact(code) as u32]
}

/// The thesis's child index (bit set = below the centre plane; x = 4, y = 2, z = 1)
/// of the cell whose lowest Morton triple is `octant` (bit set = above the plane).
#[inline]
pub fn child_slot(octant: u64) -> usize {
    (!octant & 7) as usize
}

/// Inverse of [`child_slot`]: the Morton octant of thesis child index `slot`.
#[inline]
pub fn slot_octant(slot: usize) -> u64 {
    (!slot & 7) as u64
}

/// The *path key* of voxel (x, y, z) in a tree of `levels` levels: the sequence of
/// thesis child indices from the root down, three bits a level, root's child
/// highest. Its low three bits are the voxel's child index in its parent,
/// `key >> 3` is the parent's key, and sorting a level by key gives the order in
/// which a breadth-first walk that visits children by ascending index meets them.
#[inline]
pub fn path_key(x: u32, y: u32, z: u32, levels: u32) -> u64 {
    encode(x, y, z) ^ level_mask(levels)
}

/// Inverse of [`path_key`].
#[inline]
pub fn path_key_coords(key: u64, levels: u32) -> [u32; 3] {
    decode(key ^ level_mask(levels))
}

#[inline]
fn level_mask(levels: u32) -> u64 {
    if levels == 0 {
        0
    } else {
        u64::MAX >> (64 - 3 * levels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_decode_round_trip() {
        for &(x, y, z) in &[(0, 0, 0), (1, 2, 3), (0x1f_ffff, 0, 7), (12345, 999_999, 2_000_000)] {
            assert_eq!(decode(encode(x, y, z)), [x, y, z]);
        }
        assert_eq!(encode(1, 0, 0), 4);
        assert_eq!(encode(0, 1, 0), 2);
        assert_eq!(encode(0, 0, 1), 1);
        assert_eq!(encode(2, 0, 0), 32);
    }

    #[test]
    fn slot_convention_matches_thesis() {
        // Octant 0 (below every plane) is thesis child 7, and back.
        assert_eq!(child_slot(0), 7);
        assert_eq!(child_slot(7), 0);
        assert_eq!(child_slot(4), 3); // above x, below y and z → y and z bits set
        for s in 0..8 {
            assert_eq!(child_slot(slot_octant(s)), s);
        }
    }

    #[test]
    fn path_keys_carry_child_slots() {
        // Level 2 voxel (3, 0, 1): root child is (1,0,0) octant → slot 3; then (1,0,1) → slot 2.
        let k = path_key(3, 0, 1, 2);
        assert_eq!(k & 7, 2);
        assert_eq!(k >> 3, 3);
        assert_eq!(path_key_coords(k, 2), [3, 0, 1]);
        assert_eq!(path_key(0, 0, 0, 0), 0);
    }
}
