//! The viewport's raster preview draws only when something changed (`viewport::Raster`),
//! on the software device the GPU tests use; skipped without one.

use super::blit::ViewportBlit;
use super::viewport::Raster;
use bubble_render::preview::{PreviewRenderer, PreviewSettings};
use bubble_render::tracer::Camera;

/// The raster view is drawn only when something changed: the same camera and settings
/// show the last picture again; an upload, a new camera or a smaller scale draw anew.
#[test]
fn the_raster_view_redraws_only_on_change() {
    let Some(gpu) = bubble_render::gpu::GpuContext::for_tests() else {
        return;
    };
    let format = egui_wgpu::wgpu::TextureFormat::Rgba8UnormSrgb;
    let renderer = PreviewRenderer::new(&gpu.device, &gpu.queue, format).unwrap();
    let blit = ViewportBlit::new(
        &gpu.device,
        &gpu.queue,
        egui_wgpu::wgpu::TextureFormat::Bgra8Unorm,
    );
    let mut r = Raster::new(renderer, gpu.device.clone(), gpu.queue.clone());
    let s = bubble_sim::shapes::icosphere(2);
    let pos: Vec<glam::Vec3> = s.positions.iter().map(|p| p.as_vec3()).collect();
    let h = vec![500.0; pos.len()];
    r.renderer_mut().set_mesh(&pos, &s.triangles, &h).unwrap();
    let cam = Camera::default();
    let set = PreviewSettings::default();
    let size = (64, 48);
    r.draw(&blit, size, 1.0, &cam, &set).unwrap();
    r.draw(&blit, size, 1.0, &cam, &set).unwrap();
    assert_eq!(r.draws, 1, "nothing changed");
    r.renderer_mut().update_positions(&pos).unwrap();
    r.draw(&blit, size, 1.0, &cam, &set).unwrap();
    assert_eq!(r.draws, 2, "the vertices were uploaded");
    let turned = Camera {
        position: cam.position + glam::Vec3::X,
        ..cam
    };
    r.draw(&blit, size, 1.0, &turned, &set).unwrap();
    assert_eq!(r.draws, 3, "the camera moved");
    let wire = PreviewSettings {
        wireframe: true,
        ..set
    };
    r.draw(&blit, size, 1.0, &turned, &wire).unwrap();
    assert_eq!(r.draws, 4, "the settings changed");
    r.draw(&blit, size, 0.5, &turned, &wire).unwrap();
    assert_eq!((r.draws, r.drawn_size()), (5, Some((32, 24))), "half size");
    r.draw(&blit, size, 1.0, &turned, &wire).unwrap();
    assert_eq!(
        (r.draws, r.drawn_size()),
        (6, Some(size)),
        "whole size again"
    );
}
