//! SPEC §3's pixel rule, written once: a channel's linear value `x` is stored as
//! `round(255·clamp(x, 0, 1))`, no sRGB transfer, as the `Rgba8Unorm` target stores it.
//! Every CPU image that stands for a GPU one (the raymarch reference, the star pass's
//! reference, Celestia's sprite look, a photograph's own bytes) goes through it.

/// `round(255·clamp(x, 0, 1))` as a byte (NaN gives 0).
pub fn unorm8(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// An opaque RGBA pixel of three linear channels, each by [`unorm8`].
pub fn rgba8(rgb: [f32; 3]) -> image::Rgba<u8> {
    image::Rgba([unorm8(rgb[0]), unorm8(rgb[1]), unorm8(rgb[2]), 255])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_to_nearest_and_clamps() {
        // Hand values: 0.5·255 = 127.5 rounds away from zero; 1/255 steps land exactly.
        assert_eq!(unorm8(0.5), 128);
        assert_eq!(unorm8(127.4 / 255.0), 127);
        assert_eq!(unorm8(3.0 / 255.0), 3);
        assert_eq!(unorm8(-0.2), 0);
        assert_eq!(unorm8(7.0), 255);
        assert_eq!(unorm8(f32::NAN), 0);
        assert_eq!(rgba8([0.0, 1.0, 0.2]), image::Rgba([0, 255, 51, 255]));
    }
}
