//! `bubble film`: the thin-film model from the command line — spectra as CSV/JSON, the
//! reflected colour, and a plot of the spectrum and Newton's colours.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use bubble_render::film::plot::{write_plot, PlotSpec};
use bubble_render::film::{ColourModel, FilmColourer, FilmStack};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FilmFormat {
    Csv,
    Json,
}

/// Thin-film reflectance, transmittance and colour.
///
/// With wavelengths (the default is --spectrum 380:780:5) prints
/// `wavelength_nm,Rs,Rp,Ts,Tp,R,T`; with --rgb prints the linear sRGB of the reflected
/// D65 light (`r_linear,g_linear,b_linear`, perfect reflector at Y = 1) under --model.
#[derive(clap::Args, Debug, Clone)]
pub struct FilmArgs {
    /// Film refractive index.
    #[arg(long, default_value_t = 1.33, allow_negative_numbers = true)]
    pub ior: f64,
    /// Film thickness in nm.
    #[arg(
        long = "thickness-nm",
        default_value_t = 500.0,
        allow_negative_numbers = true
    )]
    pub thickness_nm: f64,
    /// Angle of incidence in the outer medium, degrees from the normal (0..=90).
    #[arg(
        long = "angle-deg",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub angle_deg: f64,
    /// Refractive index of the medium the light comes from.
    #[arg(
        long = "outer-ior",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub outer_ior: f64,
    /// Refractive index beyond the film (default: the outer index, as for a bubble).
    #[arg(long = "inner-ior", allow_negative_numbers = true)]
    pub inner_ior: Option<f64>,
    /// A single vacuum wavelength in nm.
    #[arg(
        long = "wavelength-nm",
        conflicts_with = "spectrum",
        allow_negative_numbers = true
    )]
    pub wavelength_nm: Option<f64>,
    /// Wavelengths START:END:STEP in nm.
    #[arg(long)]
    pub spectrum: Option<String>,
    /// Print the reflected colour instead of the spectrum.
    #[arg(long)]
    pub rgb: bool,
    /// Colour model for --rgb and the plot: lut (default), rgb3 or spectral.
    #[arg(long, default_value = "lut", value_parser = parse_model)]
    pub model: ColourModel,
    /// Output format.
    #[arg(long, value_enum, default_value_t = FilmFormat::Csv)]
    pub format: FilmFormat,
    /// Also draw the spectrum and the colour-vs-thickness strip to this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

fn parse_model(s: &str) -> std::result::Result<ColourModel, String> {
    s.parse::<ColourModel>().map_err(|e| e.to_string())
}

/// START:END:STEP → the wavelengths, END included when the steps land on it.
pub fn parse_spectrum(s: &str) -> Result<Vec<f64>> {
    let parts: Vec<&str> = s.split(':').collect();
    let [a, b, c] = parts[..] else {
        bail!("--spectrum '{s}': expected START:END:STEP in nm, e.g. 380:780:5");
    };
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .with_context(|| format!("--spectrum '{s}': '{t}' is not a number"))
    };
    let (start, end, step) = (num(a)?, num(b)?, num(c)?);
    if !(start > 0.0 && end >= start && step > 0.0 && end.is_finite()) {
        bail!("--spectrum '{s}': needs 0 < START ≤ END and STEP > 0");
    }
    let n = ((end - start) / step + 1e-9).floor() as usize + 1;
    if n > 1_000_000 {
        bail!("--spectrum '{s}': {n} wavelengths is too many");
    }
    Ok((0..n).map(|i| start + step * i as f64).collect())
}

fn check(args: &FilmArgs) -> Result<FilmStack> {
    let stack = FilmStack::new(
        args.outer_ior,
        args.ior,
        args.inner_ior.unwrap_or(args.outer_ior),
    )?;
    if !(args.thickness_nm.is_finite() && args.thickness_nm >= 0.0) {
        bail!("--thickness-nm {}: must be ≥ 0", args.thickness_nm);
    }
    if !(0.0..=90.0).contains(&args.angle_deg) {
        bail!("--angle-deg {}: must be between 0 and 90", args.angle_deg);
    }
    if let Some(w) = args.wavelength_nm {
        if !(w.is_finite() && w > 0.0) {
            bail!("--wavelength-nm {w}: must be positive");
        }
    }
    Ok(stack)
}

