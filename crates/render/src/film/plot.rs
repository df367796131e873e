//! `bubble film --plot`: the reflectance spectrum of one film, and the strip of reflected
//! colours against thickness (Newton's interference colours), as a PNG a person can read.
//!
//! Drawn with `plotters` on its bitmap backend; text is set in Ubuntu Light, the
//! TrueType face egui already ships (`epaint_default_fonts`), through `ab_glyph`.

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use image::RgbImage;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::colour::{ColourModel, FilmColourer};
use super::optics::FilmStack;
use super::FilmError;
use crate::image_out::linear_to_srgb;

/// What to draw.
#[derive(Clone, Debug)]
pub struct PlotSpec {
    pub stack: FilmStack,
    pub thickness_nm: f64,
    pub angle_deg: f64,
    pub model: ColourModel,
    /// Wavelengths of the spectrum panel, nm (at least two, increasing).
    pub wavelengths_nm: Vec<f64>,
    /// The strip covers 0..=this thickness.
    pub strip_max_nm: f64,
}

/// Size of the figure in pixels.
pub const PLOT_SIZE: (u32, u32) = (960, 640);

/// The family name the font is registered under; plotters' own defaults (tick labels)
/// ask for "sans-serif", so registering it under that name covers every text.
const FONT: &str = "sans-serif";

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The curves of the spectrum panel: name in the legend, colour, value.
type Series = (&'static str, RGBColor, fn(&super::FilmResponse) -> f64);
const SERIES: [Series; 3] = [
    ("Rs (s-polarised)", RGBColor(40, 90, 220), |r| r.rs),
    ("Rp (p-polarised)", RGBColor(220, 60, 40), |r| r.rp),
    ("R (unpolarised)", RGBColor(20, 20, 20), |r| r.r()),
];

/// Where a panel's data lands in the image: its plotting area in pixels and the value
/// ranges of its axes (what the tests use to find a curve).
#[derive(Clone, Debug, PartialEq)]
pub struct Axes {
    pub x_px: Range<i32>,
    pub y_px: Range<i32>,
    pub x: Range<f64>,
    pub y: Range<f64>,
}

impl Axes {
    fn of(chart: &Chart<'_, '_>, x: Range<f64>, y: Range<f64>) -> Self {
        let (x_px, y_px) = chart.plotting_area().get_pixel_range();
        Self { x_px, y_px, x, y }
    }

    /// Pixel of the data point (x, y); pixel y grows downwards.
    pub fn pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let fx = (x - self.x.start) / (self.x.end - self.x.start);
        let fy = (y - self.y.start) / (self.y.end - self.y.start);
        (
            self.x_px.start as f64 + fx * (self.x_px.end - self.x_px.start) as f64,
            self.y_px.end as f64 - fy * (self.y_px.end - self.y_px.start) as f64,
        )
    }
}

fn register_font() -> Result<(), FilmError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(FilmError::BadPlot(
            "the built-in font could not be read".into(),
        ))
    }
}

fn draw_error(e: impl std::fmt::Display) -> FilmError {
    FilmError::BadPlot(format!("drawing failed: {e}"))
}

/// Where [`render_plot_with_layout`] put the data.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotLayout {
    /// Wavelength (nm) against reflectance.
    pub spectrum: Axes,
    /// Thickness (nm) across; the colour band fills `y` 0 to [`STRIP_TOP`].
    pub strip: Axes,
    /// Gain applied to the strip's linear colours before sRGB encoding.
    pub strip_exposure: f64,
}

/// Height of the colour band in the strip's (unit) y range; the marker sits above it.
pub const STRIP_TOP: f64 = 0.8;

/// Draws the figure.
pub fn render_plot(spec: &PlotSpec) -> Result<RgbImage, FilmError> {
    render_plot_with_layout(spec).map(|(img, _)| img)
}

