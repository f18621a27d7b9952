//! eframe's wgpu device made the way tetcast needs it: Vulkan, the adapter tetcast
//! would pick (`--adapter`, `WGPU_ADAPTER_NAME`, hardware first, else lavapipe), and
//! the limits and features of `GpuContext::device_descriptor`; then the renderer's
//! context wraps that same device (`GpuContext::from_existing`).

use std::sync::Arc;
use tetcast::gpu::device::pick_adapter;
use tetcast::gpu::GpuContext;

/// eframe's wgpu configuration for tetcast's device.
pub fn wgpu_configuration(adapter_name: Option<String>) -> egui_wgpu::WgpuConfiguration {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.instance_descriptor.backends = wgpu::Backends::VULKAN;
    setup.native_adapter_selector = Some(Arc::new(move |adapters, _surface| {
        pick_adapter(adapters.to_vec(), adapter_name.as_deref(), 0).map_err(|e| e.to_string())
    }));
    setup.device_descriptor = Arc::new(|adapter| {
        // An adapter short of tetcast's limits still gets a device for the UI; the
        // renderer's check in `context_of` then says what is missing.
        GpuContext::device_descriptor(adapter).unwrap_or_else(|_| wgpu::DeviceDescriptor {
            label: Some("tetcast viewer (limits too low to render)"),
            ..Default::default()
        })
    });
    egui_wgpu::WgpuConfiguration {
        wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
        ..Default::default()
    }
}

/// The renderer's context on egui's device, or why it cannot render there.
pub fn context_of(state: &egui_wgpu::RenderState) -> Result<GpuContext, String> {
    GpuContext::from_existing(
        state.instance.clone(),
        state.adapter.clone(),
        state.device.clone(),
        state.queue.clone(),
    )
    .map_err(|e| format!("cannot render on eframe's device: {e}"))
}
