//! The wgpu device: Vulkan, a hardware adapter when there is one, else lavapipe; the
//! limits tetcast's shaders need, requested from the adapter's own; and the small helpers
//! every pass uses (pipelines under an error scope, storage buffers, readback).

use crate::gpu::layout::WORKGROUP_SIZE;
use crate::gpu::shaders::{self, ShaderError, ENTRY_POINT};
use std::sync::mpsc;
use wgpu::util::DeviceExt;

/// Environment variable choosing the adapter by name (as `--adapter` does).
pub const ADAPTER_ENV: &str = "WGPU_ADAPTER_NAME";

/// The most storage buffers any tetcast shader binds in one stage (the march will bind
/// the most); tests/gpu_shaders.rs checks every shader stays within it.
pub const STORAGE_BUFFERS_PER_STAGE: u32 = 12;

/// Why no usable device was made, or a GPU operation failed.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no Vulkan adapter found (install Mesa's lavapipe, Debian package \
         mesa-vulkan-drivers, or a vendor Vulkan driver)"
    )]
    NoAdapter,
    #[error("no Vulkan adapter's name contains \"{wanted}\"; available: {available}")]
    NoMatchingAdapter { wanted: String, available: String },
    #[error(
        "adapter \"{adapter}\" allows {available} for {limit}, tetcast needs at least {needed}"
    )]
    LimitTooLow {
        adapter: String,
        limit: &'static str,
        needed: u64,
        available: u64,
    },
    #[error("the device on adapter \"{adapter}\" lacks features tetcast needs: {missing:?}")]
    MissingFeatures {
        adapter: String,
        missing: wgpu::Features,
    },
    #[error("adapter \"{adapter}\" refused the device: {source}")]
    RequestDevice {
        adapter: String,
        source: wgpu::RequestDeviceError,
    },
    #[error(transparent)]
    Shader(#[from] ShaderError),
    #[error("creating pipeline \"{label}\": {message}")]
    Pipeline { label: String, message: String },
    #[error("waiting for the device: {0}")]
    Poll(#[from] wgpu::PollError),
    #[error("reading back \"{label}\": {message}")]
    Readback { label: String, message: String },
    #[error("{what} needs {needed} workgroups, more than a {max} × {max} dispatch grid holds")]
    DispatchTooLarge {
        what: &'static str,
        needed: u64,
        max: u32,
    },
    #[error("{what} needs {bytes} bytes, more than the {max} one storage binding allows")]
    BufferTooLarge { what: String, bytes: u64, max: u64 },
}

/// Makes sure `XDG_RUNTIME_DIR` names a private folder before the Vulkan instance is
/// created (Mesa's loader warns and some WSI paths fail without one). Sets it to
/// `$TMPDIR/tetcast-xdg-runtime` (mode 0700) when unset or missing; call it early,
/// while the program (or test) is still single-threaded.
pub fn ensure_runtime_dir() {
    use std::os::unix::fs::{DirBuilderExt, PermissionsExt};
    let current = std::env::var_os("XDG_RUNTIME_DIR");
    if current
        .as_ref()
        .is_some_and(|d| std::path::Path::new(d).is_dir())
    {
        return;
    }
    let dir = std::env::temp_dir().join("tetcast-xdg-runtime");
    // Errors surface when Vulkan starts; an existing folder is fine.
    let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
    std::env::set_var("XDG_RUNTIME_DIR", &dir);
}

/// The device tetcast renders with, and what it was given. Clones share the device
/// (wgpu's handles are reference counted): the parts of a partitioned frame use one.
#[derive(Clone)]
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// The limits the device was created with (= what it enforces).
    pub limits: wgpu::Limits,
}

