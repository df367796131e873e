//! `bubble film --plot`: the reflectance spectrum of one film, and the strip of reflected
//! colours against thickness (Newton's interference colours), as a PNG a person can read.

use std::path::Path;

use image::{Rgb, RgbImage};

use super::colour::{ColourModel, FilmColourer};
use super::font::{draw_text, text_width};
use super::optics::FilmStack;
use super::FilmError;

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

const W: u32 = 960;
const H: u32 = 640;
const BG: [u8; 3] = [255, 255, 255];
const INK: [u8; 3] = [20, 20, 20];
const GRID: [u8; 3] = [225, 225, 225];

struct Rect {
    x0: i64,
    y0: i64,
    x1: i64,
    y1: i64,
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(c));
    }
}

fn line(img: &mut RgbImage, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], thick: i64) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i64).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let x = (x0 + (x1 - x0) * t).round() as i64;
        let y = (y0 + (y1 - y0) * t).round() as i64;
        for d in 0..thick {
            put(img, x, y + d - thick / 2, c);
            put(img, x + d - thick / 2, y, c);
        }
    }
}

/// A round step giving about `n` ticks over `span`.
fn nice_step(span: f64, n: f64) -> f64 {
    let raw = span / n;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    mag * if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

fn srgb_encode(v: f64) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let e = if v <= 0.0031308 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0).round() as u8
}

