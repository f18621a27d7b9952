//! The march stage on the device (shaders/march.wgsl, CPU twin src/gpu/twin/march.rs):
//! one invocation per pixel marches its entries cell to cell, composites front to back
//! and writes premultiplied RGBA and depth; counters (tet steps, step-cap hits, fallback
//! steps, starts, rays) are summed with atomics. Its inputs: the mesh ([`GpuMesh`]), the
//! transfer function as control points ([`GpuTf`]) and the entry lists in the twin's
//! layout ([`GpuEntryLists`]: `W·H + 1` offsets, entries as `(face, t)` pairs).

use crate::film::Image;
use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::layout::{
    CameraUniform, EntryWindowGpu, MarchParamsGpu, MARCH_ADAPTIVE, MARCH_EXACT, MARCH_FIXED,
    MARCH_PREINTEGRATED, WORKGROUP_SIZE,
};
use crate::gpu::mesh_buffers::GpuMesh;
use crate::gpu::mesh_textures::{MeshFetch, MeshTextures};
use crate::gpu::preintegrate::GpuPreintegratedTable;
use crate::gpu::refine::RefinePass;
use crate::gpu::shaders;
use crate::gpu::twin::entries::{EntryLists, EyeStart};
use crate::gpu::twin::integrate::{termination_depth, TfLut, TfTable};
use crate::gpu::twin::preintegrate::TableLayout;
use crate::gpu::twin::Integrator;
use crate::topology::NO_NEIGHBOR;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::OnceLock;

/// The shader file of the march.
pub const SHADER: &str = "march.wgsl";

/// The line of [`SHADER`] naming the integrator its pipeline is built for (any).
const PIPELINE_INTEGRATOR_LINE: &str = "const MARCH_PIPELINE_INTEGRATOR: u32 = 15u;";

/// The integrators a march pipeline is built for, indexed by their `MARCH_*` code.
const INTEGRATORS: usize = 4;

/// The line of [`SHADER`] that turns segment mode on or off.
const SEGMENTS_LINE: &str = "const MARCH_SEGMENTS: bool = false;";

/// The line of [`SHADER`] that picks texel fetches over buffer loads ([`MeshFetch`]).
const TEXTURE_FETCH_LINE: &str = "const MARCH_TEXTURE_FETCH: bool = false;";

/// `MarchParams.pixel_mode` (shaders/march_common.wgsl MARCH_PIXELS_*): the window's
/// pixels, the refinement's anchors, its list (src/gpu/refine.rs).
const PIXELS_ALL: u32 = 0;
const PIXELS_ANCHORS: u32 = 1;
const PIXELS_LISTED: u32 = 2;

/// Bytes of one segment slot: (r, g, b, alpha) and (t_in, t_out, optical depth, live).
pub const SEGMENT_BYTES: u64 = 32;

/// The march pipeline with only `integrator`'s code (a `MARCH_*` code), writing
/// one segment per start when `segments`, reading the mesh as `fetch` says: llvmpipe
/// executes both sides of every branch, so code a pipeline does not need would cost.
fn pipeline_for(
    ctx: &GpuContext,
    integrator: u32,
    segments: bool,
    fetch: MeshFetch,
) -> Result<wgpu::ComputePipeline, GpuError> {
    let source = shaders::resolve(SHADER)?;
    assert!(
        source.contains(PIPELINE_INTEGRATOR_LINE)
            && source.contains(SEGMENTS_LINE)
            && source.contains(TEXTURE_FETCH_LINE),
        "{SHADER} lacks its pipeline integrator, segments or fetch line"
    );
    let source = source
        .replace(
            PIPELINE_INTEGRATOR_LINE,
            &format!("const MARCH_PIPELINE_INTEGRATOR: u32 = {integrator}u;"),
        )
        .replace(
            SEGMENTS_LINE,
            &format!("const MARCH_SEGMENTS: bool = {segments};"),
        )
        .replace(
            TEXTURE_FETCH_LINE,
            &format!(
                "const MARCH_TEXTURE_FETCH: bool = {};",
                fetch == MeshFetch::Texture
            ),
        );
    ctx.compute_pipeline_from_source(SHADER, &source)
}

