//! A simulation as one USD layer (`.usda`): a `Mesh` whose points, faces, normals and
//! film thickness are time-sampled, one sample per exported frame.
//!
//! USD is what Houdini, Blender and Omniverse exchange animated meshes through, and it
//! allows what a remeshed film needs and a glTF morph target cannot express: the
//! topology (`faceVertexCounts`, `faceVertexIndices`) changes from sample to sample.
//!
//! Layout (checked with `usd-core` in the app's `cli_usd` test):
//! - the layer's `upAxis` is Y and `metersPerUnit` 1, as in Bubble's world and in its
//!   glTF exports; time codes run 1, 2, … in export order at 24 per second, and the
//!   simulated time and step of each sample are the custom attributes `bubble:time`
//!   and `bubble:step`;
//! - `/bubble/film` is the mesh; its film thickness is `primvars:thickness` (nm,
//!   vertex interpolation), the name the Blender add-on and the glTF `_THICKNESS`
//!   attribute share, and the refractive index of each vertex's bubble
//!   `primvars:film_ior` (vertex interpolation, as glTF's `_FILM_IOR`: each bubble
//!   its own);
//! - a single film has area-weighted vertex normals; a foam has face-varying normals,
//!   one per sheet at each Plateau-border vertex (a vertex normal would smear the
//!   crease), and `primvars:bubble:regions`, the region pair `[a, b]` of every face
//!   (uniform interpolation; normals point from `a` into `b`, as in HGF's labels).
//!
//! Frames are streamed: each time-sampled attribute collects its samples in a hidden
//! file beside the target, and [`UsdSequence::finish`] joins them into the layer
//! through the crate's write-then-rename, so a long run holds one frame in memory and
//! a failed or interrupted one leaves no `.usda` behind.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;

use super::MeshIoError;

/// Time codes per second of the layer (the frame rate a DCC tool plays it at).
pub const TIME_CODES_PER_SECOND: u32 = 24;

/// One exported state of the film.
#[derive(Clone, Copy, Debug)]
pub struct UsdFrame<'a> {
    pub positions: &'a [DVec3],
    pub triangles: &'a [[u32; 3]],
    /// Per vertex, nanometres.
    pub thickness_nm: &'a [f64],
    /// Per vertex, the refractive index of its bubble's film.
    pub film_ior: &'a [f32],
    /// Per face, for a foam (the sequence was created with `foam = true`).
    pub labels: Option<&'a [[u32; 2]]>,
    /// Simulated seconds.
    pub time: f64,
    pub step: u64,
}

/// The time-sampled attributes, in the order the layer lists them.
#[derive(Clone, Copy)]
enum Part {
    Extent,
    Counts,
    Indices,
    Points,
    Normals,
    Thickness,
    FilmIor,
    Regions,
    Time,
    Step,
}

impl Part {
    const ALL: [Part; 10] = [
        Part::Extent,
        Part::Counts,
        Part::Indices,
        Part::Points,
        Part::Normals,
        Part::Thickness,
        Part::FilmIor,
        Part::Regions,
        Part::Time,
        Part::Step,
    ];

    /// The attribute's declaration (with its metadata) and the name its
    /// `.timeSamples` are written under.
    fn declaration(self, foam: bool) -> (&'static str, &'static str) {
        match self {
            Part::Extent => ("float3[] extent", "float3[] extent"),
            Part::Counts => ("int[] faceVertexCounts", "int[] faceVertexCounts"),
            Part::Indices => ("int[] faceVertexIndices", "int[] faceVertexIndices"),
            Part::Points => ("point3f[] points", "point3f[] points"),
            Part::Normals if foam => (
                "normal3f[] normals (\n            interpolation = \"faceVarying\"\n        )",
                "normal3f[] normals",
            ),
            Part::Normals => (
                "normal3f[] normals (\n            interpolation = \"vertex\"\n        )",
                "normal3f[] normals",
            ),
            Part::Thickness => (
                "float[] primvars:thickness (\n            interpolation = \"vertex\"\n            doc = \"soap-film thickness in nanometres\"\n        )",
                "float[] primvars:thickness",
            ),
            Part::FilmIor => (
                "float[] primvars:film_ior (\n            interpolation = \"vertex\"\n            doc = \"refractive index of the film of the vertex's bubble\"\n        )",
                "float[] primvars:film_ior",
            ),
            Part::Regions => (
                "int2[] primvars:bubble:regions (\n            interpolation = \"uniform\"\n            doc = \"per face: the regions [a, b] on its sides, normal from a into b; 0 is the air\"\n        )",
                "int2[] primvars:bubble:regions",
            ),
            Part::Time => (
                "custom double bubble:time (\n            doc = \"simulated seconds\"\n        )",
                "custom double bubble:time",
            ),
            Part::Step => ("custom int bubble:step", "custom int bubble:step"),
        }
    }
}

