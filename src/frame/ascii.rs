//! ASCII-art coverage maps: the readable form of an image in test failures and logs.

use super::Frame;

/// Character of a hit pixel.
pub const HIT: char = '#';
/// Character of a missed pixel.
pub const MISS: char = '.';

/// One line per row, top row first: [`HIT`] or [`MISS`] per pixel.
pub fn coverage(frame: &Frame) -> String {
    let mut s = String::with_capacity((frame.width as usize + 1) * frame.height as usize);
    for row in frame.pixels.chunks(frame.width.max(1) as usize) {
        s.extend(row.iter().map(|p| if p.hit() { HIT } else { MISS }));
        s.push('\n');
    }
    s
}