/// [`render_plot`], also saying where the data went.
pub fn render_plot_with_layout(spec: &PlotSpec) -> Result<(RgbImage, PlotLayout), FilmError> {
    let wl = &spec.wavelengths_nm;
    if wl.len() < 2
        || wl.windows(2).any(|w| w[1] <= w[0])
        || spec.strip_max_nm.is_nan()
        || spec.strip_max_nm <= 0.0
    {
        return Err(FilmError::BadPlot(
            "needs at least two increasing wavelengths and a positive strip range".into(),
        ));
    }
    register_font()?;
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let layout = {
        let root = BitMapBackend::with_buffer(&mut buf, PLOT_SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let stack = spec.stack;
        let title = format!(
            "Thin film n = {:.3} between {:.3} and {:.3}, d = {:.0} nm, θ = {:.1}°",
            stack.film_ior, stack.outer_ior, stack.inner_ior, spec.thickness_nm, spec.angle_deg
        );
        let root = root
            .titled(&title, (FONT, 24).into_font().color(&BLACK))
            .map_err(draw_error)?;
        let (top, bottom) = root.split_vertically(390);
        let spectrum = draw_spectrum(&top, spec)?;
        let (strip, strip_exposure) = draw_strip(&bottom, spec)?;
        root.present().map_err(draw_error)?;
        PlotLayout {
            spectrum,
            strip,
            strip_exposure,
        }
    };
    let img = RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| FilmError::BadPlot("bitmap of the wrong size".into()))?;
    Ok((img, layout))
}

/// Reflectance against wavelength: Rs, Rp and their mean, with a legend.
fn draw_spectrum(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    spec: &PlotSpec,
) -> Result<Axes, FilmError> {
    let wl = &spec.wavelengths_nm;
    let cos = spec.angle_deg.to_radians().cos();
    let resp: Vec<_> = wl
        .iter()
        .map(|&l| spec.stack.evaluate(spec.thickness_nm, cos, l))
        .collect();
    let peak = resp
        .iter()
        .map(|r| r.rs.max(r.rp).max(r.r()))
        .fold(0.0f64, f64::max);
    // Head room for the legend above the highest curve.
    let ymax = (peak * 1.3).max(1e-3);
    let xrange = wl[0]..wl[wl.len() - 1];
    let mut chart = ChartBuilder::on(area)
        .caption("Reflectance spectrum", (FONT, 20))
        .margin_left(10)
        .margin_right(30)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(xrange.clone(), 0.0..ymax)
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .x_desc("wavelength λ (nm)")
        .y_desc("reflectance (fraction of incident power)")
        .x_labels(10)
        .y_labels(6)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(draw_error)?;
    for (name, colour, f) in SERIES {
        let width = if name.starts_with("R ") { 3 } else { 2 };
        chart
            .draw_series(LineSeries::new(
                wl.iter().zip(&resp).map(|(&l, r)| (l, f(r))),
                colour.stroke_width(width),
            ))
            .map_err(draw_error)?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(width))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .label_font((FONT, 16))
        .draw()
        .map_err(draw_error)?;
    Ok(Axes::of(&chart, xrange, 0.0..ymax))
}

/// Newton's colours: the reflected colour against thickness at the same angle, with a
/// marker at the film's thickness. Returns the axes and the exposure.
fn draw_strip(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    spec: &PlotSpec,
) -> Result<(Axes, f64), FilmError> {
    let cos = spec.angle_deg.to_radians().cos();
    let colourer = FilmColourer::new(spec.model, spec.stack)?;
    let dmax = spec.strip_max_nm;
    let colour_at = |d: f64| colourer.rgb_rec709(d, cos).r;
    // Films reflect a few per cent: expose so the brightest fringe is at Y ≈ 0.8.
    let peak = (0..1000)
        .map(|i| {
            let c = colour_at((i as f64 + 0.5) / 1000.0 * dmax);
            0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
        })
        .fold(0.0f64, f64::max);
    let exposure = if peak > 0.0 { 0.8 / peak } else { 1.0 };
    let caption = format!(
        "Reflected colour against thickness (model {}, exposure ×{:.1})",
        spec.model.name(),
        exposure
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 20))
        .margin_left(10)
        .margin_right(30)
        .margin_bottom(10)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..dmax, 0.0..1.0)
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_y_axis()
        .x_desc("film thickness d (nm)")
        .x_labels(10)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .draw()
        .map_err(draw_error)?;
    let encode =
        |v: f64| (linear_to_srgb((v * exposure).clamp(0.0, 1.0) as f32) * 255.0).round() as u8;
    // One band per pixel column of the plotting area, coloured at its centre.
    let (x_px, _) = chart.plotting_area().get_pixel_range();
    let n = (x_px.end - x_px.start).max(1) as usize;
    chart
        .draw_series((0..n).map(|i| {
            let (d0, d1) = (i as f64 / n as f64 * dmax, (i + 1) as f64 / n as f64 * dmax);
            let c = colour_at(0.5 * (d0 + d1)).map(encode);
            Rectangle::new(
                [(d0, 0.0), (d1, STRIP_TOP)],
                RGBColor(c[0], c[1], c[2]).filled(),
            )
        }))
        .map_err(draw_error)?;
    if spec.thickness_nm <= dmax {
        let d = spec.thickness_nm;
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (d, 0.5 * (1.0 + STRIP_TOP)),
                9,
                BLACK.filled(),
            )))
            .map_err(draw_error)?;
    }
    Ok((Axes::of(&chart, 0.0..dmax, 0.0..1.0), exposure))
}

