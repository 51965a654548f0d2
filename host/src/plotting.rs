//! Plot helpers shared by the objective plots, the training curves and the
//! study reports.
//!
//! Plots must render on a machine without system fonts, so the crate bundles
//! DejaVu Sans (Bitstream Vera licence) and registers it with plotters'
//! `ab_glyph` text backend before anything is drawn.

use std::sync::Once;

use plotters::style::{FontStyle, register_font};

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the bundled font under the family name `sans-serif`. Call before
/// drawing; calling it again is free.
pub fn ensure_font() {
    REGISTER.call_once(|| {
        // The bundled file is a valid TrueType font, so this cannot fail at run time
        // unless the asset is corrupted at build time; a failure is then reported
        // by the first text draw.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// The family name every cliplab plot uses for text.
pub const FONT_FAMILY: &str = "sans-serif";
