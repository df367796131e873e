//! Puts the viewport's image on screen from inside egui's own render pass, as an
//! `egui_wgpu` paint callback, instead of handing egui a texture to draw as an image.
//!
//! On a software rasteriser the per-pixel cost of egui's quad shader (filtered sampling,
//! gamma conversion, dithering, blending) dominated the frame: an eframe window at
//! 1280×720 on lavapipe ran at ~7 fps with nothing but one full-window egui rectangle,
//! against ~50 fps for this plain texel copy (see `blit.wgsl`). The images stay in
//! textures of their own, so screenshots read back exactly what is shown.

use egui_wgpu::wgpu;

const BLIT_WGSL: &str = include_str!("blit.wgsl");

/// How a texture is mapped onto the viewport.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fit {
    /// Texel for pixel (the raster preview, drawn at the viewport's size).
    Exact,
    /// Bilinear scaling (the path tracer's image, at a fraction of the size).
    Scaled,
}

/// Pipelines drawing into egui's frame: its target format, no depth, no MSAA (eframe's
/// defaults, which `super::run` keeps).
pub struct ViewportBlit {
    device: wgpu::Device,
    queue: wgpu::Queue,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    /// The viewport's corner in framebuffer pixels, for [`Fit::Exact`]'s texel addressing.
    origin: wgpu::Buffer,
    /// (0, 0): for images as big as the whole frame, addressed by framebuffer pixel.
    frame_origin: wgpu::Buffer,
    exact: wgpu::RenderPipeline,
    scaled: wgpu::RenderPipeline,
    /// Texel for pixel, composited over what is there (premultiplied alpha, as egui's own
    /// blending): for [`super::panel_cache`]'s pictures of egui shapes.
    over: wgpu::RenderPipeline,
    /// Whether egui's frame is an sRGB format: then the shader reads decoded (linear)
    /// texels and the target re-encodes them; otherwise it copies the stored sRGB bytes.
    srgb_target: bool,
}

/// One image for one frame: what the paint callback draws.
#[derive(Clone)]
pub struct Blit {
    pipeline: wgpu::RenderPipeline,
    group: wgpu::BindGroup,
}

impl egui_wgpu::CallbackTrait for Blit {
    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        _resources: &egui_wgpu::CallbackResources,
    ) {
        // egui has set the viewport to the callback's rectangle and the scissor to its clip.
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.draw(0..3, 0..1);
    }
}

impl ViewportBlit {
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target_format: wgpu::TextureFormat,
    ) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("viewport blit"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let origin = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport origin"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // Zeroed at creation, never written.
        let frame_origin = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame origin"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM,
            mapped_at_creation: false,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(BLIT_WGSL.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let make = |fs: &str, blend: Option<wgpu::BlendState>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("viewport blit"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: target_format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        Self {
            device: device.clone(),
            queue: queue.clone(),
            layout,
            sampler,
            origin,
            frame_origin,
            exact: make("fs_load", None),
            scaled: make("fs_sample", None),
            over: make(
                "fs_load",
                Some(wgpu::BlendState {
                    color: wgpu::BlendComponent {
                        src_factor: wgpu::BlendFactor::One,
                        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                        operation: wgpu::BlendOperation::Add,
                    },
                    alpha: wgpu::BlendComponent::OVER,
                }),
            ),
            srgb_target: target_format.is_srgb(),
        }
    }

    /// What a paint callback needs to show `texture` (8-bit sRGB, made with
    /// `bubble_render::preview::create_target` or [`Self::upload`]).
    pub fn bind(&self, texture: &wgpu::Texture, fit: Fit) -> Blit {
        let view = if self.srgb_target {
            texture.create_view(&Default::default())
        } else {
            bubble_render::preview::raw_view(texture)
        };
        let pipeline = match fit {
            Fit::Exact => self.exact.clone(),
            Fit::Scaled => self.scaled.clone(),
        };
        self.bind_view(&view, &self.origin, pipeline)
    }

    /// What composites `texture` (the frame's own format, premultiplied alpha, covering
    /// the whole frame) over the frame, wherever its callback rectangle lies.
    pub fn bind_overlay(&self, texture: &wgpu::Texture) -> Blit {
        let view = texture.create_view(&Default::default());
        self.bind_view(&view, &self.frame_origin, self.over.clone())
    }

    fn bind_view(
        &self,
        view: &wgpu::TextureView,
        origin: &wgpu::Buffer,
        pipeline: wgpu::RenderPipeline,
    ) -> Blit {
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport blit"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: origin.as_entire_binding(),
                },
            ],
        });
        Blit { pipeline, group }
    }

    /// Where this frame's viewport lies, in framebuffer pixels (as egui rounds it, see
    /// [`viewport_pixels`]); written before egui's frame is submitted.
    pub fn set_origin(&self, left: i32, top: i32) {
        let data: [i32; 4] = [left, top, 0, 0];
        self.queue
            .write_buffer(&self.origin, 0, bytemuck::bytes_of(&data));
    }

    /// Uploads a CPU-made image (tightly packed sRGB RGBA rows, the path tracer's) into
    /// `slot`, reusing its texture while the size holds.
    pub fn upload(&self, slot: &mut Option<(wgpu::Texture, Blit)>, w: u32, h: u32, rgba: &[u8]) {
        if w == 0 || h == 0 || rgba.len() != (w * h * 4) as usize {
            return;
        }
        if slot
            .as_ref()
            .is_none_or(|(t, _)| (t.width(), t.height()) != (w, h))
        {
            let tex = bubble_render::preview::create_target(
                &self.device,
                wgpu::TextureFormat::Rgba8UnormSrgb,
                w,
                h,
            );
            let blit = self.bind(&tex, Fit::Scaled);
            *slot = Some((tex, blit));
        }
        let (tex, _) = slot.as_ref().expect("just made");
        self.queue.write_texture(
            tex.as_image_copy(),
            rgba,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 4),
                rows_per_image: Some(h),
            },
            tex.size(),
        );
    }
}

/// The pixels egui gives a paint callback over `rect`: its rounding, so the raster
/// preview is drawn at exactly the size it is shown and its texels land on pixels.
pub fn viewport_pixels(rect: egui::Rect, pixels_per_point: f32) -> egui::epaint::ViewportInPixels {
    let big = i32::MAX as u32; // the viewport lies inside the window: no clamping
    egui::epaint::ViewportInPixels::from_points(&rect, pixels_per_point, [big, big])
}

/// The paint callback drawing `blit` over `rect`.
pub fn shape(rect: egui::Rect, blit: Blit) -> egui::Shape {
    egui::Shape::Callback(egui_wgpu::Callback::new_paint_callback(rect, blit))
}