/// A march's workgroups: given, or read from a buffer on the device.
enum Dispatch<'a> {
    Direct(u32, u32),
    Indirect(&'a wgpu::Buffer),
}

/// Counters of one march, as the shader sums them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MarchCounters {
    pub tet_steps: u64,
    pub step_cap_hits: u64,
    pub fallback_steps: u64,
    /// Entries marched plus eye starts.
    pub starts: u64,
    /// Pixels with at least one start.
    pub rays: u64,
    /// Tet steps by band of rows ([`BandSteps`]).
    pub band_steps: BandSteps,
}

impl MarchCounters {
    /// The counters from the shader's words, in its order (`counters` in march.wgsl).
    pub fn from_words(c: &[u32]) -> Self {
        let mut band_steps = BandSteps::default();
        band_steps
            .0
            .copy_from_slice(&c[SCALAR_COUNTERS..SCALAR_COUNTERS + STEP_BANDS]);
        Self {
            tet_steps: c[0] as u64,
            step_cap_hits: c[1] as u64,
            fallback_steps: c[2] as u64,
            starts: c[3] as u64,
            rays: c[4] as u64,
            band_steps,
        }
    }
}

/// The march's scalar counters (steps, cap hits, fallback steps, starts, rays).
pub const SCALAR_COUNTERS: usize = 5;
/// Bands of rows the march counts steps in: row j of an H-row image is in band
/// ⌊j · STEP_BANDS / H⌋ (shaders/march.wgsl). They are the balancer's work units
/// (src/balance): a rank casts whole bands of a part.
pub const STEP_BANDS: usize = 256;
/// How many u32 counters the march sums: the scalars, then the bands.
pub const COUNTERS: usize = SCALAR_COUNTERS + STEP_BANDS;

/// Tet steps of one march by band of rows ([`STEP_BANDS`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BandSteps(pub [u32; STEP_BANDS]);

impl Default for BandSteps {
    fn default() -> Self {
        Self([0; STEP_BANDS])
    }
}

impl BandSteps {
    /// A pilot frame's band steps (an image `pilot_height` rows high) spread over the
    /// bands of a taller image: each band gets the steps of the pilot row that covers
    /// its middle, shared among the bands that row covers (when the pilot has fewer rows
    /// than bands, most of its bands are empty).
    pub fn resampled(&self, pilot_height: u32) -> [f64; STEP_BANDS] {
        let h = pilot_height.max(1) as usize;
        let pilot_row = |b: usize| ((2 * b + 1) * h / (2 * STEP_BANDS)).min(h - 1);
        let mut sharing = vec![0usize; h];
        for b in 0..STEP_BANDS {
            sharing[pilot_row(b)] += 1;
        }
        // The pilot's band of row j is j · STEP_BANDS / h; a band may hold several rows.
        let mut rows_in_band = [0usize; STEP_BANDS];
        for j in 0..h {
            rows_in_band[j * STEP_BANDS / h] += 1;
        }
        std::array::from_fn(|b| {
            let j = pilot_row(b);
            let band = j * STEP_BANDS / h;
            self.0[band] as f64 / rows_in_band[band] as f64 / sharing[j] as f64
        })
    }

    /// The rows `begin..end` of band `band` in an image `height` rows high (the inverse
    /// of the shader's ⌊j · STEP_BANDS / H⌋).
    pub fn rows(band: usize, height: u32) -> (u32, u32) {
        let first = |b: usize| ((b as u64 * height as u64).div_ceil(STEP_BANDS as u64)) as u32;
        (first(band), first(band + 1))
    }
}

/// Settings of one march.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarchSettings {
    pub integrator: Integrator,
    /// Δt of `Fixed` (already scaled), world units; ignored by `Exact`.
    pub dt: f32,
    /// Stop at this opacity; 1 (or more) turns termination off.
    pub termination: f32,
    /// Most tet steps per ray ([`crate::gpu::twin::step_cap`]).
    pub step_cap: u32,
}

