//! Six-face skyboxes (a cube of six images), resampled into the equirect image.
//!
//! Face lookup follows the standard cube-map table of OpenGL/Vulkan/D3D: take the direction's
//! major axis, divide the other two coordinates by its magnitude and map them from [−1, 1] to
//! [0, 1], with t = 0 at the *top* row of the face image:
//!
//! | face | file | s from | t from |
//! |------|------|--------|--------|
//! | +X | px | −z | −y |
//! | −X | nx | +z | −y |
//! | +Y | py | +x | +z |
//! | −Y | ny | +x | −z |
//! | +Z | pz | +x | −y |
//! | −Z | nz | −x | −y |
//!
//! That table is defined in a left-handed frame; our world is right-handed (+Y up, camera
//! along −Z), so the world direction is looked up as (x, y, −z). Hence `px` is seen looking
//! along world +X, `pz` straight ahead of the default camera (world −Z), `nz` behind it, and
//! no face appears mirrored — the same fix three.js makes with its `flipEnvMap`.

use super::load::{load_rgb, RgbImage};
use super::{coords, EnvError, Environment};
use glam::{Vec2, Vec3};
use std::path::Path;

/// Cube faces in the conventional order +X, −X, +Y, −Y, +Z, −Z.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CubeFace {
    PosX,
    NegX,
    PosY,
    NegY,
    PosZ,
    NegZ,
}

impl CubeFace {
    pub const ALL: [CubeFace; 6] = [
        CubeFace::PosX,
        CubeFace::NegX,
        CubeFace::PosY,
        CubeFace::NegY,
        CubeFace::PosZ,
        CubeFace::NegZ,
    ];

    /// The file stem of this face's image in a skybox folder.
    pub fn file_stem(self) -> &'static str {
        ["px", "nx", "py", "ny", "pz", "nz"][self as usize]
    }
}

/// The face a world direction hits and its (s, t) in [0, 1]², t = 0 at the face's top row.
pub fn face_uv(world: Vec3) -> (CubeFace, Vec2) {
    let r = Vec3::new(world.x, world.y, -world.z);
    let a = r.abs();
    let (face, sc, tc, ma) = if a.x >= a.y && a.x >= a.z {
        if r.x >= 0.0 {
            (CubeFace::PosX, -r.z, -r.y, a.x)
        } else {
            (CubeFace::NegX, r.z, -r.y, a.x)
        }
    } else if a.y >= a.z {
        if r.y >= 0.0 {
            (CubeFace::PosY, r.x, r.z, a.y)
        } else {
            (CubeFace::NegY, r.x, -r.z, a.y)
        }
    } else if r.z >= 0.0 {
        (CubeFace::PosZ, r.x, -r.y, a.z)
    } else {
        (CubeFace::NegZ, -r.x, -r.y, a.z)
    };
    let ma = ma.max(f32::MIN_POSITIVE);
    (
        face,
        Vec2::new(0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)),
    )
}

/// The (unnormalised) world direction through (s, t) of `face`; inverse of [`face_uv`].
pub fn face_uv_to_dir(face: CubeFace, st: Vec2) -> Vec3 {
    let (sc, tc) = (2.0 * st.x - 1.0, 2.0 * st.y - 1.0);
    let r = match face {
        CubeFace::PosX => Vec3::new(1.0, -tc, -sc),
        CubeFace::NegX => Vec3::new(-1.0, -tc, sc),
        CubeFace::PosY => Vec3::new(sc, 1.0, tc),
        CubeFace::NegY => Vec3::new(sc, -1.0, -tc),
        CubeFace::PosZ => Vec3::new(sc, -tc, 1.0),
        CubeFace::NegZ => Vec3::new(-sc, -tc, -1.0),
    };
    Vec3::new(r.x, r.y, -r.z)
}

/// Six square face images of one size, linear RGB.
#[derive(Debug, Clone)]
pub struct Skybox {
    size: usize,
    faces: Vec<Vec<Vec3>>,
}

