//! Scene files for every front end (the `bubble` CLI and window, the Python package):
//! a TOML scene or a mesh or built-in name (`scene`), the meshes, bubbles, foams, wires
//! and props it places (`world`), the simulation run it starts (`scene_run`), and its
//! frames path-traced (`frames`).
//! Depends on the simulation and the renderer's scene types, never on a window.

pub mod frames;
pub mod scene;
pub mod scene_run;
pub mod world;

pub use scene::Scene;
