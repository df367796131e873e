//! `bubble`: simulate, remesh, render and view soap bubbles.

mod cmd;
mod progress;
mod window;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "bubble",
    version,
    about = "Soap-bubble simulator and thin-film path tracer",
    long_about = "Soap-bubble simulator and thin-film path tracer.\n\nWith no subcommand, opens the interactive window."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a bubble and render an image sequence (the main job).
    Render(cmd::render::RenderArgs),
    /// Run the soap-film simulation, writing stats and mesh exports.
    Simulate(cmd::simulate::SimulateArgs),
    /// Isotropically remesh a mesh file.
    Remesh(cmd::remesh::RemeshArgs),
    /// Thin-film reflectance, transmittance and colour.
    Film(cmd::film::FilmArgs),
    /// Open the interactive window.
    View(cmd::view::ViewArgs),
    /// Check a foam or bubble file: invariants, Plateau angles, intersections.
    Check(cmd::check::CheckArgs),
}

fn main() -> ExitCode {
    // The Vulkan loader reports its driver search through wgpu's debug messenger at error
    // level; with no driver installed that would bury the one-line "no GPU adapter" error
    // under loader chatter. `RUST_LOG` still shows it.
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("warn,wgpu_hal::vulkan::instance=off"),
    )
    .init();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            // Clap's first line names the problem; the usage block that follows is noise
            // in a batch log, and `--help` is always there.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("error: bad arguments");
            eprintln!("{first} (see `bubble --help`)");
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Some(Command::Render(a)) => cmd::render::run(&a),
        Some(Command::Simulate(a)) => cmd::simulate::run(&a),
        Some(Command::Remesh(a)) => cmd::remesh::run(&a),
        Some(Command::Film(a)) => cmd::film::run(&a),
        Some(Command::View(a)) => cmd::view::run(&a),
        Some(Command::Check(a)) => cmd::check::run(&a),
        None => cmd::view::run(&cmd::view::ViewArgs::default()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the context chain joined, never a backtrace or a panic.
            eprintln!("error: {}", format!("{e:#}").replace('\n', " "));
            ExitCode::FAILURE
        }
    }
}
