//! The embedded font: DejaVu Sans, registered once with plotters' `ab_glyph` text backend.

use std::sync::OnceLock;

use plotters::style::{FontStyle, register_font};

use crate::{Error, Result};

/// DejaVu Sans 2.37 (Debian fonts-dejavu-core 2.37-6); licence in `assets/README.md`.
static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name figures use. Registered under "sans-serif" too, plotters' default.
pub(crate) const FAMILY: &str = "DejaVu Sans";

/// Registers the font (first call only). Fails only if the embedded file is not a font.
pub(crate) fn ensure_registered() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        [FAMILY, "sans-serif"].iter().all(|name| {
            register_font(name, FontStyle::Normal, DEJAVU_SANS).is_ok()
                && register_font(name, FontStyle::Bold, DEJAVU_SANS).is_ok()
        })
    });
    if ok { Ok(()) } else { Err(Error::Font) }
}