impl Skybox {
    /// Faces in [`CubeFace::ALL`] order, each `size × size` texels row-major from the top.
    pub fn new(size: usize, faces: Vec<Vec<Vec3>>) -> Result<Self, EnvError> {
        if size == 0 || faces.len() != 6 || faces.iter().any(|f| f.len() != size * size) {
            return Err(EnvError::Invalid {
                reason: format!("a skybox needs 6 square faces of {size}×{size} texels"),
            });
        }
        Ok(Self { size, faces })
    }

    /// Loads `px, nx, py, ny, pz, nz` (.png/.jpg as sRGB, or .exr/.hdr) from `dir`.
    pub fn load(dir: &Path) -> Result<Self, EnvError> {
        if !dir.is_dir() {
            return Err(EnvError::Missing {
                path: dir.to_owned(),
            });
        }
        let mut faces = Vec::with_capacity(6);
        let mut size = None;
        for face in CubeFace::ALL {
            let stem = face.file_stem();
            let file = [
                "png", "jpg", "jpeg", "exr", "hdr", "PNG", "JPG", "JPEG", "EXR", "HDR",
            ]
            .iter()
            .map(|ext| dir.join(format!("{stem}.{ext}")))
            .find(|p| p.is_file())
            .ok_or_else(|| EnvError::MissingFace {
                dir: dir.to_owned(),
                face: stem.to_owned(),
            })?;
            let RgbImage {
                width,
                height,
                texels,
            } = load_rgb(&file)?;
            if width != height {
                return Err(EnvError::BadSkybox {
                    dir: dir.to_owned(),
                    reason: format!("face '{}' is {width}×{height}, not square", file.display()),
                });
            }
            match size {
                None => size = Some(width),
                Some(s) if s != width => {
                    return Err(EnvError::BadSkybox {
                        dir: dir.to_owned(),
                        reason: format!(
                            "face '{}' is {width}×{width} but the others are {s}×{s}",
                            file.display()
                        ),
                    })
                }
                Some(_) => {}
            }
            faces.push(texels);
        }
        Self::new(size.unwrap_or(0), faces)
    }

    pub fn size(&self) -> usize {
        self.size
    }

    /// Radiance toward world direction `dir`, bilinear within the face (clamped at its edges).
    pub fn lookup(&self, dir: Vec3) -> Vec3 {
        let (face, st) = face_uv(dir);
        let n = self.size as i64;
        let tex = &self.faces[face as usize];
        let x = st.x * n as f32 - 0.5;
        let y = st.y * n as f32 - 0.5;
        let (x0f, y0f) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0f).clamp(0.0, 1.0), (y - y0f).clamp(0.0, 1.0));
        let c = |v: i64| v.clamp(0, n - 1);
        let (x0, x1) = (c(x0f as i64), c(x0f as i64 + 1));
        let (y0, y1) = (c(y0f as i64), c(y0f as i64 + 1));
        let t = |x: i64, y: i64| tex[(y * n + x) as usize];
        let top = t(x0, y0) * (1.0 - fx) + t(x1, y0) * fx;
        let bottom = t(x0, y1) * (1.0 - fx) + t(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Resamples into an equirect image of about the faces' resolution at the equator
    /// (4 faces around), averaging 2×2 lookups per texel against aliasing.
    pub fn to_environment(&self) -> Result<Environment, EnvError> {
        let width = (4 * self.size).clamp(256, 2048);
        let height = width / 2;
        let mut texels = Vec::with_capacity(width * height);
        for j in 0..height {
            for i in 0..width {
                let mut acc = Vec3::ZERO;
                for (dx, dy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                    let uv = Vec2::new(
                        (i as f32 + dx) / width as f32,
                        (j as f32 + dy) / height as f32,
                    );
                    acc += self.lookup(coords::uv_to_dir(uv));
                }
                texels.push(acc * 0.25);
            }
        }
        Environment::from_equirect(width, height, texels)
    }
}

impl Environment {
    /// Loads a six-face skybox folder (see [`Skybox::load`]) and resamples it to equirect.
    pub fn load_skybox(dir: impl AsRef<Path>) -> Result<Self, EnvError> {
        let dir = dir.as_ref();
        Skybox::load(dir)?
            .to_environment()
            .map_err(|e| EnvError::BadSkybox {
                dir: dir.to_owned(),
                reason: e.to_string(),
            })
    }
}
