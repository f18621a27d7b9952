//! The display texture (display_rgba8.wgsl's bytes) drawn into a UI's colour target: one
//! triangle over the viewport, each fragment the texel under it (nearest, no filter, no
//! blend), so a 1:1 viewport puts exactly the texture's bytes on screen and a larger one
//! shows a preview's pixels as blocks. Written for llvmpipe: one texel load a fragment
//! where egui's own textured quad (bilinear sampling, dithering, blending) costs several
//! times more per pixel. Host side: src/gpu/display.rs `DisplayBlit`.

@group(0) @binding(0) var image: texture_2d<f32>;

struct Varyings {
    @builtin(position) position: vec4<f32>,
    /// (0, 0) at the viewport's top-left corner, (1, 1) at its bottom-right.
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32) -> Varyings {
    // A triangle whose inside covers clip space [-1, 1]².
    let corner = vec2<f32>(f32((vertex << 1u) & 2u), f32(vertex & 2u));
    var out: Varyings;
    out.position = vec4<f32>(corner.x * 2.0 - 1.0, 1.0 - corner.y * 2.0, 0.0, 1.0);
    out.uv = corner;
    return out;
}

@fragment
fn fs_main(in: Varyings) -> @location(0) vec4<f32> {
    let size = textureDimensions(image);
    // The texel whose cell holds this fragment's centre: exact at 1:1 (uv · size lies
    // half a texel inside each cell).
    let texel = min(vec2<u32>(in.uv * vec2<f32>(size)), size - vec2<u32>(1u));
    return textureLoad(image, texel, 0);
}