/// Renders and writes a PNG through the product's write-then-rename helper, so a reader
/// never sees half a file and a failed write keeps the previous one.
pub fn write_plot(path: &Path, spec: &PlotSpec) -> Result<(), FilmError> {
    use bubble_sim::io::atomic::{write_via, AtomicWriteError};
    let img = render_plot(spec)?;
    write_via(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })
    .map_err(|e| FilmError::PlotIo {
        path: path.display().to_string(),
        message: match e {
            AtomicWriteError::Io(e) => e.to_string(),
            AtomicWriteError::Write(e) => e,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(angle_deg: f64) -> PlotSpec {
        PlotSpec {
            stack: FilmStack::new(1.0, 1.333, 1.0).unwrap(),
            thickness_nm: 500.0,
            angle_deg,
            model: ColourModel::Rgb3,
            wavelengths_nm: (0..=80).map(|i| 380.0 + 5.0 * i as f64).collect(),
            strip_max_nm: 2000.0,
        }
    }

    /// Whether a pixel within `r` of (x, y) is within `tol` of `colour` per channel.
    fn near(img: &RgbImage, (x, y): (f64, f64), r: i64, colour: RGBColor, tol: i32) -> bool {
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        (cy - r..=cy + r).any(|py| {
            (cx - r..=cx + r).any(|px| {
                if px < 0 || py < 0 || px >= img.width() as i64 || py >= img.height() as i64 {
                    return false;
                }
                let p = img.get_pixel(px as u32, py as u32).0;
                let c = [colour.0, colour.1, colour.2];
                (0..3).all(|k| (p[k] as i32 - c[k] as i32).abs() <= tol)
            })
        })
    }

    #[test]
    fn curves_are_drawn_where_the_data_is() {
        // At 60° the s and p reflectances differ by a factor of several, so the
        // three curves are apart and each can be found at its own height.
        let s = spec(60.0);
        let (img, layout) = render_plot_with_layout(&s).unwrap();
        let axes = &layout.spectrum;
        assert_eq!(img.dimensions(), PLOT_SIZE);
        let cos = s.angle_deg.to_radians().cos();
        for l in [450.0, 550.0, 650.0] {
            let r = s.stack.evaluate(s.thickness_nm, cos, l);
            for (name, colour, f) in SERIES {
                let at = axes.pixel(l, f(&r));
                assert!(
                    near(&img, at, 2, colour, 40),
                    "{name} at {l} nm (R = {:.4}) not drawn at {at:?}",
                    f(&r)
                );
            }
            // And not where the data is not: half way between R and Rs, which
            // are tens of pixels apart at these wavelengths.
            let (x, y) = axes.pixel(l, 0.5 * (r.rs + r.r()));
            assert!(axes.pixel(l, r.rs).1 + 12.0 < y && y + 12.0 < axes.pixel(l, r.r()).1);
            for (name, colour, _) in SERIES {
                assert!(!near(&img, (x, y), 1, colour, 40), "stray {name} at {l} nm");
            }
        }
        // Room for the axes and their labels, and the strip below the spectrum.
        assert!(axes.x_px.start > 60 && axes.x_px.end < PLOT_SIZE.0 as i32);
        assert!(axes.y_px.start > 40 && axes.y_px.end < layout.strip.y_px.start);
    }

    #[test]
    fn strip_shows_the_film_colour_of_each_thickness() {
        let s = spec(0.0);
        let (img, layout) = render_plot_with_layout(&s).unwrap();
        let colourer = FilmColourer::new(s.model, s.stack).unwrap();
        let encode = |v: f64| {
            (linear_to_srgb((v * layout.strip_exposure).clamp(0.0, 1.0) as f32) * 255.0).round()
        };
        let (x0, x1) = (layout.strip.x_px.start, layout.strip.x_px.end);
        let n = (x1 - x0) as f64;
        for d in [5.0, 150.0, 300.0, 450.0, 800.0, 1900.0] {
            let (x, y) = layout.strip.pixel(d, 0.5 * STRIP_TOP);
            let got = img.get_pixel(x.round() as u32, y.round() as u32).0;
            // The column's colour is the film's at the column centre; allow the
            // neighbouring columns for the rounding of band edges to pixels.
            let i = x.round() - x0 as f64;
            let want: Vec<[f32; 3]> = [i - 1.0, i, i + 1.0]
                .iter()
                .map(|&k| {
                    colourer
                        .rgb_rec709((k + 0.5) / n * s.strip_max_nm, 1.0)
                        .r
                        .map(encode)
                })
                .collect();
            for k in 0..3 {
                let lo = want.iter().map(|w| w[k]).fold(f32::MAX, f32::min);
                let hi = want.iter().map(|w| w[k]).fold(f32::MIN, f32::max);
                let g = got[k] as f32;
                assert!(
                    g >= lo - 1.0 && g <= hi + 1.0,
                    "{d} nm: {got:?} vs {want:?}"
                );
            }
        }
        // A film of a few nm reflects almost nothing ("black film"): far darker
        // than the brightest fringe of the strip.
        let sum = |x: f64, y: f64| {
            let p = img.get_pixel(x.round() as u32, y.round() as u32).0;
            p.iter().map(|&c| c as u32).sum::<u32>()
        };
        let (x, y) = layout.strip.pixel(5.0, 0.5 * STRIP_TOP);
        let brightest = (x0..x1).map(|x| sum(x as f64, y)).max().unwrap();
        assert!(4 * sum(x, y) < brightest, "{} vs {brightest}", sum(x, y));
    }

    #[test]
    fn text_is_drawn_with_the_font() {
        // Anti-aliased TrueType text leaves intermediate greys in the title band,
        // which a 1-bit bitmap font or missing text would not.
        let (img, layout) = render_plot_with_layout(&spec(0.0)).unwrap();
        let band = layout.spectrum.y_px.start.min(40) as u32;
        let pixels = || (0..img.width()).flat_map(|x| (0..band).map(move |y| (x, y)));
        let grey = pixels()
            .filter(|&(x, y)| {
                let p = img.get_pixel(x, y).0;
                p[0] > 60 && p[0] < 200 && p[0] == p[1] && p[1] == p[2]
            })
            .count();
        let dark = pixels()
            .filter(|&(x, y)| img.get_pixel(x, y).0[0] < 60)
            .count();
        assert!(
            grey > 100 && dark > 50,
            "title: {grey} grey, {dark} dark pixels"
        );
    }

    #[test]
    fn bad_spec_is_an_error() {
        let mut s = spec(0.0);
        s.wavelengths_nm = vec![500.0];
        assert!(matches!(render_plot(&s), Err(FilmError::BadPlot(_))));
        let mut s = spec(0.0);
        s.strip_max_nm = 0.0;
        assert!(matches!(render_plot(&s), Err(FilmError::BadPlot(_))));
    }

    #[test]
    fn writes_a_png_of_the_plot_size_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("film.png");
        write_plot(&path, &spec(30.0)).unwrap();
        let img = image::open(&path).unwrap();
        assert_eq!((img.width(), img.height()), PLOT_SIZE);
        // Only the PNG is left: the temporary file was renamed over it.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let missing = dir.path().join("no/such/dir/film.png");
        let e = write_plot(&missing, &spec(30.0)).unwrap_err().to_string();
        assert!(e.contains("cannot write the film plot"), "{e}");
    }
}
