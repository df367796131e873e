//! `bubble._native`: the Rust half of the `bubble` Python package (python/bubble wraps
//! it). Everything here is a thin layer over the library crates, the same code the CLI
//! runs, so a script and `bubble simulate`/`bubble render` give the same numbers and
//! pixels; errors carry the CLI's one-line messages as `bubble.BubbleError`.
//!
//! Arrays: inputs are read in place from any contiguous numpy array of the right dtype
//! (others are converted once by numpy); outputs are fresh numpy arrays filled by one
//! copy, since the simulation's own buffers move and change size when it remeshes.

use bubble_render::env::load_rgb;
use bubble_render::film::FilmStack;
use bubble_render::tracer::Backend;
use bubble_scene::frames::FrameRenderer;
use bubble_scene::scene::Scene as SceneFile;
use bubble_sim::run::SimRun;
use bubble_sim::TriangleSoup;
use glam::DVec3;
use numpy::ndarray::Array;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use rayon::prelude::*;
use std::path::Path;

create_exception!(
    _native,
    BubbleError,
    PyException,
    "A Bubble error: the one-line message the CLI prints."
);

/// The CLI's one-line form of an error chain.
fn err(e: impl Into<anyhow::Error>) -> PyErr {
    let e: anyhow::Error = e.into();
    BubbleError::new_err(format!("{e:#}").replace('\n', " "))
}

/// `flat` as a numpy array of rows of `cols`.
fn matrix<T: numpy::Element>(py: Python<'_>, flat: Vec<T>, cols: usize) -> Bound<'_, PyArray2<T>> {
    let rows = flat.len() / cols;
    Array::from_shape_vec((rows, cols), flat)
        .expect("whole rows")
        .into_pyarray(py)
}

/// Row-major RGB pixels as a numpy (height, width, 3) array.
fn rgb_image(
    py: Python<'_>,
    flat: Vec<f32>,
    height: usize,
    width: usize,
) -> Bound<'_, PyArray3<f32>> {
    Array::from_shape_vec((height, width, 3), flat)
        .expect("3 per pixel")
        .into_pyarray(py)
}

/// What a run is started from: a scene, and perhaps a mesh given as arrays instead of
/// its `[[bubble]]` entries.
#[pyclass(module = "bubble._native")]
#[derive(Clone)]
struct Scene {
    scene: SceneFile,
    mesh: Option<(TriangleSoup, Option<Vec<[u32; 2]>>)>,
}

#[pymethods]
impl Scene {
    /// A TOML scene, a mesh file or a built-in shape (`icosphere:5`, `double:1,2`), as
    /// the CLI's SCENE argument; None gives the built-in default scene.
    #[staticmethod]
    #[pyo3(signature = (path=None))]
    fn load(path: Option<&str>) -> PyResult<Self> {
        Ok(Self {
            scene: SceneFile::from_arg(path).map_err(err)?,
            mesh: None,
        })
    }

    /// One mesh from arrays, in the default scene's world (camera, environment, film):
    /// `vertices` (N, 3) floats, `faces` (F, 3) integers, and for a foam `labels`
    /// (F, 2), the regions on each face's sides (normal from the first into the second;
    /// 0 is the outside). Without labels the mesh must be closed bubbles.
    #[staticmethod]
    #[pyo3(signature = (vertices, faces, labels=None))]
    fn from_mesh(
        vertices: PyReadonlyArray2<'_, f64>,
        faces: PyReadonlyArray2<'_, i64>,
        labels: Option<PyReadonlyArray2<'_, i64>>,
    ) -> PyResult<Self> {
        let v = vertices.as_array();
        let f = faces.as_array();
        if v.ncols() != 3 || f.ncols() != 3 {
            return Err(BubbleError::new_err(format!(
                "from_mesh: vertices must be (N, 3) and faces (F, 3), got {:?} and {:?}",
                v.shape(),
                f.shape()
            )));
        }
        let n = v.nrows();
        let positions: Vec<DVec3> = v
            .rows()
            .into_iter()
            .map(|r| DVec3::new(r[0], r[1], r[2]))
            .collect();
        let mut triangles = Vec::with_capacity(f.nrows());
        for (i, r) in f.rows().into_iter().enumerate() {
            let mut t = [0u32; 3];
            for k in 0..3 {
                if r[k] < 0 || r[k] as usize >= n {
                    return Err(BubbleError::new_err(format!(
                        "from_mesh: face {i} has vertex index {} outside 0..{n}",
                        r[k]
                    )));
                }
                t[k] = r[k] as u32;
            }
            triangles.push(t);
        }
        let labels = match labels {
            None => None,
            Some(l) => {
                let l = l.as_array();
                if l.ncols() != 2 || l.nrows() != triangles.len() {
                    return Err(BubbleError::new_err(format!(
                        "from_mesh: labels must be (F, 2) = ({}, 2), got {:?}",
                        triangles.len(),
                        l.shape()
                    )));
                }
                let mut out = Vec::with_capacity(l.nrows());
                for (i, r) in l.rows().into_iter().enumerate() {
                    if r[0] < 0 || r[1] < 0 || r[0] > u32::MAX as i64 || r[1] > u32::MAX as i64 {
                        return Err(BubbleError::new_err(format!(
                            "from_mesh: face {i} has region labels {} {} (must be non-negative)",
                            r[0], r[1]
                        )));
                    }
                    out.push([r[0] as u32, r[1] as u32]);
                }
                Some(out)
            }
        };
        Ok(Self {
            scene: SceneFile::builtin_default(),
            mesh: Some((TriangleSoup::new(positions, triangles), labels)),
        })
    }