/// Preference among adapter kinds: hardware first, the CPU adapter last.
fn rank(device_type: wgpu::DeviceType) -> u8 {
    match device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// The adapter tetcast renders on among `adapters`: the one whose name contains
/// `adapter_name` (case-insensitive), else the one named by `WGPU_ADAPTER_NAME`, else the
/// best kind (discrete, integrated, virtual, then CPU); the `nth` (modulo their number)
/// of the best adapters of equal kind.
pub fn pick_adapter(
    mut adapters: Vec<wgpu::Adapter>,
    adapter_name: Option<&str>,
    nth: usize,
) -> Result<wgpu::Adapter, GpuError> {
    if adapters.is_empty() {
        return Err(GpuError::NoAdapter);
    }
    let wanted = adapter_name
        .map(str::to_string)
        .or_else(|| std::env::var(ADAPTER_ENV).ok().filter(|s| !s.is_empty()));
    if let Some(wanted) = &wanted {
        let needle = wanted.to_lowercase();
        let available = adapters
            .iter()
            .map(|a| {
                let i = a.get_info();
                format!("\"{}\" ({:?})", i.name, i.device_type)
            })
            .collect::<Vec<_>>()
            .join(", ");
        adapters.retain(|a| a.get_info().name.to_lowercase().contains(&needle));
        if adapters.is_empty() {
            return Err(GpuError::NoMatchingAdapter {
                wanted: wanted.clone(),
                available,
            });
        }
    }
    // Stable: among equals, the driver's order decides.
    adapters.sort_by_key(|a| rank(a.get_info().device_type));
    let best = rank(adapters[0].get_info().device_type);
    let equals = adapters
        .iter()
        .take_while(|a| rank(a.get_info().device_type) == best)
        .count();
    Ok(adapters.swap_remove(nth % equals))
}

/// The optional device features tetcast's shaders use: none.
pub const REQUIRED_FEATURES: wgpu::Features = wgpu::Features::empty();

/// The limits tetcast requests: wgpu's defaults, with the storage and compute limits
/// raised to the adapter's own (checked against what the shaders need).
pub fn required_limits(
    info: &wgpu::AdapterInfo,
    adapter: &wgpu::Limits,
) -> Result<wgpu::Limits, GpuError> {
    let check = |limit: &'static str, needed: u64, available: u64| {
        if available < needed {
            Err(GpuError::LimitTooLow {
                adapter: info.name.clone(),
                limit,
                needed,
                available,
            })
        } else {
            Ok(())
        }
    };
    check(
        "max_storage_buffers_per_shader_stage",
        STORAGE_BUFFERS_PER_STAGE as u64,
        adapter.max_storage_buffers_per_shader_stage as u64,
    )?;
    check(
        "max_compute_invocations_per_workgroup",
        WORKGROUP_SIZE as u64,
        adapter.max_compute_invocations_per_workgroup as u64,
    )?;
    check(
        "max_compute_workgroup_size_x",
        WORKGROUP_SIZE as u64,
        adapter.max_compute_workgroup_size_x as u64,
    )?;
    let defaults = wgpu::Limits::default();
    Ok(wgpu::Limits {
        max_storage_buffers_per_shader_stage: adapter.max_storage_buffers_per_shader_stage,
        max_storage_buffer_binding_size: adapter.max_storage_buffer_binding_size,
        max_buffer_size: adapter.max_buffer_size,
        max_compute_workgroups_per_dimension: adapter.max_compute_workgroups_per_dimension,
        // The march's mesh textures grow with the mesh (src/gpu/mesh_textures.rs).
        max_texture_dimension_2d: adapter.max_texture_dimension_2d,
        max_compute_invocations_per_workgroup: defaults
            .max_compute_invocations_per_workgroup
            .max(WORKGROUP_SIZE),
        max_compute_workgroup_size_x: defaults.max_compute_workgroup_size_x.max(WORKGROUP_SIZE),
        ..defaults
    })
}