struct Sink {
    path: PathBuf,
    out: BufWriter<File>,
}

/// A `.usda` being written frame by frame; see the module docs for its layout.
pub struct UsdSequence {
    path: PathBuf,
    foam: bool,
    frames: u32,
    sinks: Vec<Sink>,
    /// Reused per frame.
    line: String,
}

impl UsdSequence {
    /// Starts a sequence that [`finish`](Self::finish) writes to `path`. `foam`
    /// chooses face-varying normals and the region primvar; every frame must then
    /// carry labels.
    pub fn create(path: &Path, foam: bool) -> Result<Self, MeshIoError> {
        let mut sinks = Vec::new();
        for (k, part) in Part::ALL.iter().enumerate() {
            if matches!(part, Part::Regions) && !foam {
                continue;
            }
            let tmp = super::atomic::temp_path(&path.with_extension(format!("usda.{k}")));
            let file = File::options()
                .write(true)
                .create_new(true)
                .open(&tmp)
                .map_err(|e| MeshIoError::io(path, e))?;
            sinks.push(Sink {
                path: tmp,
                out: BufWriter::new(file),
            });
        }
        Ok(Self {
            path: path.to_path_buf(),
            foam,
            frames: 0,
            sinks,
            line: String::new(),
        })
    }

    /// The layer [`finish`](Self::finish) writes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Samples written so far.
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// Appends one frame as the next time code.
    pub fn push(&mut self, frame: &UsdFrame) -> Result<(), MeshIoError> {
        let invalid = |detail: String| MeshIoError::InvalidOutput {
            path: self.path.clone(),
            detail,
        };
        let n = frame.positions.len();
        if frame.thickness_nm.len() != n {
            return Err(invalid(format!(
                "{} thickness values for {n} vertices",
                frame.thickness_nm.len()
            )));
        }
        if frame.film_ior.len() != n {
            return Err(invalid(format!(
                "{} film indices for {n} vertices",
                frame.film_ior.len()
            )));
        }
        if let Some(t) = frame.triangles.iter().flatten().find(|&&v| v as usize >= n) {
            return Err(invalid(format!("face index {t} past {n} vertices")));
        }
        if let Some(i) = frame.positions.iter().position(|p| !p.is_finite()) {
            return Err(invalid(format!("vertex {i} is not finite")));
        }
        let labels = match (self.foam, frame.labels) {
            (true, Some(l)) if l.len() == frame.triangles.len() => Some(l),
            (true, Some(l)) => {
                return Err(invalid(format!(
                    "{} label pairs for {} faces",
                    l.len(),
                    frame.triangles.len()
                )))
            }
            (true, None) => return Err(invalid("a foam frame without labels".into())),
            (false, _) => None,
        };
        self.frames += 1;
        let code = self.frames;
        let normals = match labels {
            Some(l) => sheet_normals(frame.positions, frame.triangles, l),
            None => vertex_normals(frame.positions, frame.triangles),
        };
        let mut sink = 0;
        for part in Part::ALL {
            if matches!(part, Part::Regions) && labels.is_none() {
                continue;
            }
            let line = &mut self.line;
            line.clear();
            let _ = write!(line, "            {code}: ");
            match part {
                Part::Extent => {
                    let (lo, hi) = frame.positions.iter().fold(
                        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
                    );
                    let (lo, hi) = if n == 0 {
                        (DVec3::ZERO, DVec3::ZERO)
                    } else {
                        (lo, hi)
                    };
                    line.push('[');
                    vec3(line, lo);
                    line.push_str(", ");
                    vec3(line, hi);
                    line.push(']');
                }
                Part::Counts => list(line, frame.triangles, |s, _| s.push('3')),
                Part::Indices => list(line, frame.triangles, |s, t| {
                    let _ = write!(s, "{}, {}, {}", t[0], t[1], t[2]);
                }),
                Part::Points => list(line, frame.positions, |s, p| vec3(s, *p)),
                Part::Normals => list(line, &normals, |s, p| vec3(s, *p)),
                Part::Thickness => list(line, frame.thickness_nm, |s, h| {
                    let _ = write!(s, "{}", *h as f32);
                }),
                Part::FilmIor => list(line, frame.film_ior, |s, n| {
                    let _ = write!(s, "{n}");
                }),
                Part::Regions => list(line, labels.unwrap_or(&[]), |s, l| {
                    let _ = write!(s, "({}, {})", l[0], l[1]);
                }),
                Part::Time => {
                    let _ = write!(line, "{:?}", frame.time);
                }
                Part::Step => {
                    let _ = write!(line, "{}", frame.step);
                }
            }
            line.push_str(",\n");
            let s = &mut self.sinks[sink];
            s.out
                .write_all(line.as_bytes())
                .map_err(|e| MeshIoError::io(&self.path, e))?;
            sink += 1;
        }
        Ok(())
    }

