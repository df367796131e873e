//! What the window writes: the viewport as a PNG (the panel's button and F12), the
//! simulated mesh as OBJ or GLB (with its film, as `bubble simulate` exports it), and
//! an image sequence rendered in the background by `bubble render` (this executable)
//! with its progress. Files land beside the scene file, named for the scene, the time
//! and the step.

use super::diagnostics::Diagnostics;
use super::png;
use super::scene_state::SceneMirror;
use super::settings::Settings;
use super::viewport::Rgba;
use bubble_sim::io::{FilmFields, MeshIoError};
use bubble_sim::TriangleSoup;
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How often a running sequence's output folder is counted for the progress bar.
const SEQUENCE_POLL_S: f32 = 0.5;

/// A background `bubble render` run and where its frames land.
struct Sequence {
    child: std::process::Child,
    out: PathBuf,
    frames: u32,
    done: u32,
    checked: Instant,
}

#[derive(Default)]
pub(super) struct Exports {
    sequence: Option<Sequence>,
}

impl Exports {
    /// Saves the viewport's picture (`image` reads it back) as a PNG.
    pub(super) fn frame(
        &self,
        exr: bool,
        image: impl FnOnce() -> Option<Rgba>,
        s: &Settings,
        step: u64,
        diag: &mut Diagnostics,
    ) {
        if exr {
            diag.error = Some(
                "EXR export needs bubble_render::image_out, which is not available yet".into(),
            );
            return;
        }
        let Some((w, h, px)) = image() else {
            diag.error = Some("screenshot: nothing has been drawn yet".into());
            return;
        };
        let path = export_name(s, step, "png");
        match png::save_rgba(&path, w, h, &px) {
            Ok(()) => diag.status = format!("saved {}", path.display()),
            Err(e) => diag.error = Some(format!("{}: {e}", path.display())),
        }
    }

    /// Saves the simulated mesh as GLB (with its film) or OBJ.
    pub(super) fn mesh(
        &self,
        glb: bool,
        mesh: &SceneMirror,
        s: &Settings,
        step: u64,
        diag: &mut Diagnostics,
    ) {
        let path = export_name(s, step, if glb { "glb" } else { "obj" });
        match write_mesh(&path, mesh) {
            Ok(()) => diag.status = format!("saved {}", path.display()),
            Err(e) => diag.error = Some(e.to_string()),
        }
    }

    /// Runs `bubble render` (this executable) in the background on the current scene.
    pub(super) fn start_sequence(&mut self, s: &Settings, diag: &mut Diagnostics) {
        if self.sequence.is_some() {
            return;
        }
        let out = export_dir(s).join(format!(
            "sequence_{}",
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs())
        ));
        let exe = match std::env::current_exe() {
            Ok(e) => e,
            Err(e) => {
                diag.error = Some(format!("cannot find the bubble executable: {e}"));
                return;
            }
        };
        let mut cmd = std::process::Command::new(exe);
        cmd.arg("render");
        if let Some(sc) = &s.scene {
            cmd.arg(sc);
        }
        cmd.arg("--out")
            .arg(&out)
            .arg("--frames")
            .arg(s.sequence_frames.to_string())
            .arg("--spp")
            .arg(s.spp_target.to_string())
            .arg("--max-depth")
            .arg(s.max_depth.to_string())
            .arg(format!("--exposure={}", s.exposure))
            .arg("--env")
            .arg(&s.environment)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        match cmd.spawn() {
            Ok(child) => {
                diag.status = format!(
                    "rendering {} frames into {}",
                    s.sequence_frames,
                    out.display()
                );
                self.sequence = Some(Sequence {
                    child,
                    out,
                    frames: s.sequence_frames,
                    done: 0,
                    checked: Instant::now(),
                });
            }
            Err(e) => diag.error = Some(format!("could not start `bubble render`: {e}")),
        }
    }

    pub(super) fn cancel_sequence(&mut self, diag: &mut Diagnostics) {
        if let Some(mut seq) = self.sequence.take() {
            let _ = seq.child.kill();
            let _ = seq.child.wait();
            diag.status = "sequence render cancelled".into();
        }
    }

    /// Whether a sequence renders (the window keeps drawing to show its progress).
    pub(super) fn sequence_running(&self) -> bool {
        self.sequence.is_some()
    }

    /// The running sequence's progress for the panel, from the frames in its folder, and
    /// its outcome once `bubble render` exits.
    pub(super) fn poll_sequence(&mut self, diag: &mut Diagnostics) {
        let Some(seq) = &mut self.sequence else {
            diag.stats.sequence_progress = None;
            return;
        };
        if seq.checked.elapsed().as_secs_f32() > SEQUENCE_POLL_S {
            seq.checked = Instant::now();
            seq.done = std::fs::read_dir(&seq.out)
                .map(|d| {
                    d.filter_map(|e| e.ok())
                        .filter(|e| e.file_name().to_string_lossy().starts_with("frame_"))
                        .count() as u32
                })
                .unwrap_or(0);
        }
        diag.stats.sequence_progress = Some(seq.done as f32 / seq.frames.max(1) as f32);
        if let Ok(Some(status)) = seq.child.try_wait() {
            if status.success() {
                diag.status = format!("sequence written to {}", seq.out.display());
            } else {
                diag.error = Some(format!("`bubble render` failed ({status}); see its log"));
            }
            self.sequence = None;
        }
    }
}

/// Writes what the window shows to `path` (.glb or .obj): a GLB carries the film as
/// `bubble simulate --export-format glb` writes it ([`bubble_sim::io::save_film_glb`]:
/// each vertex's thickness and its bubble's refractive index, the panel's for every
/// film once it was moved), opening holes included.
pub(super) fn write_mesh(path: &Path, mesh: &SceneMirror) -> Result<(), MeshIoError> {
    let soup = TriangleSoup::new(
        mesh.positions
            .iter()
            .map(|p| p.as_dvec3())
            .collect::<Vec<DVec3>>(),
        mesh.triangles.to_vec(),
    );
    if bubble_sim::io::extension_lower(path) != "glb" {
        return bubble_sim::io::save_obj(path, &soup, None);
    }
    let ior = mesh.shaded_ior_by_film();
    let film = FilmFields {
        thickness_nm: &mesh.thickness,
        film_of_vertex: &mesh.films.of_vertex,
        ior: &ior,
    };
    // A foam's sheets by region pair, as `bubble simulate` writes them, while every
    // face has its pair (an opening hole's faces have none: one plain mesh then).
    let labels = mesh
        .labels
        .as_deref()
        .filter(|l| l.labels.len() == soup.triangles.len());
    bubble_sim::io::save_film_glb(path, &soup, labels, None, &film)
}

/// Where exports go: beside the scene file, else the working directory.
pub(super) fn export_dir(s: &Settings) -> PathBuf {
    match s.scene.as_deref() {
        Some(p) if Path::new(p).is_file() => Path::new(p)
            .parent()
            .map(Path::to_path_buf)
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or_else(|| PathBuf::from(".")),
        _ => PathBuf::from("."),
    }
}

/// `<scene stem>_<unix seconds>_step<step>.<ext>` in [`export_dir`].
fn export_name(s: &Settings, step: u64, ext: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let stem = s
        .scene
        .as_deref()
        .and_then(|p| Path::new(p).file_stem())
        .and_then(|s| s.to_str())
        .map(|s| s.replace(':', "_"))
        .unwrap_or_else(|| "bubble".into());
    export_dir(s).join(format!("{stem}_{secs}_step{step}.{ext}"))
}