impl GpuContext {
    /// Opens a device on the Vulkan adapter whose name contains `adapter_name`
    /// (case-insensitive), else on the one named by `WGPU_ADAPTER_NAME`, else the best:
    /// discrete, integrated, virtual, then CPU (lavapipe).
    pub fn new(adapter_name: Option<&str>) -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async(adapter_name, 0))
    }

    /// As [`GpuContext::new`], on the `nth` (modulo their number) of the best adapters of
    /// equal kind: MPI rank `local_rank` of a node opens `local_rank mod n_adapters`, so
    /// a multi-GPU node uses them all.
    pub fn new_nth(adapter_name: Option<&str>, nth: usize) -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async(adapter_name, nth))
    }

    async fn new_async(adapter_name: Option<&str>, nth: usize) -> Result<Self, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapters = instance.enumerate_adapters(wgpu::Backends::VULKAN).await;
        let adapter = pick_adapter(adapters, adapter_name, nth)?;
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&Self::device_descriptor(&adapter)?)
            .await
            .map_err(|source| GpuError::RequestDevice {
                adapter: info.name.clone(),
                source,
            })?;
        Self::from_existing(instance, adapter, device, queue)
    }

    /// The device tetcast asks of `adapter`: no optional features, and the limits of
    /// [`required_limits`]. A program that makes the device itself (the viewer, through
    /// eframe) requests this one and then calls [`GpuContext::from_existing`].
    pub fn device_descriptor(
        adapter: &wgpu::Adapter,
    ) -> Result<wgpu::DeviceDescriptor<'static>, GpuError> {
        Ok(wgpu::DeviceDescriptor {
            label: Some("tetcast"),
            required_features: REQUIRED_FEATURES,
            required_limits: required_limits(&adapter.get_info(), &adapter.limits())?,
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        })
    }

    /// Wraps a device made elsewhere (e.g. by eframe), after checking that it enforces
    /// limits at least those tetcast needs ([`required_limits`] of its adapter, except
    /// the storage sizes, which are checked per mesh against what the device allows)
    /// and has [`REQUIRED_FEATURES`].
    pub fn from_existing(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
        device: wgpu::Device,
        queue: wgpu::Queue,
    ) -> Result<Self, GpuError> {
        let info = adapter.get_info();
        let limits = device.limits();
        let missing = REQUIRED_FEATURES - device.features();
        if !missing.is_empty() {
            return Err(GpuError::MissingFeatures {
                adapter: info.name.clone(),
                missing,
            });
        }
        // The shader limits must be met by the device itself, not only its adapter.
        required_limits(&info, &limits)?;
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
            info,
            limits,
        })
    }

    /// One line naming the adapter: name, type, backend, driver.
    pub fn describe(&self) -> String {
        let i = &self.info;
        format!(
            "{} ({:?}, {:?}, driver {} {})",
            i.name, i.device_type, i.backend, i.driver, i.driver_info
        )
    }

    /// A compute pipeline from resolved WGSL `source`, entry point `main`, its bind group
    /// layouts derived from the shader; validation errors come back as `Err`.
    pub fn compute_pipeline_from_source(
        &self,
        label: &str,
        source: &str,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        self.pipeline_from_source(label, source, |module| {
            self.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(label),
                    layout: None,
                    module,
                    entry_point: Some(ENTRY_POINT),
                    compilation_options: Default::default(),
                    cache: None,
                })
        })
    }

    /// Whatever `build` makes from the shader module of resolved WGSL `source`, with the
    /// validation errors of both (wgpu reports them asynchronously) as `Err`.
    pub fn pipeline_from_source<T>(
        &self,
        label: &str,
        source: &str,
        build: impl FnOnce(&wgpu::ShaderModule) -> T,
    ) -> Result<T, GpuError> {
        pipeline_from_source(&self.device, label, source, build)
    }

    /// The compute pipeline of the entry-point file `name` in `shaders/`.
    pub fn compute_pipeline(&self, name: &str) -> Result<wgpu::ComputePipeline, GpuError> {
        self.compute_pipeline_from_source(name, &shaders::resolve(name)?)
    }

    /// A storage buffer holding `contents` (at least 4 bytes: bindings cannot be empty),
    /// readable back with [`GpuContext::read_buffer`].
    pub fn storage_buffer(&self, label: &str, contents: &[u8]) -> wgpu::Buffer {
        let padded;
        let contents = if contents.len() < 4 {
            padded = [contents, &[0u8; 4][contents.len()..]].concat();
            &padded[..]
        } else {
            contents
        };
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// A zeroed storage buffer of `bytes` bytes (at least 4).
    pub fn storage_buffer_zeroed(&self, label: &str, bytes: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(4).next_multiple_of(4),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST
                | wgpu::BufferUsages::INDIRECT,
            mapped_at_creation: false,
        })
    }

    /// A uniform buffer holding `contents`, rewritable with `queue.write_buffer`.
    pub fn uniform_buffer(&self, label: &str, contents: &[u8]) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// A bind group for group 0 of `pipeline`, binding i = `buffers[i]` (whole buffers).
    pub fn bind_group(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        self.bind_group_with_textures(label, pipeline, buffers, &[])
    }

    /// [`GpuContext::bind_group`] with `textures` bound after the buffers, at bindings
    /// `buffers.len()` onwards.
    pub fn bind_group_with_textures(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        buffers: &[&wgpu::Buffer],
        textures: &[&wgpu::TextureView],
    ) -> wgpu::BindGroup {
        self.bind_group_with_textures_then(label, pipeline, buffers, textures, &[])
    }

    /// [`GpuContext::bind_group_with_textures`] with `more_buffers` bound after the
    /// textures.
    pub fn bind_group_with_textures_then(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        buffers: &[&wgpu::Buffer],
        textures: &[&wgpu::TextureView],
        more_buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        let buffer_entries = buffers.iter().map(|b| b.as_entire_binding());
        let texture_entries = textures
            .iter()
            .map(|&t| wgpu::BindingResource::TextureView(t));
        let more_entries = more_buffers.iter().map(|b| b.as_entire_binding());
        let entries: Vec<wgpu::BindGroupEntry> = buffer_entries
            .chain(texture_entries)
            .chain(more_entries)
            .enumerate()
            .map(|(i, resource)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource,
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    }

    /// A 2-D workgroup grid of at least `workgroups` workgroups.
    pub fn dispatch_grid(&self, what: &'static str, workgroups: u64) -> Result<[u32; 2], GpuError> {
        let max = self.limits.max_compute_workgroups_per_dimension.max(1);
        let x = workgroups.clamp(1, max as u64);
        let y = workgroups.div_ceil(x).max(1);
        if y > max as u64 {
            return Err(GpuError::DispatchTooLarge {
                what,
                needed: workgroups,
                max,
            });
        }
        Ok([x as u32, y as u32])
    }

    /// Submits `encoder` and waits until the device has finished it.
    pub fn submit_and_wait(&self, encoder: wgpu::CommandEncoder) -> Result<(), GpuError> {
        let index = self.queue.submit([encoder.finish()]);
        self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: None,
        })?;
        Ok(())
    }

    /// [`GpuContext::submit_and_wait`] that runs `idle` every `slice` of waiting, so that
    /// the host can do other work (MPI progress, src/dist/stream.rs) while the device
    /// computes. The wait between calls blocks on the device's fence, so it does not spin.
    pub fn submit_and_wait_idle(
        &self,
        encoder: wgpu::CommandEncoder,
        slice: std::time::Duration,
        idle: &mut dyn FnMut(),
    ) -> Result<(), GpuError> {
        let index = self.queue.submit([encoder.finish()]);
        loop {
            match self.device.poll(wgpu::PollType::Wait {
                submission_index: Some(index.clone()),
                timeout: Some(slice),
            }) {
                Ok(_) => return Ok(()),
                Err(wgpu::PollError::Timeout) => idle(),
                Err(e) => return Err(e.into()),
            }
        }
    }

    /// Copies `bytes` bytes from the start of `buffer` (a COPY_SRC buffer) to the host,
    /// after all work submitted so far. `bytes` is rounded up to 4 for the copy.
    pub fn read_buffer(
        &self,
        label: &str,
        buffer: &wgpu::Buffer,
        bytes: u64,
    ) -> Result<Vec<u8>, GpuError> {
        self.read_buffer_range(label, buffer, 0, bytes)
    }

    /// [`GpuContext::read_buffer`] of the `bytes` bytes from `offset` (a multiple of 4).
    pub fn read_buffer_range(
        &self,
        label: &str,
        buffer: &wgpu::Buffer,
        offset: u64,
        bytes: u64,
    ) -> Result<Vec<u8>, GpuError> {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        let readback = self.record_readback(label, &mut encoder, &[(buffer, offset, bytes)]);
        self.submit_and_wait(encoder)?;
        Ok(readback.read()?.remove(0))
    }

    /// Records into `encoder` copies of the ranges `(buffer, offset, bytes)` (offsets
    /// multiples of 4) to one staging buffer, mapped once the encoder's submission has
    /// run: a frame's results come back with the submission that made them, one wait.
    /// Read them with [`Readback::read`] after submitting and waiting.
    pub fn record_readback(
        &self,
        label: &str,
        encoder: &mut wgpu::CommandEncoder,
        sources: &[(&wgpu::Buffer, u64, u64)],
    ) -> Readback {
        let mut ranges = Vec::with_capacity(sources.len());
        let mut at = 0;
        for &(_, _, bytes) in sources {
            ranges.push((at, bytes));
            at += bytes.next_multiple_of(4).max(4);
        }
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback staging"),
            size: at.max(4),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        for (&(buffer, offset, bytes), &(to, _)) in sources.iter().zip(&ranges) {
            let copy_bytes = bytes.next_multiple_of(4).max(4);
            encoder.copy_buffer_to_buffer(buffer, offset, &staging, to, copy_bytes);
        }
        let (sender, receiver) = mpsc::channel();
        encoder.map_buffer_on_submit(&staging, wgpu::MapMode::Read, .., move |result| {
            // The receiver outlives the wait after the submit; a failed send cannot happen.
            let _ = sender.send(result);
        });
        Readback {
            label: label.to_string(),
            staging,
            ranges,
            receiver,
        }
    }

    /// [`GpuContext::read_buffer`] as `u32` values.
    pub fn read_u32s(
        &self,
        label: &str,
        buffer: &wgpu::Buffer,
        count: usize,
    ) -> Result<Vec<u32>, GpuError> {
        let bytes = self.read_buffer(label, buffer, count as u64 * 4)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}