    /// Joins the samples into the `.usda` (atomically) and removes the parts. A
    /// sequence without frames is an error: there would be no mesh to show.
    pub fn finish(mut self) -> Result<PathBuf, MeshIoError> {
        if self.frames == 0 {
            return Err(MeshIoError::InvalidOutput {
                path: self.path.clone(),
                detail: "no frames to write".into(),
            });
        }
        for s in &mut self.sinks {
            s.out.flush().map_err(|e| MeshIoError::io(&self.path, e))?;
        }
        let path = self.path.clone();
        let header = format!(
            "#usda 1.0\n(\n    defaultPrim = \"bubble\"\n    doc = \"Bubble soap-film simulation\"\n    metersPerUnit = 1\n    upAxis = \"Y\"\n    startTimeCode = 1\n    endTimeCode = {}\n    timeCodesPerSecond = {TIME_CODES_PER_SECOND}\n    framesPerSecond = {TIME_CODES_PER_SECOND}\n)\n\ndef Xform \"bubble\" (\n    kind = \"component\"\n)\n{{\n    def Mesh \"film\"\n    {{\n        uniform token orientation = \"rightHanded\"\n        uniform token subdivisionScheme = \"none\"\n        uniform bool doubleSided = 1\n",
            self.frames
        );
        let foam = self.foam;
        let parts: Vec<(Part, PathBuf)> = Part::ALL
            .iter()
            .filter(|p| foam || !matches!(p, Part::Regions))
            .copied()
            .zip(self.sinks.iter().map(|s| s.path.clone()))
            .collect();
        super::atomic::write_via(&path, |tmp| -> std::io::Result<()> {
            let mut out = BufWriter::new(File::options().write(true).create_new(true).open(tmp)?);
            out.write_all(header.as_bytes())?;
            for (part, part_path) in &parts {
                let (decl, name) = part.declaration(foam);
                write!(out, "\n        {decl}\n        {name}.timeSamples = {{\n")?;
                std::io::copy(&mut File::open(part_path)?, &mut out)?;
                out.write_all(b"        }\n")?;
            }
            out.write_all(b"    }\n}\n")?;
            out.into_inner().map_err(|e| e.into_error())?.sync_all()
        })
        .map_err(|e| match e {
            super::atomic::AtomicWriteError::Io(e) | super::atomic::AtomicWriteError::Write(e) => {
                MeshIoError::io(&path, e)
            }
        })?;
        Ok(path)
    }
}

impl Drop for UsdSequence {
    fn drop(&mut self) {
        for s in &self.sinks {
            let _ = std::fs::remove_file(&s.path);
        }
    }
}

fn vec3(s: &mut String, v: DVec3) {
    let v = v.as_vec3();
    let _ = write!(s, "({}, {}, {})", v.x, v.y, v.z);
}

fn list<T>(s: &mut String, items: &[T], mut each: impl FnMut(&mut String, &T)) {
    s.push('[');
    for (i, item) in items.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        each(s, item);
    }
    s.push(']');
}

fn unit(n: DVec3) -> DVec3 {
    n.try_normalize().unwrap_or(DVec3::Y)
}

/// Area-weighted vertex normals (the soup's right-hand rule).
fn vertex_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut n = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let f = (b - a).cross(c - a);
        for &v in t {
            n[v as usize] += f;
        }
    }
    n.into_iter().map(unit).collect()
}

