//! The one font of every plot: DejaVu Sans, embedded in the binary (`assets/fonts/`, Bitstream
//! Vera licence) and registered with plotters' `ab_glyph` backend under the family names the
//! plots use, so text is measured and drawn without looking up any system font.

use std::sync::Once;

use plotters::style::{FontStyle, register_font};

/// DejaVu Sans 2.37 (`assets/fonts/DejaVuSans.ttf`).
pub static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name the plots ask for.
pub const FAMILY: &str = "sans-serif";

/// Registers [`DEJAVU_SANS`] once per process; every plot calls this before it draws.
pub fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            // The bytes are a valid TrueType font (a unit test checks), so this cannot fail.
            let _ = register_font(FAMILY, style, DEJAVU_SANS);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_is_a_truetype_font_plotters_accepts() {
        assert_eq!(&DEJAVU_SANS[..4], &[0, 1, 0, 0], "TrueType signature");
        assert!(register_font("test-family", FontStyle::Normal, DEJAVU_SANS).is_ok());
        register();
    }
}