/// Draws the figure.
pub fn render_plot(spec: &PlotSpec) -> Result<RgbImage, FilmError> {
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
    let mut img = RgbImage::from_pixel(W, H, Rgb(BG));
    let stack = spec.stack;
    let cos = spec.angle_deg.to_radians().cos();

    let title = format!(
        "THIN FILM N={:.3} IN {:.3}/{:.3}  D={:.0} NM  ANGLE={:.1} DEG",
        stack.film_ior, stack.outer_ior, stack.inner_ior, spec.thickness_nm, spec.angle_deg
    );
    draw_text(&mut img, 20, 12, &title, 2, INK);

    // Spectrum panel.
    let p = Rect {
        x0: 110,
        y0: 60,
        x1: W as i64 - 30,
        y1: 350,
    };
    let resp: Vec<_> = wl
        .iter()
        .map(|&l| stack.evaluate(spec.thickness_nm, cos, l))
        .collect();
    let ymax_data = resp
        .iter()
        .map(|r| r.rs.max(r.rp).max(r.r()))
        .fold(0.0f64, f64::max);
    let ystep = nice_step(ymax_data.max(1e-3), 5.0);
    let ymax = (ymax_data / ystep).ceil().max(1.0) * ystep;
    let (xmin, xmax) = (wl[0], wl[wl.len() - 1]);
    let px = |x: f64| p.x0 as f64 + (x - xmin) / (xmax - xmin) * (p.x1 - p.x0) as f64;
    let py = |y: f64| p.y1 as f64 - y / ymax * (p.y1 - p.y0) as f64;

    let xstep = nice_step(xmax - xmin, 8.0);
    let mut x = (xmin / xstep).ceil() * xstep;
    while x <= xmax + 1e-9 {
        line(
            &mut img,
            (px(x), p.y0 as f64),
            (px(x), p.y1 as f64),
            GRID,
            1,
        );
        line(
            &mut img,
            (px(x), p.y1 as f64),
            (px(x), p.y1 as f64 + 6.0),
            INK,
            1,
        );
        let s = label(x, xstep);
        draw_text(
            &mut img,
            px(x) as i64 - text_width(&s, 2) as i64 / 2,
            p.y1 + 12,
            &s,
            2,
            INK,
        );
        x += xstep;
    }
    let mut y = 0.0;
    while y <= ymax + 1e-12 {
        line(
            &mut img,
            (p.x0 as f64, py(y)),
            (p.x1 as f64, py(y)),
            GRID,
            1,
        );
        line(
            &mut img,
            (p.x0 as f64 - 6.0, py(y)),
            (p.x0 as f64, py(y)),
            INK,
            1,
        );
        let s = label(y, ystep);
        draw_text(
            &mut img,
            p.x0 - 12 - text_width(&s, 2) as i64,
            py(y) as i64 - 7,
            &s,
            2,
            INK,
        );
        y += ystep;
    }
    line(
        &mut img,
        (p.x0 as f64, p.y0 as f64),
        (p.x0 as f64, p.y1 as f64),
        INK,
        1,
    );
    line(
        &mut img,
        (p.x0 as f64, p.y1 as f64),
        (p.x1 as f64, p.y1 as f64),
        INK,
        1,
    );
    draw_text(
        &mut img,
        (p.x0 + p.x1) / 2 - 90,
        p.y1 + 34,
        "WAVELENGTH (NM)",
        2,
        INK,
    );
    draw_text(&mut img, 8, p.y0 - 26, "REFLECTANCE", 2, INK);

    type Series = (&'static str, [u8; 3], fn(&super::FilmResponse) -> f64);
    let series: [Series; 3] = [
        ("RS", [40, 90, 220], |r| r.rs),
        ("RP", [220, 60, 40], |r| r.rp),
        ("R", INK, |r| r.r()),
    ];
    for (k, (name, colour, f)) in series.iter().enumerate() {
        for i in 1..wl.len() {
            line(
                &mut img,
                (px(wl[i - 1]), py(f(&resp[i - 1]))),
                (px(wl[i]), py(f(&resp[i]))),
                *colour,
                if *name == "R" { 3 } else { 2 },
            );
        }
        let lx = p.x1 - 150 + k as i64 * 50;
        line(
            &mut img,
            (lx as f64, p.y0 as f64 - 14.0),
            (lx as f64 + 16.0, p.y0 as f64 - 14.0),
            *colour,
            3,
        );
        draw_text(&mut img, lx + 20, p.y0 - 21, name, 2, INK);
    }

    // Newton's colours: reflected colour against thickness at the same angle.
    let s = Rect {
        x0: p.x0,
        y0: 470,
        x1: p.x1,
        y1: 560,
    };
    let colourer = FilmColourer::new(spec.model, stack)?;
    let n = (s.x1 - s.x0) as usize;
    let colours: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            colourer
                .rgb((i as f64 + 0.5) / n as f64 * spec.strip_max_nm, cos)
                .r
        })
        .collect();
    let peak = colours
        .iter()
        .map(|c| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2])
        .fold(0.0f64, f64::max);
    // Films reflect a few per cent: expose so the brightest fringe is at Y ≈ 0.8.
    let exposure = if peak > 0.0 { 0.8 / peak } else { 1.0 };
    for (i, c) in colours.iter().enumerate() {
        let px8 = c.map(|v| srgb_encode(v * exposure));
        for yy in s.y0..s.y1 {
            put(&mut img, s.x0 + i as i64, yy, px8);
        }
    }
    let tstep = nice_step(spec.strip_max_nm, 8.0);
    let sx = |d: f64| s.x0 as f64 + d / spec.strip_max_nm * (s.x1 - s.x0) as f64;
    let mut d = 0.0;
    while d <= spec.strip_max_nm + 1e-9 {
        line(
            &mut img,
            (sx(d), s.y1 as f64),
            (sx(d), s.y1 as f64 + 6.0),
            INK,
            1,
        );
        let t = label(d, tstep);
        draw_text(
            &mut img,
            sx(d) as i64 - text_width(&t, 2) as i64 / 2,
            s.y1 + 12,
            &t,
            2,
            INK,
        );
        d += tstep;
    }
    if spec.thickness_nm <= spec.strip_max_nm {
        let mx = sx(spec.thickness_nm);
        for k in 0..8 {
            line(
                &mut img,
                (mx - k as f64, (s.y0 - 10 - k) as f64),
                (mx + k as f64, (s.y0 - 10 - k) as f64),
                INK,
                1,
            );
        }
    }
    let caption = format!(
        "REFLECTED COLOUR VS THICKNESS (NM), MODEL {}, EXPOSURE X{:.1}",
        spec.model.name().to_uppercase(),
        exposure
    );
    draw_text(&mut img, s.x0, s.y0 - 40, &caption, 2, INK);
    draw_text(
        &mut img,
        (s.x0 + s.x1) / 2 - 84,
        s.y1 + 34,
        "THICKNESS (NM)",
        2,
        INK,
    );
    Ok(img)
}

/// Renders and writes a PNG: to a temporary file beside `path`, then renamed, so a reader
/// never sees half a file.
pub fn write_plot(path: &Path, spec: &PlotSpec) -> Result<(), FilmError> {
    let img = render_plot(spec)?;
    let tmp = path.with_extension("png.tmp");
    let io = |e: &dyn std::fmt::Display| FilmError::PlotIo {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    img.save_with_format(&tmp, image::ImageFormat::Png)
        .map_err(|e| io(&e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(&e)
    })
}
