//! The volume image on screen: an egui paint callback that draws the frame's display
//! texture with the library's `DisplayBlit` (one texel load a pixel, no filter, no
//! blend) instead of an egui textured quad.
//!
//! Why: on llvmpipe a UI frame's cost is its fragments. In a 1280×800 window on the
//! forebody, egui's quad for a 962×800 image cost about 50 ms of CPU a frame (bilinear
//! sampling, dithering and blending per pixel), the panels' fills under it about 60 ms
//! more, and everything else about 24 ms (measured with `--log-frames` under Xvfb). So the
//! image is blitted, and the panels are not filled: the window's clear colour is the
//! panel colour ([`clear_colour`]) and only the part of the image area that no image
//! covers is painted black.

use egui_wgpu::{CallbackResources, CallbackTrait};
use tetcast::gpu::display::DisplayBlit;

/// The blit, kept in egui's callback resources for the paint callbacks.
struct Blit(DisplayBlit);

/// Makes `renderer` able to draw [`ShownImage`]s into its targets of `format`.
pub fn install(
    renderer: &mut egui_wgpu::Renderer,
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
) -> Result<(), String> {
    let blit = DisplayBlit::new(device, format)
        .map_err(|e| format!("cannot draw frames on this device: {e}"))?;
    renderer.callback_resources.insert(Blit(blit));
    Ok(())
}

/// A frame's display texture, bound for drawing.
#[derive(Clone)]
pub struct ShownImage {
    bind_group: wgpu::BindGroup,
}

impl ShownImage {
    /// `texture` (a display texture) bound with the blit of `renderer`, if installed.
    pub fn new(
        renderer: &egui_wgpu::Renderer,
        device: &wgpu::Device,
        texture: &wgpu::Texture,
    ) -> Option<Self> {
        let blit = renderer.callback_resources.get::<Blit>()?;
        Some(Self {
            bind_group: blit.0.bind(device, texture),
        })
    }

    /// The shape that draws this image over `rect` (stretched to it, nearest texel).
    pub fn shape(&self, rect: egui::Rect) -> egui::Shape {
        egui::Shape::Callback(egui_wgpu::Callback::new_paint_callback(
            rect,
            Paint {
                bind_group: self.bind_group.clone(),
            },
        ))
    }
}

struct Paint {
    bind_group: wgpu::BindGroup,
}

impl CallbackTrait for Paint {
    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        // egui set the viewport to the callback's rect and the scissor to its clip.
        if let Some(blit) = resources.get::<Blit>() {
            blit.0.draw(pass, &self.bind_group);
        }
    }
}

/// The window's clear colour: the panels' fill, so that panels need not paint it.
pub fn clear_colour(visuals: &egui::Visuals) -> [f32; 4] {
    visuals.panel_fill.to_normalized_gamma_f32()
}