/// The transfer function on the device: one buffer of the control points of `Exact`,
/// `(r, g, b, τ)` per breakpoint, then each breakpoint's `s` in `.x` of a second run of
/// vec4s; and a texture of the lookup table of `Fixed` and `Adaptive` ([`TfLut`]), its
/// entries then its variation W in `.x` of one texel per entry, texel k at
/// (k mod [`LUT_TEXTURE_WIDTH`], k / [`LUT_TEXTURE_WIDTH`]) (march.wgsl tf_lut_texture).
/// `Preintegrated`'s table, made from the buffer on the device, comes with it
/// ([`GpuTf::ensure_preintegrated`]).
pub struct GpuTf {
    pub buffer: wgpu::Buffer,
    pub count: u32,
    pub lut_s0: f32,
    pub lut_per_unit: f32,
    pub lut_count: u32,
    _lut_texture: wgpu::Texture,
    pub lut_view: wgpu::TextureView,
    pub preintegrated: Option<GpuPreintegratedTable>,
}

/// Texels per row of the lookup-table texture (march.wgsl's `& 4095u`, `>> 12u`).
pub const LUT_TEXTURE_WIDTH: u32 = 4096;

impl GpuTf {
    pub fn new(ctx: &GpuContext, table: &TfTable) -> Self {
        let lut = TfLut::new(table);
        let mut data: Vec<[f32; 4]> = table.rgbt.clone();
        data.extend(table.s.iter().map(|&s| [s, 0.0, 0.0, 0.0]));
        let mut texels: Vec<[f32; 4]> = lut.values.clone();
        texels.extend(lut.variation.iter().map(|&w| [w, 0.0, 0.0, 0.0]));
        let rows = (texels.len() as u32).div_ceil(LUT_TEXTURE_WIDTH).max(1);
        texels.resize((rows * LUT_TEXTURE_WIDTH) as usize, [0.0; 4]);
        let size = wgpu::Extent3d {
            width: LUT_TEXTURE_WIDTH,
            height: rows,
            depth_or_array_layers: 1,
        };
        let lut_texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("tf lookup table"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        ctx.queue.write_texture(
            lut_texture.as_image_copy(),
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(LUT_TEXTURE_WIDTH * 16),
                rows_per_image: Some(rows),
            },
            size,
        );
        let lut_view = lut_texture.create_view(&wgpu::TextureViewDescriptor::default());
        Self {
            buffer: ctx.storage_buffer("tf table", bytemuck::cast_slice(&data)),
            count: table.s.len() as u32,
            lut_s0: lut.s0,
            lut_per_unit: lut.per_unit,
            lut_count: lut.values.len() as u32,
            _lut_texture: lut_texture,
            lut_view,
            preintegrated: None,
        }
    }

    /// Builds `Preintegrated`'s table of `layout` from this TF unless it is built.
    pub fn ensure_preintegrated(
        &mut self,
        ctx: &GpuContext,
        layout: TableLayout,
    ) -> Result<(), GpuError> {
        if self.preintegrated.as_ref().map(|t| t.layout) != Some(layout) {
            self.preintegrated = None;
            self.preintegrated = Some(GpuPreintegratedTable::build(ctx, self, layout)?);
        }
        Ok(())
    }
}

/// Per-pixel entry lists on the device, in the twin's layout.
pub struct GpuEntryLists {
    /// `W·H + 1` u32: pixel `p`'s entries are `offsets[p] .. offsets[p + 1]`.
    pub offsets: wgpu::Buffer,
    /// `(face u32, t f32)` pairs.
    pub entries: wgpu::Buffer,
    /// Uniform [`EntryWindowGpu`]: the pixels whose lists `entries` holds.
    pub window: wgpu::Buffer,
    pub width: u32,
    pub height: u32,
}

