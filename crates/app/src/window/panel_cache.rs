//! Shows the side panel from a picture of it while it looks the same as last frame.
//!
//! egui redraws every shape every frame. On a software rasteriser the side panel's few
//! thousand small triangles (text, anti-aliasing slivers) cost about as much as the whole
//! 3D view: 20–25 ms of CPU a frame at 1280×720 on lavapipe, while the panel only changes
//! when a number in it does. So the panel still runs every frame — layout, input, actions
//! are egui's as always — but once its shapes come out the same two frames running, they
//! are drawn once into a texture with eframe's own egui renderer, and every following
//! frame that produces them again replaces them with one paint callback that composites
//! the texture (see [`super::blit`]). Waiting for the second frame gives eframe the
//! frame in between to upload any glyphs the new shapes brought into the font atlas.
//!
//! Shapes on other layers (tooltips, combo-box lists, drag previews) are not touched.

use super::blit::{self, ViewportBlit};
use egui::epaint::ClippedShape;
use egui::layers::ShapeIdx;
use egui::{LayerId, Rect};
use egui_wgpu::wgpu;
use std::ops::Range;
use std::sync::Arc;

pub struct PanelCache {
    renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    format: wgpu::TextureFormat,
    /// The shapes of the last frame and its pixels per point, compared against this
    /// frame's (shapes are in points: the same shapes at another scale look different).
    last: Vec<ClippedShape>,
    last_ppp: f32,
    /// Whether `picture` shows `last`.
    drawn: bool,
    picture: Option<(wgpu::Texture, blit::Blit)>,
    /// Pictures drawn so far.
    pub renders: u64,
}

/// Where a run of shapes sits in a layer's paint list: what [`PanelCache::begin`] and
/// [`PanelCache::finish`] bracket.
pub struct Mark {
    layer: LayerId,
    start: usize,
}

fn paint_len(ctx: &egui::Context, layer: LayerId) -> usize {
    ctx.graphics(|g| g.get(layer).map_or(0, |l| l.next_idx().0))
}

impl PanelCache {
    pub fn new(rs: &egui_wgpu::RenderState) -> Self {
        Self {
            renderer: rs.renderer.clone(),
            device: rs.device.clone(),
            queue: rs.queue.clone(),
            format: rs.target_format,
            last: Vec::new(),
            last_ppp: 0.0,
            drawn: false,
            picture: None,
            renders: 0,
        }
    }

    /// Call before showing the panel in `ui`.
    pub fn begin(ui: &egui::Ui) -> Mark {
        let layer = ui.layer_id();
        Mark {
            layer,
            start: paint_len(ui.ctx(), layer),
        }
    }

    /// Call after showing the panel: swaps its shapes for the picture when they are the
    /// same as last frame's (drawing the picture first if it shows something else).
    pub fn finish(&mut self, ctx: &egui::Context, mark: Mark, blit: &ViewportBlit) {
        let range = mark.start..paint_len(ctx, mark.layer);
        let shapes: Vec<ClippedShape> = ctx.graphics(|g| {
            g.get(mark.layer).map_or(Vec::new(), |l| {
                l.all_entries()
                    .skip(range.start)
                    .take(range.len())
                    .cloned()
                    .collect()
            })
        });
        let ppp = ctx.pixels_per_point();
        if shapes.is_empty() || shapes != self.last || ppp != self.last_ppp {
            self.last = shapes;
            self.last_ppp = ppp;
            self.drawn = false;
            return;
        }
        if !self.drawn {
            self.draw(ctx, &shapes, blit);
            self.drawn = true;
        }
        let Some((_, picture)) = &self.picture else {
            return;
        };
        let bounds = shapes
            .iter()
            .map(|c| c.shape.visual_bounding_rect().intersect(c.clip_rect))
            .filter(|r| r.is_positive())
            .fold(Rect::NOTHING, |a, r| a.union(r))
            .expand(1.0)
            .intersect(ctx.content_rect());
        replace(ctx, mark.layer, range, bounds, picture.clone());
    }

    /// Renders `shapes` into the picture, a transparent texture as large as the frame.
    fn draw(&mut self, ctx: &egui::Context, shapes: &[ClippedShape], blit: &ViewportBlit) {
        let ppp = ctx.pixels_per_point();
        let size = ctx.content_rect().size() * ppp;
        let (w, h) = (
            size.x.round().max(1.0) as u32,
            size.y.round().max(1.0) as u32,
        );
        if self
            .picture
            .as_ref()
            .is_none_or(|(t, _)| (t.width(), t.height()) != (w, h))
        {
            let texture = self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("panel picture"),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: self.format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let b = blit.bind_overlay(&texture);
            self.picture = Some((texture, b));
        }
        let (texture, _) = self.picture.as_ref().expect("just made");
        let view = texture.create_view(&Default::default());
        let primitives = ctx.tessellate(shapes.to_vec(), ppp);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w, h],
            pixels_per_point: ppp,
        };
        // eframe's renderer holds the font atlas and every texture the panel shows. Its
        // buffers are rewritten for eframe's own pass later this frame; ours is submitted
        // first, and wgpu applies each submission's buffer writes before it.
        paint(
            &mut self.renderer.write(),
            (&self.device, &self.queue),
            &view,
            &primitives,
            &screen,
            wgpu::Color::TRANSPARENT,
        );
        self.renders += 1;
    }
}

/// Renders tessellated egui output into `view`, cleared to `clear`, and submits it: what
/// eframe does with the window's frame.
pub(super) fn paint(
    renderer: &mut egui_wgpu::Renderer,
    (device, queue): (&wgpu::Device, &wgpu::Queue),
    view: &wgpu::TextureView,
    primitives: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
    clear: wgpu::Color,
) {
    let mut encoder = device.create_command_encoder(&Default::default());
    let extra = renderer.update_buffers(device, queue, &mut encoder, primitives, screen);
    {
        let mut pass = encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui shapes"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(clear),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            })
            .forget_lifetime();
        renderer.render(&mut pass, primitives, screen);
    }
    queue.submit(extra.into_iter().chain([encoder.finish()]));
}

/// Empties `range` of `layer`'s paint list and puts one callback drawing `picture` over
/// `bounds` in its place, so the picture lands where the shapes were in paint order.
fn replace(
    ctx: &egui::Context,
    layer: LayerId,
    range: Range<usize>,
    bounds: Rect,
    picture: blit::Blit,
) {
    ctx.graphics_mut(|g| {
        let list = g.entry(layer);
        for i in range.clone() {
            list.reset_shape(ShapeIdx(i));
        }
        list.set(ShapeIdx(range.start), bounds, blit::shape(bounds, picture));
    });
}
