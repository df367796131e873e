//! One module per subcommand; each exposes its clap `Args` and a `run`.

pub mod args;
pub mod check;
pub mod film;
pub mod remesh;
pub mod render;
pub mod simulate;
pub mod view;