impl GpuEntryLists {
    /// Uploads lists built on the host (the twin's raster).
    pub fn upload(ctx: &GpuContext, lists: &EntryLists) -> Self {
        let mut offsets = lists.offsets.clone();
        offsets.push(lists.total);
        let pairs: Vec<[u32; 2]> = lists
            .entries
            .iter()
            .map(|e| [e.face, e.t.to_bits()])
            .collect();
        Self {
            offsets: ctx.storage_buffer("entry offsets", bytemuck::cast_slice(&offsets)),
            entries: ctx.storage_buffer("entries", bytemuck::cast_slice(&pairs)),
            window: ctx.uniform_buffer(
                "entry window",
                bytemuck::bytes_of(&EntryWindowGpu::whole(lists.width * lists.height)),
            ),
            width: lists.width,
            height: lists.height,
        }
    }
}

/// The mesh as a march reads it: its buffers, and their texture copies for a
/// texture-fetch pass ([`MeshFetch::Texture`]).
#[derive(Clone, Copy)]
pub struct MarchMesh<'a> {
    pub buffers: &'a GpuMesh,
    pub textures: Option<&'a MeshTextures>,
}

/// The march pipeline and one image's output and uniforms.
pub struct MarchPass {
    /// Indexed by the `MARCH_*` codes; the exact one built with the pass, the others
    /// when a frame first asks for them (each costs llvmpipe a compile).
    pipelines: [OnceLock<wgpu::ComputePipeline>; INTEGRATORS],
    /// The integrator of the last `set_frame`, which picks the pipeline.
    integrator: AtomicU32,
    camera: wgpu::Buffer,
    /// The settings, one copy per `pixel_mode` (the dispatches of one submission see
    /// one value of a buffer): MARCH_PIXELS_ALL, _ANCHORS, _LISTED.
    params: [wgpu::Buffer; 3],
    /// The listed mode's binding of a frame without refinement.
    list_placeholder: wgpu::Buffer,
    rgba: wgpu::Buffer,
    depth: wgpu::Buffer,
    counters: wgpu::Buffer,
    /// Segment mode's output (a 32-byte dummy otherwise), cleared before each window.
    segments: wgpu::Buffer,
    segment_mode: bool,
    /// How the pipelines read the mesh; `placeholder` fills the texture bindings of a
    /// buffer-reading pass.
    fetch: MeshFetch,
    placeholder: Option<MeshTextures>,
    /// The table binding of a pass that does not preintegrate.
    table_placeholder: wgpu::TextureView,
    segment_eye_base: AtomicU32,
    width: u32,
    height: u32,
    grid: [u32; 2],
}

impl MarchPass {
    /// The pipeline and buffers for `width` × `height` images, reading the mesh as
    /// `fetch` says.
    pub fn new(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        fetch: MeshFetch,
    ) -> Result<Self, GpuError> {
        Self::with_mode(ctx, width, height, false, fetch)
    }

    /// A pass that writes one segment per start instead of compositing the pixel
    /// ([`MarchPass::set_segment_slots`] sizes its output).
    pub fn new_segments(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        fetch: MeshFetch,
    ) -> Result<Self, GpuError> {
        Self::with_mode(ctx, width, height, true, fetch)
    }

    fn with_mode(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        segment_mode: bool,
        fetch: MeshFetch,
    ) -> Result<Self, GpuError> {
        let pipelines: [OnceLock<wgpu::ComputePipeline>; INTEGRATORS] = Default::default();
        let _ = pipelines[MARCH_EXACT as usize].set(pipeline_for(
            ctx,
            MARCH_EXACT,
            segment_mode,
            fetch,
        )?);
        let pixels = width as u64 * height as u64;
        let grid = ctx.dispatch_grid("march", pixels.div_ceil(WORKGROUP_SIZE as u64))?;
        let zero_camera = bytemuck::Zeroable::zeroed();
        let zero_params: MarchParamsGpu = bytemuck::Zeroable::zeroed();
        Ok(Self {
            pipelines,
            integrator: AtomicU32::new(MARCH_EXACT),
            camera: ctx.uniform_buffer(
                "march camera",
                bytemuck::bytes_of::<CameraUniform>(&zero_camera),
            ),
            params: [0, 1, 2]
                .map(|_| ctx.uniform_buffer("march params", bytemuck::bytes_of(&zero_params))),
            list_placeholder: ctx.storage_buffer_zeroed("march list placeholder", 16),
            rgba: ctx.storage_buffer_zeroed("march rgba", pixels * 16),
            depth: ctx.storage_buffer_zeroed("march depth", pixels * 4),
            counters: ctx.storage_buffer_zeroed("march counters", COUNTERS as u64 * 4),
            segments: ctx.storage_buffer_zeroed("march segments", SEGMENT_BYTES),
            segment_mode,
            fetch,
            placeholder: (fetch == MeshFetch::Buffer).then(|| MeshTextures::placeholder(ctx)),
            table_placeholder: GpuPreintegratedTable::placeholder(ctx),
            segment_eye_base: AtomicU32::new(0),
            width,
            height,
            grid,
        })
    }