    /// What errors call the scene.
    #[getter]
    fn name(&self) -> String {
        match &self.mesh {
            Some(_) => "mesh from arrays".into(),
            None => self.scene.name.clone(),
        }
    }

    /// The scene's `[render]` size and samples: (width, height, spp).
    #[getter]
    fn render_size(&self) -> (u32, u32, u32) {
        let r = &self.scene.file.render;
        (r.width, r.height, r.spp)
    }

    fn __repr__(&self) -> String {
        format!("bubble.Scene({:?})", self.name())
    }
}

impl Scene {
    fn start(&self) -> anyhow::Result<SimRun> {
        match &self.mesh {
            None => bubble_scene::scene_run::build_run(&self.scene),
            Some((soup, labels)) => {
                let input = bubble_scene::world::input_from_mesh(
                    &self.scene,
                    "mesh from arrays",
                    soup.clone(),
                    labels.clone(),
                )?;
                let config = bubble_scene::scene_run::run_config(&self.scene)?;
                bubble_scene::scene_run::start_run(&self.scene, input, config)
            }
        }
    }
}

/// A simulation run of a scene.
#[pyclass(module = "bubble._native")]
struct Run {
    scene: Scene,
    run: SimRun,
    /// The last step's `--stats` line, as JSON text.
    last: Option<String>,
}

#[pymethods]
impl Run {
    #[new]
    fn new(py: Python<'_>, scene: &Scene) -> PyResult<Self> {
        let scene = scene.clone();
        let run = py.detach(|| scene.start()).map_err(err)?;
        Ok(Self {
            scene,
            run,
            last: None,
        })
    }

    /// Advances `n` steps (remeshing, film flow and bursting as the scene says) and
    /// returns each step's `--stats` line as JSON text (the package parses them).
    #[pyo3(signature = (n=1))]
    fn step_json(&mut self, py: Python<'_>, n: usize) -> PyResult<Vec<String>> {
        let run = &mut self.run;
        let lines = py
            .detach(|| -> anyhow::Result<Vec<String>> {
                let mut lines = Vec::with_capacity(n);
                for _ in 0..n {
                    lines.push(run.step()?.to_json().to_string());
                }
                Ok(lines)
            })
            .map_err(err)?;
        if let Some(l) = lines.last() {
            self.last = Some(l.clone());
        }
        Ok(lines)
    }

    /// The last step's stats line as JSON text, None before the first step.
    #[getter]
    fn stats_json(&self) -> Option<String> {
        self.last.clone()
    }

    /// (N, 3) float64 vertex positions.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.run.positions();
        let flat: Vec<f64> = p.iter().flat_map(|v| v.to_array()).collect();
        matrix(py, flat, 3)
    }

    /// (F, 3) uint32 triangles.
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        let t = self.run.triangles();
        let flat: Vec<u32> = t.iter().flatten().copied().collect();
        matrix(py, flat, 3)
    }

    /// (N,) float64 film thickness per vertex, nanometres (the film brought up to
    /// the current surface first, as an export does).
    #[getter]
    fn thickness_nm<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.run.flush_film().map_err(err)?;
        Ok(PyArray1::from_slice(py, &self.run.thickness_nm))
    }

    /// (F, 2) uint32 region pairs of a foam, None for bubbles without shared walls.
    #[getter]
    fn labels<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<u32>>> {
        let l = self.run.face_labels().filter(|l| !l.is_single_bubble())?;
        let flat: Vec<u32> = l.labels.iter().flatten().copied().collect();
        Some(matrix(py, flat, 2))
    }

    /// Simulated seconds.
    #[getter]
    fn time(&self) -> f64 {
        self.run.time()
    }

    #[getter]
    fn steps_done(&self) -> u64 {
        self.run.steps_done()
    }

    /// Writes the current state to `path` (`.obj`, `.glb` or `.usda`), as `bubble
    /// simulate --export` writes a frame; False once every bubble has popped.
    fn export(&mut self, py: Python<'_>, path: &str) -> PyResult<bool> {
        let run = &mut self.run;
        py.detach(|| run.export_to(Path::new(path))).map_err(err)
    }

    /// Path-traces the current state as the scene's camera sees it; see
    /// `bubble.render`.
    #[pyo3(signature = (spp=None, width=None, height=None, frame=0, backend="cpu"))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        spp: Option<u32>,
        width: Option<u32>,
        height: Option<u32>,
        frame: usize,
        backend: &str,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        render_run(
            py,
            &self.scene,
            &self.run,
            spp,
            width,
            height,
            frame,
            backend,
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "bubble.Run({:?}, steps_done={}, vertices={})",
            self.scene.name(),
            self.run.steps_done(),
            self.run.positions().len()
        )
    }
}

