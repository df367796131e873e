//! The path tracer on its own thread and its own device: it accumulates samples while
//! nothing changes and restarts when the camera, the scene or the settings do, sending the
//! running mean back after every batch. The UI thread never waits on the GPU for it.
//!
//! Where the device is a software rasteriser it traces on the CPU instead, as `bubble
//! render --backend auto` does (the same estimator, several times faster on the same
//! cores), in a pool of low-priority threads so the window keeps its frame rate.

use bubble_render::env::Environment;
use bubble_render::film::FilmLuts;
use bubble_render::gpu::GpuContext;
use bubble_render::tracer::{
    open_tracer, Backend, Camera, HdrImage, RenderSettings, SceneGeometry, Tracer,
};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub enum TraceCmd {
    /// New geometry; `topology` false means same triangles, moved vertices (a refit).
    Geometry {
        scene: Arc<SceneGeometry>,
        topology: bool,
    },
    View {
        camera: Camera,
        settings: RenderSettings,
    },
    Environment(Arc<Environment>),
    /// The films' colour tables (in air), one per distinct refractive index: each
    /// bubble is shaded with the table of its own index, as `bubble render` does. The
    /// window builds them once and hands the same set to the raster preview.
    Films(Arc<FilmLuts>),
}

pub struct TraceFrame {
    pub image: HdrImage,
    pub spp: u32,
    pub error: Option<String>,
}

pub struct TraceWorker {
    tx: Sender<TraceCmd>,
    rx: Receiver<TraceFrame>,
    handle: Option<JoinHandle<()>>,
}

impl TraceWorker {
    pub fn spawn(wake: impl Fn() + Send + 'static) -> Self {
        let (tx, cmd_rx) = mpsc::channel();
        let (out, rx) = mpsc::sync_channel(1);
        let handle = std::thread::Builder::new()
            .name("bubble-trace".into())
            .spawn(move || run(cmd_rx, out, Box::new(wake)))
            .ok();
        Self { tx, rx, handle }
    }

    pub fn send(&self, c: TraceCmd) {
        let _ = self.tx.send(c);
    }

    pub fn latest(&self) -> Option<TraceFrame> {
        let mut last = None;
        while let Ok(f) = self.rx.try_recv() {
            last = Some(f);
        }
        last
    }
}