/// Buffer ranges copied out by a submission ([`GpuContext::record_readback`]).
pub struct Readback {
    label: String,
    staging: wgpu::Buffer,
    /// Each range's offset in `staging` and its bytes.
    ranges: Vec<(u64, u64)>,
    receiver: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

impl Readback {
    /// The ranges' bytes, in the order recorded; after the submission has been waited on.
    pub fn read(self) -> Result<Vec<Vec<u8>>, GpuError> {
        let readback_error = |message: String| GpuError::Readback {
            label: self.label.clone(),
            message,
        };
        self.receiver
            .recv()
            .map_err(|_| readback_error("the map callback never ran".into()))?
            .map_err(|e| readback_error(e.to_string()))?;
        let view = self
            .staging
            .get_mapped_range(..)
            .map_err(|e| readback_error(e.to_string()))?;
        let out = self
            .ranges
            .iter()
            .map(|&(at, bytes)| view[at as usize..(at + bytes) as usize].to_vec())
            .collect();
        drop(view);
        self.staging.unmap();
        Ok(out)
    }
}

/// [`GpuContext::pipeline_from_source`] on a bare device (a UI's, before or without a
/// renderer's context).
pub fn pipeline_from_source<T>(
    device: &wgpu::Device,
    label: &str,
    source: &str,
    build: impl FnOnce(&wgpu::ShaderModule) -> T,
) -> Result<T, GpuError> {
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let built = build(&module);
    match pollster::block_on(scope.pop()) {
        None => Ok(built),
        Some(error) => Err(GpuError::Pipeline {
            label: label.to_string(),
            message: error.to_string(),
        }),
    }
}
