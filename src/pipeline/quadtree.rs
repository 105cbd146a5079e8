//! The quadtree's geometry: a tile at quadtree level `l` of `levels` covers `2^(levels-l)`
//! pixels square of the padded root square; its four children are produced in the order
//! of eq. (9)'s `(i, j)` below (docs/algorithm.md §3.2).

/// Children of a tile in the order the units produce them: `(i, j)` of eq. (9) (`i = +1`
/// the right half, `j = +1` the upper half): top left, top right, bottom left, bottom
/// right.
pub const CHILDREN: [(i8, i8); 4] = [(-1, 1), (1, 1), (-1, -1), (1, -1)];

/// The position at the next level of child `(i, j)` of the tile at `(tx, ty)` (rows
/// counted from the top).
#[inline(always)]
pub const fn child_position(tx: u32, ty: u32, (i, j): (i8, i8)) -> (u32, u32) {
    (2 * tx + (i > 0) as u32, 2 * ty + (j < 0) as u32)
}

/// The pixels `[x0, y0, x1, y1]` (inclusive) of the tile at `(tx, ty)` whose side is
/// `side` pixels.
#[inline(always)]
pub const fn tile_rect(tx: u32, ty: u32, side: u32) -> [u32; 4] {
    [
        tx * side,
        ty * side,
        (tx + 1) * side - 1,
        (ty + 1) * side - 1,
    ]
}

/// The quadtree level of the depth-coherence tiles of a quadtree of `levels` levels with
/// `depth.tile_levels = k`: `k` levels above the pixel, but not above the level at which
/// the traversal cuts the frame into independent blocks ([`BLOCK_LEVEL`]); `None` when
/// off.
pub fn coherence_level(levels: u32, k: u32) -> Option<u32> {
    let l = levels.saturating_sub(k).max(levels.min(BLOCK_LEVEL));
    (k > 0 && l < levels).then_some(l)
}

/// The quadtree level whose tiles the traversal walks as independent blocks (in
/// parallel, each depth first from its own root): the frame's top levels are walked
/// once above it.
pub const BLOCK_LEVEL: u32 = 4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn children_tile_their_parent() {
        for (tx, ty) in [(0, 0), (3, 5), (17, 2)] {
            let parent = tile_rect(tx, ty, 8);
            let mut covered = [[false; 8]; 8];
            for c in CHILDREN {
                let (cx, cy) = child_position(tx, ty, c);
                let r = tile_rect(cx, cy, 4);
                assert!(r[0] >= parent[0] && r[2] <= parent[2]);
                assert!(r[1] >= parent[1] && r[3] <= parent[3]);
                for y in r[1]..=r[3] {
                    for x in r[0]..=r[2] {
                        let cell = &mut covered[(y - parent[1]) as usize][(x - parent[0]) as usize];
                        assert!(!*cell);
                        *cell = true;
                    }
                }
                // The upper half (j = +1) is the rows nearer the top.
                assert_eq!(c.1 > 0, r[1] == parent[1]);
                assert_eq!(c.0 > 0, r[0] > parent[0]);
            }
            assert!(covered.iter().flatten().all(|&c| c));
        }
    }
}