impl Drop for TraceWorker {
    fn drop(&mut self) {
        self.tx = mpsc::channel().0;
        // Unblock a pending send so the thread sees the closed command channel.
        while self.rx.try_recv().is_ok() {}
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

struct State {
    ctx: Option<GpuContext>,
    renderer: Option<Tracer>,
    /// Where the CPU tracer runs (the global pool if it could not be built).
    pool: Option<rayon::ThreadPool>,
    env: Option<Arc<Environment>>,
    /// The thin-film tables; `None`: the default film's, built when first needed.
    films: Option<Arc<FilmLuts>>,
    scene: Option<Arc<SceneGeometry>>,
    geometry_loaded: bool,
    view: Option<(Camera, RenderSettings)>,
    error: Option<String>,
}

fn run(cmds: Receiver<TraceCmd>, out: SyncSender<TraceFrame>, wake: Box<dyn Fn() + Send>) {
    let mut st = State {
        ctx: None,
        renderer: None,
        pool: None,
        env: None,
        films: None,
        scene: None,
        geometry_loaded: false,
        view: None,
        error: None,
    };
    let mut batch = 1u32;
    let mut unsent: Option<TraceFrame> = None;
    loop {
        let done = st.renderer.as_ref().is_none_or(|r| {
            st.view
                .as_ref()
                .is_none_or(|(_, s)| r.spp_so_far() >= s.spp)
        }) || !st.geometry_loaded
            || st.error.is_some();
        let first = if done && unsent.is_none() {
            match cmds.recv() {
                Ok(c) => Some(c),
                Err(_) => return,
            }
        } else {
            match cmds.try_recv() {
                Ok(c) => Some(c),
                Err(TryRecvError::Empty) => None,
                Err(TryRecvError::Disconnected) => return,
            }
        };
        if let Some(c) = first {
            apply(&mut st, c);
            // Fold every queued command in before tracing again.
            while let Ok(c) = cmds.try_recv() {
                apply(&mut st, c);
            }
            batch = 1;
        }
        if let Some(f) = unsent.take() {
            if let Err(mpsc::TrySendError::Full(f)) = out.try_send(f) {
                unsent = Some(f);
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            wake();
        }
        if let Some(e) = st.error.take() {
            unsent = Some(TraceFrame {
                image: HdrImage {
                    width: 0,
                    height: 0,
                    pixels: vec![],
                },
                spp: 0,
                error: Some(e.clone()),
            });
            st.error = Some(e);
            continue;
        }
        let (Some(r), Some((camera, settings))) = (st.renderer.as_mut(), st.view.as_ref()) else {
            continue;
        };
        if !st.geometry_loaded || r.spp_so_far() >= settings.spp {
            continue;
        }
        let n = batch.min(settings.spp - r.spp_so_far());
        let start = Instant::now();
        let on_cpu = r.kind() == Backend::Cpu;
        let mut trace = || {
            r.accumulate_stats(camera, settings, n)
                .and_then(|s| Ok((s.spp, r.read_image()?)))
        };
        let result = match &st.pool {
            Some(pool) if on_cpu => pool.install(trace),
            _ => trace(),
        };
        match result {
            Ok((spp, image)) => {
                // Aim for about a tenth of a second per batch: responsive, little overhead.
                let secs = start.elapsed().as_secs_f64().max(1e-4);
                let scale = (0.1 / secs).clamp(0.5, 2.0);
                batch = ((n as f64 * scale).round() as u32).clamp(1, 64);
                unsent = Some(TraceFrame {
                    image,
                    spp,
                    error: None,
                });
            }
            Err(e) => st.error = Some(e.to_string()),
        }
    }
}

fn apply(st: &mut State, c: TraceCmd) {
    match c {
        TraceCmd::Geometry { scene, topology } => {
            st.scene = Some(scene);
            if topology {
                st.geometry_loaded = false;
            }
            load_geometry(st, topology);
        }
        TraceCmd::View { camera, settings } => {
            if let Some(r) = st.renderer.as_mut() {
                if st.view.map(|(c, s)| (c, RenderSettings { spp: 0, ..s }))
                    != Some((camera, RenderSettings { spp: 0, ..settings }))
                {
                    r.reset();
                }
            }
            st.view = Some((camera, settings));
        }
        TraceCmd::Films(luts) if luts.film_iors() == film_iors(st) => {}
        TraceCmd::Films(luts) => {
            st.films = Some(luts);
            st.renderer = None;
            st.geometry_loaded = false;
            st.error = None;
            load_geometry(st, true);
        }
        TraceCmd::Environment(env) => {
            st.env = Some(env);
            st.renderer = None;
            st.geometry_loaded = false;
            st.error = None;
            load_geometry(st, true);
        }
    }
}

/// The indices of the tables the thread traces with: the default film's (what
/// [`FilmLuts::build`] gives for none) until told of others, so being told of that
/// one film again keeps the samples.
fn film_iors(st: &State) -> Vec<f32> {
    st.films.as_ref().map_or(vec![1.33], |l| l.film_iors())
}

fn ensure_renderer(st: &mut State) -> Result<(), String> {
    if st.renderer.is_some() {
        return Ok(());
    }
    let films = match &st.films {
        Some(luts) => luts.clone(),
        None => {
            let luts = FilmLuts::build(&[], 1.0).map_err(|e| format!("film tables: {e}"))?;
            st.films.insert(Arc::new(luts)).clone()
        }
    };
    let r = open_tracer(Backend::Auto, &mut st.ctx, st.env.as_deref(), films)
        .map_err(|e| e.to_string())?;
    if r.kind() == Backend::Cpu && st.pool.is_none() {
        st.pool = super::worker::background_pool("bubble-trace");
    }
    st.renderer = Some(r);
    Ok(())
}

fn load_geometry(st: &mut State, topology: bool) {
    let Some(scene) = st.scene.clone() else {
        return;
    };
    if let Err(e) = ensure_renderer(st) {
        st.error = Some(e);
        return;
    }
    let r = st.renderer.as_mut().expect("ensured");
    let res = if topology || !st.geometry_loaded {
        r.set_geometry(&scene).map_err(|e| e.to_string())
    } else {
        match r.update_positions(&scene) {
            Ok(_) => Ok(()),
            Err(_) => r.set_geometry(&scene).map_err(|e| e.to_string()),
        }
    };
    r.reset();
    match res {
        Ok(()) => st.geometry_loaded = true,
        Err(e) => st.error = Some(e),
    }
}
