// Shows a finished image in the viewport from inside egui's render pass (an egui_wgpu paint
// callback): one triangle over the callback's viewport, no blending. egui's own textured
// quad would cost a software rasteriser several times more per pixel (filtered sampling,
// gamma conversion, dithering and blending in egui.wgsl), which capped the window at ~7 fps
// at 1280×720 on lavapipe with nothing else drawn.

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var src_sampler: sampler;
// The viewport's top-left corner in framebuffer pixels (xy).
@group(0) @binding(2) var<uniform> origin: vec4i;

struct Out {
    @builtin(position) pos: vec4f,
    // 0..1 across the viewport, y down (texture rows).
    @location(0) uv: vec2f,
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> Out {
    let xy = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    var out: Out;
    out.pos = vec4f(xy * 2.0 - 1.0, 0.0, 1.0);
    out.uv = vec2f(xy.x, 1.0 - xy.y);
    return out;
}

// Texel for pixel: the raster preview is drawn at the viewport's own size. Addressed from
// the fragment position, not an interpolated coordinate: on lavapipe that is ~25% faster.
// The preview is opaque (alpha 1); a texel off the image (the viewport a pixel larger than
// the texture mid-resize) reads as wgpu's bounds-checked load gives it, never out of bounds.
@fragment
fn fs_load(in: Out) -> @location(0) vec4f {
    return textureLoad(src, vec2i(in.pos.xy) - origin.xy, 0);
}

// Filtered: the path tracer renders at a fraction of the viewport's size.
@fragment
fn fs_sample(in: Out) -> @location(0) vec4f {
    return vec4f(textureSampleLevel(src, src_sampler, in.uv, 0.0).rgb, 1.0);
}