#[allow(clippy::too_many_arguments)]
fn render_run<'py>(
    py: Python<'py>,
    scene: &Scene,
    run: &SimRun,
    spp: Option<u32>,
    width: Option<u32>,
    height: Option<u32>,
    frame: usize,
    backend: &str,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let backend = match backend {
        "cpu" => Backend::Cpu,
        "gpu" => Backend::Gpu,
        "auto" => Backend::Auto,
        other => {
            return Err(BubbleError::new_err(format!(
                "render: backend must be 'cpu', 'gpu' or 'auto', got '{other}'"
            )))
        }
    };
    let mut s = scene.scene.clone();
    let r = &mut s.file.render;
    if let Some(v) = spp {
        r.spp = v;
    }
    if let Some(v) = width {
        r.width = v;
    }
    if let Some(v) = height {
        r.height = v;
    }
    if r.spp == 0 || r.width == 0 || r.height == 0 {
        return Err(BubbleError::new_err(
            "render: spp, width and height must be positive",
        ));
    }
    let img = py
        .detach(|| -> anyhow::Result<_> {
            let mut gpu = None;
            let mut renderer = FrameRenderer::open(&s, run, backend, &mut gpu)?;
            renderer.render(run, frame, |_| {})
        })
        .map_err(err)?;
    // Linear Rec.709 (sRGB primaries), gamut-mapped: what the EXR output holds.
    let img =
        bubble_render::image_out::to_output(&img, bubble_render::image_out::OutputSpace::Rec709);
    let flat: Vec<f32> = img.pixels.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
    Ok(rgb_image(py, flat, img.height, img.width))
}

/// Renders frame 0 of a scene (its initial state).
#[pyfunction]
#[pyo3(signature = (scene, spp=None, width=None, height=None, backend="cpu"))]
fn render_scene<'py>(
    py: Python<'py>,
    scene: &Scene,
    spp: Option<u32>,
    width: Option<u32>,
    height: Option<u32>,
    backend: &str,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let run = py.detach(|| scene.start()).map_err(err)?;
    render_run(py, scene, &run, spp, width, height, 0, backend)
}

/// Film reflectance (unpolarised, the mean of s and p) for flat float64 arrays of
/// equal length, evaluated by the exact Airy sum of the renderer.
#[pyfunction]
fn reflectance_flat<'py>(
    py: Python<'py>,
    thickness_nm: PyReadonlyArray1<'py, f64>,
    angle_deg: PyReadonlyArray1<'py, f64>,
    wavelength_nm: PyReadonlyArray1<'py, f64>,
    ior: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !(ior.is_finite() && ior >= 1.0) {
        return Err(BubbleError::new_err(format!(
            "film: ior {ior} must be a finite number >= 1"
        )));
    }
    let (t, a, w) = (
        thickness_nm.as_slice()?,
        angle_deg.as_slice()?,
        wavelength_nm.as_slice()?,
    );
    if t.len() != a.len() || t.len() != w.len() {
        return Err(BubbleError::new_err("film: arrays of different lengths"));
    }
    let valid = |i: usize| {
        t[i].is_finite()
            && t[i] >= 0.0
            && (0.0..=90.0).contains(&a[i])
            && w[i].is_finite()
            && w[i] > 0.0
    };
    if let Some(i) = (0..t.len()).find(|&i| !valid(i)) {
        return Err(BubbleError::new_err(format!(
            "film: element {i}: thickness {} nm, angle {}°, wavelength {} nm (need thickness >= 0, 0 <= angle <= 90, wavelength > 0)",
            t[i], a[i], w[i]
        )));
    }
    let stack = FilmStack::in_air(ior);
    let out: Vec<f64> = py.detach(|| {
        (0..t.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| stack.evaluate_deg(t[i], a[i], w[i]).r())
            .collect()
    });
    Ok(PyArray1::from_vec(py, out))
}

/// An image file (EXR, HDR, PNG, JPEG) as linear float32 (H, W, 3), as the renderer
/// reads environments: for comparing a script's render with the CLI's.
#[pyfunction]
fn load_image<'py>(py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let img = load_rgb(Path::new(path)).map_err(err)?;
    let flat: Vec<f32> = img.texels.iter().flat_map(|t| t.to_array()).collect();
    Ok(rgb_image(py, flat, img.height, img.width))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("BubbleError", m.py().get_type::<BubbleError>())?;
    m.add_class::<Scene>()?;
    m.add_class::<Run>()?;
    m.add_function(wrap_pyfunction!(render_scene, m)?)?;
    m.add_function(wrap_pyfunction!(reflectance_flat, m)?)?;
    m.add_function(wrap_pyfunction!(load_image, m)?)?;
    Ok(())
}
