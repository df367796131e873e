//! The side panel drawn from its picture looks as the panel drawn directly: frames are
//! run headless through egui and rendered with egui_wgpu on the test adapter (lavapipe in
//! CI), as eframe would, and compared pixel for pixel.

use super::blit::ViewportBlit;
use super::panel::{panel, PanelState, Stats};
use super::panel_cache::{paint, PanelCache};
use super::settings::Settings;
use bubble_render::gpu::GpuContext;
use egui_wgpu::wgpu;
use std::sync::Arc;

const W: u32 = 900;
const H: u32 = 700;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

struct Rig {
    rs: egui_wgpu::RenderState,
    blit: ViewportBlit,
    ctx: egui::Context,
    settings: Settings,
    stats: Stats,
    panel: PanelState,
    frames: u32,
}

impl Rig {
    fn new() -> Option<Self> {
        let gpu = GpuContext::for_tests()?;
        let renderer =
            egui_wgpu::Renderer::new(&gpu.device, FORMAT, egui_wgpu::RendererOptions::default());
        let rs = egui_wgpu::RenderState {
            adapter: gpu.adapter.clone(),
            available_adapters: vec![gpu.adapter.clone()],
            instance: gpu.instance.clone(),
            device: gpu.device.clone(),
            queue: gpu.queue.clone(),
            target_format: FORMAT,
            renderer: Arc::new(egui::mutex::RwLock::new(renderer)),
        };
        let blit = ViewportBlit::new(&rs.device, &rs.queue, FORMAT);
        Some(Self {
            rs,
            blit,
            ctx: egui::Context::default(),
            settings: Settings::default(),
            stats: Stats::default(),
            panel: PanelState::default(),
            frames: 0,
        })
    }

    /// One frame of the window's layout (a transparent right panel), the panel swapped
    /// for its picture when `cache` is given, rendered as eframe renders; returns the
    /// pixels and whether the frame held the picture's callback.
    fn frame(&mut self, cache: Option<&mut PanelCache>) -> (Vec<u8>, bool) {
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(W as f32, H as f32),
            )),
            time: Some(self.frames as f64 / 60.0),
            ..Default::default()
        };
        self.frames += 1;
        let (s, st, p, blit) = (&mut self.settings, &self.stats, &mut self.panel, &self.blit);
        let mut cache = cache;
        let out = self.ctx.run_ui(input, |ui| {
            let mark = PanelCache::begin(ui);
            let frame = egui::Frame::side_top_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
            egui::Panel::right("panel")
                .frame(frame)
                .show(ui, |ui| panel(ui, s, st, p));
            if let Some(c) = cache.as_deref_mut() {
                c.finish(ui.ctx(), mark, blit);
            }
        });
        let has_callback = out
            .shapes
            .iter()
            .any(|c| matches!(c.shape, egui::Shape::Callback(_)));
        (self.render(out), has_callback)
    }

    fn render(&self, mut out: egui::FullOutput) -> Vec<u8> {
        let (device, queue) = (&self.rs.device, &self.rs.queue);
        let mut renderer = self.rs.renderer.write();
        for (id, deltas) in &out.textures_delta.set {
            for delta in deltas {
                renderer.update_texture(device, queue, *id, delta);
            }
        }
        out.textures_delta.clear(); // applied above
        let ppp = out.pixels_per_point;
        let prims = self.ctx.tessellate(out.shapes, ppp);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [W, H],
            pixels_per_point: ppp,
        };
        let target = bubble_render::preview::create_target(device, FORMAT, W, H);
        let view = target.create_view(&Default::default());
        let grey = wgpu::Color {
            r: 0.1,
            g: 0.1,
            b: 0.1,
            a: 1.0,
        };
        paint(&mut renderer, (device, queue), &view, &prims, &screen, grey);
        drop(renderer);
        bubble_render::preview::read_rgba8(device, queue, &target).expect("readback")
    }
}

fn worst_difference(a: &[u8], b: &[u8]) -> u8 {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0)
}

#[test]
fn the_panel_from_its_picture_looks_as_the_panel_drawn() {
    let Some(mut rig) = Rig::new() else {
        return;
    };
    // The reference: the panel drawn directly, once its layout and animations (the
    // scroll bar fading in) have settled.
    for _ in 0..60 {
        rig.frame(None);
    }
    let (direct, _) = rig.frame(None);
    let background = direct[..4].to_vec();
    let drawn = direct
        .chunks_exact(4)
        .filter(|p| *p != background.as_slice())
        .count();
    assert!(drawn > 20_000, "the panel drew only {drawn} pixels");

    let mut cache = PanelCache::new(&rig.rs);
    // New shapes are drawn directly; the same shapes a second time, from the picture.
    let (first, cached) = rig.frame(Some(&mut cache));
    assert!(!cached && cache.renders == 0);
    assert_eq!(worst_difference(&first, &direct), 0);
    for k in 0..2 {
        let (img, cached) = rig.frame(Some(&mut cache));
        assert!(cached, "frame {k} did not use the picture");
        assert_eq!(cache.renders, 1, "the picture is drawn once");
        let worst = worst_difference(&img, &direct);
        assert!(
            worst <= 2,
            "frame {k} differs from the panel by {worst}/255"
        );
    }

    // A changed panel is drawn directly, then pictured anew.
    rig.settings.thickness_nm += 100.0;
    let (changed, cached) = rig.frame(Some(&mut cache));
    assert!(!cached);
    assert!(
        worst_difference(&changed, &direct) > 50,
        "the change must show"
    );
    let (again, cached) = rig.frame(Some(&mut cache));
    assert!(cached && cache.renders == 2);
    assert!(worst_difference(&again, &changed) <= 2);
}