/// Face-varying normals: at each corner, the area-weighted normal of the faces
/// around its vertex that separate the same regions (the corner's sheet).
fn sheet_normals(positions: &[DVec3], triangles: &[[u32; 3]], labels: &[[u32; 2]]) -> Vec<DVec3> {
    let mut sums: std::collections::HashMap<(u32, [u32; 2]), DVec3> =
        std::collections::HashMap::with_capacity(positions.len() * 5 / 4);
    for (t, l) in triangles.iter().zip(labels) {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let f = (b - a).cross(c - a);
        for &v in t {
            *sums.entry((v, *l)).or_default() += f;
        }
    }
    triangles
        .iter()
        .zip(labels)
        .flat_map(|(t, l)| t.map(|v| unit(sums[&(v, *l)])))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foam::shapes::{double_bubble, double_edge};

    /// Every test film's index, sliced to its vertices.
    static WATER: [f32; 1 << 14] = [1.33; 1 << 14];

    fn frame_of<'a>(
        soup: &'a crate::TriangleSoup,
        h: &'a [f64],
        labels: Option<&'a [[u32; 2]]>,
        step: u64,
    ) -> UsdFrame<'a> {
        UsdFrame {
            positions: &soup.positions,
            triangles: &soup.triangles,
            thickness_nm: h,
            film_ior: &WATER[..soup.positions.len()],
            labels,
            time: step as f64 * 0.01,
            step,
        }
    }

    #[test]
    fn writes_time_samples_per_frame_and_cleans_up() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.usda");
        let a = crate::shapes::icosphere(1);
        let b = crate::shapes::icosphere(2);
        let (ha, hb) = (
            vec![500.0; a.positions.len()],
            vec![250.0; b.positions.len()],
        );
        let mut seq = UsdSequence::create(&path, false).unwrap();
        seq.push(&frame_of(&a, &ha, None, 10)).unwrap();
        seq.push(&frame_of(&b, &hb, None, 20)).unwrap();
        assert!(!path.exists(), "nothing visible before finish");
        seq.finish().unwrap();
        let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(files.len(), 1, "the parts are gone");
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("#usda 1.0\n"));
        assert!(text.contains("endTimeCode = 2\n"));
        // Two samples per attribute, the second with the finer sphere's topology.
        let indices = text.split("faceVertexIndices.timeSamples").nth(1).unwrap();
        let second = indices.lines().nth(2).unwrap();
        assert!(second.trim_start().starts_with("2: ["));
        assert_eq!(second.matches(", ").count() + 1, 3 * b.triangles.len());
        assert!(
            text.contains("            2: 20,\n"),
            "the step of sample 2"
        );
        assert!(text.contains("interpolation = \"vertex\""));
        assert!(!text.contains("bubble:regions"));
        // The film index per vertex, as written.
        let ior = text.split("film_ior.timeSamples").nth(1).unwrap();
        let first = ior.lines().nth(1).unwrap();
        assert_eq!(first.matches("1.33").count(), a.positions.len(), "{first}");
        // Unit normals pointing outward on a sphere about the origin.
        let normals = text.split("normals.timeSamples").nth(1).unwrap();
        let first = normals.lines().nth(1).unwrap();
        let nums: Vec<f64> = first
            .split(['[', ']', '(', ')', ','])
            .filter_map(|x| x.trim().parse().ok())
            .collect();
        assert_eq!(nums.len(), 3 * a.positions.len());
        for (k, p) in a.positions.iter().enumerate() {
            let n = DVec3::new(nums[3 * k], nums[3 * k + 1], nums[3 * k + 2]);
            assert!((n.length() - 1.0).abs() < 1e-5 && n.dot(*p) > 0.9 * p.length());
        }
    }

    #[test]
    fn a_foam_has_per_sheet_normals_and_region_pairs() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("foam.usda");
        let foam = double_bubble(1.0, 2.0, double_edge(1.0, 2.0));
        let h = vec![400.0; foam.soup.positions.len()];
        let mut seq = UsdSequence::create(&path, true).unwrap();
        // A foam frame must carry labels.
        assert!(seq.push(&frame_of(&foam.soup, &h, None, 1)).is_err());
        seq.push(&frame_of(&foam.soup, &h, Some(&foam.labels), 1))
            .unwrap();
        seq.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("interpolation = \"faceVarying\""));
        let regions = text.split("bubble:regions.timeSamples").nth(1).unwrap();
        let first = regions.lines().nth(1).unwrap();
        assert_eq!(first.matches('(').count(), foam.labels.len());
        assert!(first.contains("(1, 2)") && first.contains("(2, 0)"));
        // Three corners per face, each a unit normal; at a border vertex the three
        // sheets give three different normals.
        let normals = text.split("normals.timeSamples").nth(1).unwrap();
        let first = normals.lines().nth(1).unwrap();
        assert_eq!(first.matches('(').count(), 3 * foam.soup.triangles.len());
        let n = sheet_normals(&foam.soup.positions, &foam.soup.triangles, &foam.labels);
        let mut at_border: std::collections::HashMap<u32, Vec<DVec3>> = Default::default();
        for (f, t) in foam.soup.triangles.iter().enumerate() {
            for k in 0..3 {
                let e = at_border.entry(t[k]).or_default();
                if !e.iter().any(|m| m.distance(n[3 * f + k]) < 1e-9) {
                    e.push(n[3 * f + k]);
                }
            }
        }
        let borders = at_border.values().filter(|v| v.len() == 3).count();
        assert!(
            borders > 10,
            "{borders} border vertices with three sheet normals"
        );
        assert!(at_border.values().all(|v| v.len() <= 3));
    }

    #[test]
    fn bad_frames_are_errors_and_an_empty_sequence_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.usda");
        let a = crate::shapes::icosphere(1);
        let mut seq = UsdSequence::create(&path, false).unwrap();
        let short = vec![1.0; 3];
        let e = seq
            .push(&frame_of(&a, &short, None, 0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("thickness") && !e.contains('\n'), "{e}");
        assert!(seq.finish().is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