/// The text `bubble film` prints.
pub fn render_output(args: &FilmArgs) -> Result<String> {
    let stack = check(args)?;
    let cos = args.angle_deg.to_radians().cos();
    let mut out = String::new();
    if args.rgb {
        let rgb = FilmColourer::new(args.model, stack)?
            .rgb_rec709(args.thickness_nm, cos)
            .r;
        match args.format {
            FilmFormat::Csv => {
                out.push_str("r_linear,g_linear,b_linear\n");
                out.push_str(&format!("{:.7},{:.7},{:.7}\n", rgb[0], rgb[1], rgb[2]));
            }
            FilmFormat::Json => {
                let v = serde_json::json!({
                    "model": args.model.name(),
                    "r_linear": rgb[0], "g_linear": rgb[1], "b_linear": rgb[2],
                });
                out.push_str(&serde_json::to_string_pretty(&v)?);
                out.push('\n');
            }
        }
        return Ok(out);
    }
    let wavelengths = wavelengths(args)?;
    let rows: Vec<_> = wavelengths
        .iter()
        .map(|&l| (l, stack.evaluate(args.thickness_nm, cos, l)))
        .collect();
    match args.format {
        FilmFormat::Csv => {
            out.push_str("wavelength_nm,Rs,Rp,Ts,Tp,R,T\n");
            for (l, r) in &rows {
                out.push_str(&format!(
                    "{l},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9}\n",
                    r.rs,
                    r.rp,
                    r.ts,
                    r.tp,
                    r.r(),
                    r.t()
                ));
            }
        }
        FilmFormat::Json => {
            let v: Vec<_> = rows
                .iter()
                .map(|(l, r)| {
                    serde_json::json!({
                        "wavelength_nm": l, "Rs": r.rs, "Rp": r.rp, "Ts": r.ts, "Tp": r.tp,
                        "R": r.r(), "T": r.t(),
                    })
                })
                .collect();
            out.push_str(&serde_json::to_string_pretty(&v)?);
            out.push('\n');
        }
    }
    Ok(out)
}

fn wavelengths(args: &FilmArgs) -> Result<Vec<f64>> {
    Ok(match (&args.wavelength_nm, &args.spectrum) {
        (Some(w), _) => vec![*w],
        (None, Some(s)) => parse_spectrum(s)?,
        (None, None) => parse_spectrum("380:780:5")?,
    })
}

pub fn run(args: &FilmArgs) -> Result<()> {
    let text = render_output(args)?;
    std::io::stdout().lock().write_all(text.as_bytes())?;
    if let Some(path) = &args.plot {
        let stack = check(args)?;
        let mut wl = wavelengths(args)?;
        if wl.len() < 2 {
            wl = parse_spectrum("380:780:5")?;
        }
        let spec = PlotSpec {
            stack,
            thickness_nm: args.thickness_nm,
            angle_deg: args.angle_deg,
            model: args.model,
            wavelengths_nm: wl,
            strip_max_nm: 2000f64.max(args.thickness_nm),
        };
        write_plot(path, &spec)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        film: FilmArgs,
    }

    fn parse(args: &[&str]) -> FilmArgs {
        Cli::try_parse_from(std::iter::once("film").chain(args.iter().copied()))
            .unwrap()
            .film
    }

    #[test]
    fn film_cli_prints_the_spectrum() {
        let out =
            render_output(&parse(&["--thickness-nm", "0", "--spectrum", "400:500:50"])).unwrap();
        let lines: Vec<_> = out.lines().collect();
        assert_eq!(lines[0], "wavelength_nm,Rs,Rp,Ts,Tp,R,T");
        assert_eq!(lines.len(), 4);
        assert!(lines[1].starts_with("400,0.000000000,0.000000000,1.000000000"));
    }

    #[test]
    fn film_cli_rgb_matches_the_reference_row() {
        // film_colour_shared.csv: 1.33, 25 nm, 0° → 0.0082748, 0.0115739, 0.0169464.
        let out = render_output(&parse(&[
            "--thickness-nm",
            "25",
            "--rgb",
            "--model",
            "spectral",
        ]))
        .unwrap();
        let v: Vec<f64> = out
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect();
        for (g, w) in v.iter().zip([0.0082748, 0.0115739, 0.0169464]) {
            assert!((g - w).abs() < 1e-3, "{out}");
        }
        let json = render_output(&parse(&[
            "--thickness-nm",
            "25",
            "--rgb",
            "--format",
            "json",
        ]))
        .unwrap();
        let j: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert!((j["r_linear"].as_f64().unwrap() - 0.0082748).abs() < 1e-3);
    }

    #[test]
    fn film_cli_rejects_bad_input() {
        assert!(render_output(&parse(&["--ior", "-1"])).is_err());
        assert!(render_output(&parse(&["--angle-deg", "120"])).is_err());
        assert!(render_output(&parse(&["--spectrum", "700:400:5"])).is_err());
        assert!(render_output(&parse(&["--spectrum", "abc"])).is_err());
        assert!(Cli::try_parse_from(["film", "--model", "rgb9"]).is_err());
    }
}