    /// Segment mode: room for `entry_slots` entry segments of one window, then one eye
    /// segment per pixel of a window (`window_pixels`); grows the buffer when needed.
    /// Call before [`MarchPass::set_frame`], which passes the eye slots' base on.
    pub fn set_segment_slots(
        &mut self,
        ctx: &GpuContext,
        entry_slots: u64,
        window_pixels: u64,
    ) -> Result<(), GpuError> {
        assert!(self.segment_mode, "not a segment pass");
        let bytes = (entry_slots + window_pixels).max(1) * SEGMENT_BYTES;
        let max = ctx.limits.max_storage_buffer_binding_size;
        if bytes > max || entry_slots > u32::MAX as u64 {
            return Err(GpuError::BufferTooLarge {
                what: "march segments".into(),
                bytes,
                max,
            });
        }
        if self.segments.size() < bytes {
            self.segments = ctx.storage_buffer_zeroed("march segments", bytes);
        }
        self.segment_eye_base
            .store(entry_slots as u32, Ordering::Relaxed);
        Ok(())
    }

    /// The segment slots of the last window marched (segment mode).
    pub fn segments(&self) -> &wgpu::Buffer {
        &self.segments
    }

    /// Writes the uniforms of one march: `camera` must be of this pass's size. Builds
    /// the integrator's pipeline the first time it is asked for (the error is that).
    pub fn set_frame(
        &self,
        ctx: &GpuContext,
        camera: &CameraUniform,
        tf: &GpuTf,
        eye: Option<EyeStart>,
        settings: &MarchSettings,
    ) -> Result<(), GpuError> {
        assert_eq!(
            (camera.width, camera.height),
            (self.width, self.height),
            "camera size vs march pass size"
        );
        let integrator = match settings.integrator {
            Integrator::Exact => MARCH_EXACT,
            Integrator::Fixed { .. } => MARCH_FIXED,
            Integrator::Adaptive { .. } => MARCH_ADAPTIVE,
            Integrator::Preintegrated { .. } => MARCH_PREINTEGRATED,
        };
        let table = match settings.integrator {
            Integrator::Preintegrated { size } => {
                let table = tf.preintegrated.as_ref().map(|t| t.layout);
                let Some(layout) = table.filter(|l| l.size == size) else {
                    return Err(GpuError::Pipeline {
                        label: SHADER.into(),
                        message: format!(
                            "a preintegrated march needs the TF's {size}² table \
                             (GpuTf::ensure_preintegrated)"
                        ),
                    });
                };
                Some(layout)
            }
            _ => None,
        };
        let slot = &self.pipelines[integrator as usize];
        if slot.get().is_none() {
            let _ = slot.set(pipeline_for(
                ctx,
                integrator,
                self.segment_mode,
                self.fetch,
            )?);
        }
        let dt = settings.dt;
        let params = MarchParamsGpu {
            termination_depth: termination_depth(settings.termination),
            step_cap: settings.step_cap,
            tf_count: tf.count,
            eye_tet: eye.map_or(NO_NEIGHBOR, |e| e.tet),
            eye_s: eye.map_or(0.0, |e| e.s),
            integrator,
            dt,
            workgroups_x: self.grid[0],
            lut_s0: tf.lut_s0,
            lut_per_unit: tf.lut_per_unit,
            lut_count: tf.lut_count,
            segment_eye_base: self.segment_eye_base.load(Ordering::Relaxed),
            preint_size: table.map_or(0, |t| t.size),
            preint_lengths: table.map_or(0, |t| t.lengths),
            preint_s0: table.map_or(0.0, |t| t.s0),
            preint_per_unit: table.map_or(0.0, |t| t.per_unit),
            preint_l_max: table.map_or(0.0, |t| t.l_max),
            pixel_mode: PIXELS_ALL,
            preint_pad1: 0,
            preint_pad2: 0,
        };
        self.integrator.store(integrator, Ordering::Relaxed);
        ctx.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(camera));
        for (mode, buffer) in self.params.iter().enumerate() {
            let params = MarchParamsGpu {
                pixel_mode: mode as u32,
                ..params
            };
            ctx.queue
                .write_buffer(buffer, 0, bytemuck::bytes_of(&params));
        }
        Ok(())
    }

    /// How this pass reads the mesh.
    pub fn fetch(&self) -> MeshFetch {
        self.fetch
    }

    /// Records the counter reset and the march of the lists' window into `encoder`.
    pub fn encode(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        mesh: MarchMesh,
        tf: &GpuTf,
        lists: &GpuEntryLists,
    ) {
        let pixels = self.width * self.height;
        self.encode_window(ctx, encoder, mesh, tf, lists, true, pixels);
    }

    /// Records the march of the lists' window into `encoder`, after resetting the
    /// counters when `clear_counters` (the first window of a frame; later ones add up);
    /// the dispatch covers the window's `window_pixels` pixels.
    #[allow(clippy::too_many_arguments)]
    pub fn encode_window(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        mesh: MarchMesh,
        tf: &GpuTf,
        lists: &GpuEntryLists,
        clear_counters: bool,
        window_pixels: u32,
    ) {
        if clear_counters {
            encoder.clear_buffer(&self.counters, 0, None);
        }
        if self.segment_mode {
            // Only the slots a window can use: its entries', then the eye slots.
            let eye_base = self.segment_eye_base.load(Ordering::Relaxed) as u64;
            let bytes =
                ((eye_base + window_pixels as u64) * SEGMENT_BYTES).min(self.segments.size());
            encoder.clear_buffer(&self.segments, 0, Some(bytes));
        }
        // The window's pixels only (march.wgsl counts from its first).
        let [x, y] = crate::gpu::entries::window_grid(self.grid[0], window_pixels);
        self.encode_dispatch(
            ctx,
            encoder,
            mesh,
            tf,
            lists,
            PIXELS_ALL,
            &self.list_placeholder,
            Dispatch::Direct(x, y),
        );
    }

    /// Records a refined march of the whole image (one window of lists, not segment
    /// mode; src/gpu/refine.rs): the counter reset, the anchors' march, the decision and
    /// the march of the pixels it listed.
    pub fn encode_refined(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        mesh: MarchMesh,
        tf: &GpuTf,
        lists: &GpuEntryLists,
        refine: &RefinePass,
    ) {
        assert!(!self.segment_mode, "segments are not refined");
        encoder.clear_buffer(&self.counters, 0, None);
        let anchors = crate::film::refine::anchor_count(self.width, self.height) as u32;
        let [x, y] = crate::gpu::entries::window_grid(self.grid[0], anchors);
        let list = refine.list();
        self.encode_dispatch(
            ctx,
            encoder,
            mesh,
            tf,
            lists,
            PIXELS_ANCHORS,
            list,
            Dispatch::Direct(x, y),
        );
        refine.encode(ctx, encoder, &lists.offsets, &self.rgba, &self.depth);
        self.encode_dispatch(
            ctx,
            encoder,
            mesh,
            tf,
            lists,
            PIXELS_LISTED,
            list,
            Dispatch::Indirect(refine.dispatch()),
        );
    }

    /// The march's workgroups along x (`MarchParams.workgroups_x`).
    pub fn workgroups_x(&self) -> u32 {
        self.grid[0]
    }

    #[allow(clippy::too_many_arguments)]
    fn encode_dispatch(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        mesh: MarchMesh,
        tf: &GpuTf,
        lists: &GpuEntryLists,
        mode: u32,
        list: &wgpu::Buffer,
        dispatch: Dispatch,
    ) {
        assert_eq!(
            (lists.width, lists.height),
            (self.width, self.height),
            "entry lists size vs march pass size"
        );
        let integrator = self.integrator.load(Ordering::Relaxed);
        let pipeline = self.pipelines[integrator as usize]
            .get()
            .expect("set_frame built this integrator's pipeline");
        let textures = match self.fetch {
            MeshFetch::Texture => mesh
                .textures
                .expect("a texture-fetch march needs the mesh textures"),
            MeshFetch::Buffer => self.placeholder.as_ref().expect("made with the pass"),
        };
        let mesh = mesh.buffers;
        let views = textures.views();
        let bind_group = ctx.bind_group_with_textures_then(
            "march",
            pipeline,
            &[
                &self.camera,
                &self.params[mode as usize],
                &mesh.points,
                &mesh.tets,
                &mesh.neighbors,
                &mesh.exterior_faces,
                &tf.buffer,
                &lists.offsets,
                &lists.entries,
                &self.rgba,
                &self.depth,
                &self.counters,
                &lists.window,
                &self.segments,
            ],
            &[
                views[0],
                views[1],
                views[2],
                tf.preintegrated
                    .as_ref()
                    .filter(|_| integrator == MARCH_PREINTEGRATED)
                    .map_or(&self.table_placeholder, |t| &t.view),
                &tf.lut_view,
            ],
            &[list],
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("march"),
            timestamp_writes: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        match dispatch {
            Dispatch::Direct(x, y) => pass.dispatch_workgroups(x, y, 1),
            Dispatch::Indirect(buffer) => pass.dispatch_workgroups_indirect(buffer, 0),
        }
    }

    /// Encodes, submits and waits for one march.
    pub fn run(
        &self,
        ctx: &GpuContext,
        mesh: MarchMesh,
        tf: &GpuTf,
        lists: &GpuEntryLists,
    ) -> Result<(), GpuError> {
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("march"),
            });
        self.encode(ctx, &mut encoder, mesh, tf, lists);
        ctx.submit_and_wait(encoder)
    }

    /// The last march's image (depth +∞ where nothing was integrated).
    pub fn read_image(&self, ctx: &GpuContext) -> Result<Image, GpuError> {
        let pixels = self.width as usize * self.height as usize;
        let rgba = ctx.read_buffer("march rgba", &self.rgba, pixels as u64 * 16)?;
        let depth = ctx.read_buffer("march depth", &self.depth, pixels as u64 * 4)?;
        let mut image = Image::new(self.width, self.height);
        image.rgba = bytemuck::pod_collect_to_vec(&rgba);
        image.depth = bytemuck::pod_collect_to_vec::<u8, f32>(&depth)
            .into_iter()
            .map(|d| if d >= f32::MAX { f32::INFINITY } else { d })
            .collect();
        Ok(image)
    }

    /// Premultiplied RGBA, one `vec4<f32>` per pixel.
    pub fn rgba(&self) -> &wgpu::Buffer {
        &self.rgba
    }

    /// Depth, one f32 per pixel (`f32::MAX` where nothing was integrated).
    pub fn depth(&self) -> &wgpu::Buffer {
        &self.depth
    }

    /// The counters ([`MarchCounters`]' order), u32 each.
    pub fn counters(&self) -> &wgpu::Buffer {
        &self.counters
    }

    /// The last march's counters.
    pub fn read_counters(&self, ctx: &GpuContext) -> Result<MarchCounters, GpuError> {
        let c = ctx.read_u32s("march counters", &self.counters, COUNTERS)?;
        Ok(MarchCounters::from_words(&c))
    }
}
