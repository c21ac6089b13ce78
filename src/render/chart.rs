//! What the charts share (feature `chart`): the font their text is drawn in
//! and the ways drawing one fails. The charts themselves live with the figures
//! they draw (`bench::chart`, `accuracy::chart`).

use super::output::OutputError;
use std::path::PathBuf;

/// Why a chart could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    #[error("no TrueType font found for the chart's text; set SVOCAST_FONT to a .ttf file")]
    NoFont,
    #[error("the font file is not a usable TrueType font")]
    BadFont,
    #[error("drawing the chart: {0}")]
    Draw(String),
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl ChartError {
    /// A plotters drawing error, whose backend error types differ per backend.
    pub fn draw(e: impl std::fmt::Debug) -> ChartError {
        ChartError::Draw(format!("{e:?}"))
    }
}

/// Where a TrueType font for the chart's text may be: `SVOCAST_FONT`, then the
/// usual locations of DejaVu and Liberation. Reading a font file keeps plotters
/// on pure-Rust text rendering (ab_glyph) rather than fontconfig and freetype.
fn find_font() -> Result<&'static [u8], ChartError> {
    let mut candidates: Vec<PathBuf> =
        std::env::var_os("SVOCAST_FONT").map(PathBuf::from).into_iter().collect();
    candidates.extend(
        [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
            "/usr/share/fonts/liberation/LiberationSans-Regular.ttf",
            "/Library/Fonts/Arial.ttf",
            "C:\\Windows\\Fonts\\arial.ttf",
        ]
        .map(PathBuf::from),
    );
    for p in &candidates {
        if let Ok(bytes) = std::fs::read(p) {
            // plotters keeps registered fonts for the life of the process.
            return Ok(Box::leak(bytes.into_boxed_slice()));
        }
    }
    Err(ChartError::NoFont)
}

/// Registers the chart font as plotters' "sans-serif", once per process.
pub fn register_font() -> Result<(), ChartError> {
    use plotters::style::FontStyle;
    // Whether the font was found and took (plotters keeps it).
    static REGISTER: std::sync::OnceLock<Result<(), bool>> = std::sync::OnceLock::new();
    let registered = REGISTER.get_or_init(|| {
        let bytes = find_font().map_err(|_| false)?;
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).map_err(|_| true)
    });
    match registered {
        Ok(()) => Ok(()),
        Err(false) => Err(ChartError::NoFont),
        Err(true) => Err(ChartError::BadFont),
    }
}
