//! sRGB encoding of the linear RGB every renderer shades in: PNGs, PSNR and expectation
//! files all see the same 8-bit values.

use super::Frame;

/// The sRGB transfer function (IEC 61966-2-1) of a linear value, clamped to `[0, 1]`.
#[inline]
pub fn encode(linear: f32) -> f32 {
    let c = linear.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// A linear value as an 8-bit sRGB code (rounded to nearest); NaN gives 0.
#[inline]
pub fn to_u8(linear: f32) -> u8 {
    if linear.is_nan() {
        return 0;
    }
    (encode(linear) * 255.0).round() as u8
}

/// A pixel's shaded colour as 8-bit sRGB.
#[inline]
pub fn pixel_rgb8(rgb: [f32; 3]) -> [u8; 3] {
    rgb.map(to_u8)
}

/// The shaded image as row-major 8-bit sRGB triples, top row first.
pub fn rgb8(frame: &Frame) -> Vec<u8> {
    frame
        .pixels
        .iter()
        .flat_map(|p| pixel_rgb8(p.rgb))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_is_continuous_monotone_and_hits_the_ends() {
        assert_eq!(to_u8(0.0), 0);
        assert_eq!(to_u8(1.0), 255);
        assert_eq!(to_u8(2.0), 255);
        assert_eq!(to_u8(-1.0), 0);
        // The two branches meet at the knee.
        let k = 0.003_130_8f32;
        assert!((12.92 * k - (1.055 * k.powf(1.0 / 2.4) - 0.055)).abs() < 1e-6);
        // sRGB 128/255 = 0.50196 is linear 0.21586.
        assert_eq!(to_u8(0.2159), 128);
        assert_eq!(to_u8(0.2157), 128);
        assert_eq!(to_u8(0.2140), 127);
        let mut last = 0.0;
        for i in 0..=1000 {
            let e = encode(i as f32 / 1000.0);
            assert!(e >= last);
            last = e;
        }
    }
}
