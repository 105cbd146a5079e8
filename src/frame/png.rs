//! PNG output of the shaded image (8-bit sRGB), written atomically.

use super::{Frame, srgb};
use crate::Error;
use image::ImageEncoder;
use std::path::Path;

/// Write row-major 8-bit RGB triples (top row first) as a PNG.
pub fn write_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), Error> {
    crate::io::write_atomic(path, |w| {
        image::codecs::png::PngEncoder::new(w)
            .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
            .map_err(std::io::Error::other)
    })
}

/// Write the frame's shaded image, sRGB-encoded.
pub fn write_shaded(path: &Path, frame: &Frame) -> Result<(), Error> {
    write_rgb8(path, frame.width, frame.height, &srgb::rgb8(frame))
}
