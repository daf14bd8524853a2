//! A figure draws itself on any plotters backend; [`render`] writes it as SVG and PNG.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// A picture format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics: text stays text, for documents and browsers.
    Svg,
    /// A raster image, for places that show no SVG.
    Png,
}

impl Format {
    /// Both formats, the default of every command.
    pub const ALL: [Format; 2] = [Format::Svg, Format::Png];

    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Svg => "svg",
            Self::Png => "png",
        }
    }

    /// Parses `svg` or `png`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "svg" => Ok(Self::Svg),
            "png" => Ok(Self::Png),
            _ => Err(format!("`{s}`: expected svg or png")),
        }
    }
}

/// The error of a drawing call on backend `DB`.
pub type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A plot: its size and how to draw it on a backend.
pub trait Figure {
    /// Width and height; pixels (PNG) or SVG user units.
    fn size(&self) -> (u32, u32);

    /// Draws the whole picture on `root` (already cleared to white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Writes `figure` to `stem` + `.svg` / `.png` for each of `formats`; returns the files.
pub fn render<F: Figure + ?Sized>(
    figure: &F,
    stem: &Path,
    formats: &[Format],
) -> Result<Vec<PathBuf>> {
    super::font::register();
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut written = Vec::new();
    for &format in formats {
        let path = stem.with_extension(format.extension());
        let fail = |e: String| anyhow::anyhow!("cannot draw {}: {e}", path.display());
        match format {
            Format::Svg => {
                let root = SVGBackend::new(&path, figure.size()).into_drawing_area();
                paint(figure, &root).map_err(|e| fail(e.to_string()))?;
            }
            Format::Png => {
                let root = BitMapBackend::new(&path, figure.size()).into_drawing_area();
                paint(figure, &root).map_err(|e| fail(e.to_string()))?;
            }
        }
        written.push(path);
    }
    Ok(written)
}

fn paint<F: Figure + ?Sized, DB: DrawingBackend>(
    figure: &F,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()
}

/// Text of `size` pixels in the embedded font.
pub fn text(size: u32) -> TextStyle<'static> {
    (super::font::FAMILY, size).into_font().into()
}

/// The colour of policy `name`: fixed for the four built-in policies, so a policy looks the same
/// in every plot; other names take the palette in order of `index`.
pub fn policy_color(name: &str, index: usize) -> RGBColor {
    match name {
        "nearest" => PALETTE[0],
        "regret" => PALETTE[1],
        "auction" => PALETTE[2],
        "attention" => PALETTE[3],
        _ => PALETTE[4 + index % (PALETTE.len() - 4)],
    }
}

/// A colour-blind-friendly palette (Okabe and Ito, 2008).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(213, 94, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
    RGBColor(0, 0, 0),
];

/// `[0, hi]` padded by 8 % above (at least `[0, 1]`), for axes that start at zero.
pub fn zero_based(hi: f64) -> std::ops::Range<f64> {
    let hi = if hi.is_finite() && hi > 0.0 { hi } else { 1.0 };
    0.0..hi * 1.08
}

/// The series labels of `chart`, in its upper right corner.
pub fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> DrawResult<DB> {
    chart
        .configure_series_labels()
        .label_font(text(13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
}

/// An axis label for `v`: no decimals where none are needed (`1800`, not `1800.0`), at most two
/// otherwise (`0.25`).
pub fn number_label(v: &f64) -> String {
    if v.fract() == 0.0 || v.abs() >= 100.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_drop_needless_decimals() {
        assert_eq!(number_label(&1800.0), "1800");
        assert_eq!(number_label(&0.25), "0.25");
        assert_eq!(number_label(&0.5), "0.5");
        assert_eq!(zero_based(0.0), 0.0..1.08);
        assert_eq!(zero_based(f64::NAN), 0.0..1.08);
    }
}
