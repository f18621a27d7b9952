//! The whole GPU frame: upload once (view-independent), then per frame visible faces →
//! entry count and scan → the one 12-byte readback (the total, two overflow flags) →
//! fill and sort → march → one readback of the image (RGBA, depth and the march's
//! counters in one staging buffer). The raster's buffers feed the march's bind group
//! directly; nothing else crosses to the host. [`GpuRenderer::render`] submits
//! everything after the total at once (the way a user's frame runs);
//! [`GpuRenderer::render_instrumented`] waits after each stage so each can be timed on
//! the CPU (lavapipe's timestamps do not time compute work).

use crate::camera::Camera;
use crate::film::Image;
use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::entries::{Entries, EntriesError, EntriesPipelines};
use crate::gpu::layout::{CameraUniform, EntryWindowGpu};
use crate::gpu::march::{
    BandSteps, GpuEntryLists, GpuTf, MarchCounters, MarchPass, MarchSettings, COUNTERS,
    SEGMENT_BYTES,
};
use crate::gpu::mesh_buffers::{GpuMesh, MeshArrays, MeshBuffersError};
use crate::gpu::mesh_textures::{MeshFetch, MeshTextures, MESH_TEXTURE_WIDTH};
use crate::gpu::refine::{RefineCounts, RefinePass};
use crate::gpu::skip::{ActiveSet, SkipPipelines};
use crate::gpu::twin::entries::{EyeLocator, EyeStart};
use crate::gpu::twin::integrate::TfTable;
use crate::gpu::twin::preintegrate::{MeshExtent, TableLayout};
use crate::gpu::twin::skip::{active_arrays, active_tets, ZeroIntervals};
use crate::gpu::twin::{base_dt_of, step_cap, v3, Integrator, DEFAULT_TERMINATION};
use crate::gpu::visible_faces::{VisibleFaces, VisibleFacesPipelines};
use crate::mesh::TetMesh;
use crate::topology::Topology;
use crate::transfer::TransferFunction;
use glam::Vec3;
use std::time::Instant;

mod frame;
mod segments;
pub use segments::{RaySegment, SegmentStream, IDLE_SLICE};

/// Why a GPU frame (or the renderer) could not be made.
#[derive(Debug, thiserror::Error)]
pub enum GpuRenderError {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Mesh(#[from] MeshBuffersError),
    #[error(transparent)]
    Entries(#[from] EntriesError),
    #[error(
        "the mesh ({tets} tets, {points} points) does not fit the device's textures \
         ({max} rows of {width} texels): use --mesh-fetch buffer",
        width = MESH_TEXTURE_WIDTH
    )]
    TexturesTooLarge { tets: u32, points: u32, max: u32 },
    /// The frame was given up between two windows ([`GpuRenderer::set_cancel`]).
    #[error("the frame was given up for a newer one")]
    Cancelled,
}

/// Asked between the windows of a frame whether to give it up
/// ([`GpuRenderer::set_cancel`]).
pub type CancelCheck = std::sync::Arc<dyn Fn() -> bool + Send + Sync>;

/// Settings of one GPU frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpuRenderOptions {
    pub integrator: Integrator,
    /// Stop a ray once A reaches this; 1 (or more) turns termination off.
    pub termination: f32,
}

impl Default for GpuRenderOptions {
    fn default() -> Self {
        Self {
            integrator: Integrator::Exact,
            termination: DEFAULT_TERMINATION,
        }
    }
}

/// Wall-clock seconds of one frame's stages. The instrumented variant fills the four
/// stages (each minus the fixed cost of one empty submit and wait); the plain one only
/// `frame`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GpuStageSeconds {
    pub visible_faces: Option<f64>,
    /// Count, scan, total readback, fill and sort.
    pub raster: Option<f64>,
    pub march: Option<f64>,
    pub readback: Option<f64>,
    /// The whole frame: camera write through the image on the host (eye location too).
    pub frame: f64,
}

/// Counts and times of one GPU frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GpuFrameStats {
    pub pixels: u64,
    /// Pixels with at least one start.
    pub rays: u64,
    /// Entries in the lists (the raster's total).
    pub entries: u64,
    /// Entries marched plus eye starts (fewer than `entries` when rays terminate early).
    pub starts: u64,
    pub tet_steps: u64,
    pub step_cap_hits: u64,
    pub fallback_steps: u64,
    /// Entry-list overflows that forced a retry: always 0, the lists are counted first.
    pub entry_retries: u64,
    /// Windows the entry lists were built and marched in: 1 unless they exceed one
    /// storage binding (src/gpu/entries.rs).
    pub entry_tiles: u64,
    /// Whether the eye was found inside the mesh (perspective only).
    pub eye_inside: bool,
    /// A part frame that did no work: its box is outside the view, or (with skipping)
    /// its TF makes every tet transparent ([`GpuRenderer::set_culling`]).
    pub culled: bool,
    /// `tet_steps` by band of rows (src/gpu/march.rs `STEP_BANDS`).
    pub band_steps: BandSteps,
    /// Times this frame ran the view-dependent preparation (visible faces, the raster's
    /// count and scan): 1, or 0 for a task that marched lists an earlier task of the
    /// same frame built ([`GpuRenderer::share_lists`]) and for a culled part.
    pub list_builds: u64,
    /// With refinement ([`GpuRenderer::set_refinement`]): the pixels marched as anchors,
    /// marched after the decision and interpolated; `None` when the frame marched every
    /// pixel.
    pub refine: Option<RefineCounts>,
    pub seconds: GpuStageSeconds,
}

impl GpuFrameStats {
    /// The counters and times of several frames added up (a part cast as several tasks);
    /// `culled` when every one was, `eye_inside` when any was.
    pub fn sum<'a>(frames: impl Iterator<Item = &'a GpuFrameStats>) -> Self {
        let mut total = Self::default();
        let mut any = false;
        let mut all_culled = true;
        let add = |a: &mut Option<f64>, b: Option<f64>| {
            if let Some(b) = b {
                *a = Some(a.unwrap_or(0.0) + b);
            }
        };
        for f in frames {
            any = true;
            all_culled &= f.culled;
            total.pixels = total.pixels.max(f.pixels);
            total.rays += f.rays;
            total.entries += f.entries;
            total.starts += f.starts;
            total.tet_steps += f.tet_steps;
            total.step_cap_hits += f.step_cap_hits;
            total.fallback_steps += f.fallback_steps;
            total.entry_retries += f.entry_retries;
            total.entry_tiles += f.entry_tiles;
            total.list_builds += f.list_builds;
            total.eye_inside |= f.eye_inside;
            for (t, b) in total.band_steps.0.iter_mut().zip(f.band_steps.0) {
                *t += b;
            }
            add(&mut total.seconds.visible_faces, f.seconds.visible_faces);
            add(&mut total.seconds.raster, f.seconds.raster);
            add(&mut total.seconds.march, f.seconds.march);
            add(&mut total.seconds.readback, f.seconds.readback);
            total.seconds.frame += f.seconds.frame;
        }
        total.culled = any && all_culled;
        total
    }

    /// A frame's stats from the march's counters and the raster's total.
    fn of(
        pixels: u64,
        total: u32,
        counters: &MarchCounters,
        tiles: usize,
        eye_inside: bool,
        seconds: GpuStageSeconds,
    ) -> Self {
        Self {
            pixels,
            rays: counters.rays,
            entries: total as u64,
            starts: counters.starts,
            tet_steps: counters.tet_steps,
            step_cap_hits: counters.step_cap_hits,
            fallback_steps: counters.fallback_steps,
            entry_retries: 0,
            entry_tiles: tiles as u64,
            eye_inside,
            culled: false,
            band_steps: counters.band_steps,
            list_builds: 1,
            refine: None,
            seconds,
        }
    }
}

impl SizedFrame {
    /// The raster's lists as the march binds them (handles to the same buffers).
    fn entry_lists(&self) -> GpuEntryLists {
        GpuEntryLists {
            offsets: self.entries.offsets().clone(),
            entries: self.entries.entries().clone(),
            window: self.entries.window().clone(),
            width: self.width,
            height: self.height,
        }
    }
}

/// Buffers of one image size: the raster's, the march's and the readback staging.
struct SizedFrame {
    width: u32,
    height: u32,
    entries: Entries,
    march: MarchPass,
    /// Made on the first refined frame of this size.
    refine: Option<RefinePass>,
    staging: wgpu::Buffer,
}

/// What the parts of one partitioned mesh share, so that partitioning moves no sample and
/// no decision: the whole mesh's origin for every f32 array, its Δt and its step cap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartGlobals {
    pub origin: glam::DVec3,
    pub base_dt: f32,
    pub step_cap: u32,
    /// The radius about `origin` of a sphere holding the mesh: rays start where they
    /// reach it (`CameraUniform::rebased`), the same in every part.
    pub radius: f64,
}

impl PartGlobals {
    /// The globals of the whole `mesh` (what a one-part renderer uses).
    pub fn of(mesh: &TetMesh) -> Self {
        let (lo, hi) = mesh.bounds();
        Self::of_bounds(lo, hi, mesh.tets.len())
    }

    /// The globals of a mesh of `tets` tets whose tets' points span `lo`..`hi`: what
    /// ranks that each hold one piece compute from the pieces' reduced bounds and counts.
    pub fn of_bounds(lo: glam::DVec3, hi: glam::DVec3, tets: usize) -> Self {
        Self {
            origin: if tets == 0 {
                glam::DVec3::ZERO
            } else {
                (lo + hi) * 0.5
            },
            base_dt: base_dt_of(lo, hi, tets),
            step_cap: step_cap(tets),
            radius: 0.5 * (hi - lo).length(),
        }
    }
}

/// A mesh, field and transfer function on one device, ready to render any camera.
pub struct GpuRenderer {
    ctx: GpuContext,
    /// Kept on the host for the eye's point location.
    arrays: MeshArrays,
    /// The BVH over the tets that finds a perspective eye's tet, built the first time
    /// an eye lies in `eye_box`.
    eye_locator: Option<EyeLocator>,
    /// The mesh's box (mesh-local) grown by 1e-3 of its diagonal: an eye outside it is
    /// in no tet (the locator's tolerance is 1e-6 of a tet), so most views never build
    /// the BVH.
    eye_box: (Vec3, Vec3),
    /// The mesh as uploaded.
    base_mesh: GpuMesh,
    /// The mesh as the passes see it: `base_mesh`, or with skipping its active sub-mesh's
    /// neighbours and exterior faces (src/gpu/skip.rs).
    mesh: GpuMesh,
    /// Empty-space skipping's buffers while it is on.
    skip: Option<ActiveSet>,
    /// How the march reads `mesh`, and with texel fetches, the textures it reads
    /// (copies of `mesh`'s buffers, refreshed whenever those change).
    fetch: MeshFetch,
    textures: Option<MeshTextures>,
    /// Part frames: skip a part outside the view or wholly transparent.
    culling: bool,
    /// The box (world coordinates) of the tets a frame marches, for the view test.
    world_box: (glam::DVec3, glam::DVec3),
    /// Whether any tet can be seen under the TF (part renderers; else always true).
    any_active: bool,
    skip_pipelines: SkipPipelines,
    visible_pipelines: VisibleFacesPipelines,
    /// Where the TF's τ is zero (src/gpu/twin/skip.rs): skipping's only input, derived
    /// once per TF.
    zero: ZeroIntervals,
    tf: GpuTf,
    /// The TF's breakpoints as `tf` holds them (`Preintegrated`'s table spans them).
    tf_table: TfTable,
    /// The field's range and longest edge, once per mesh, when `Preintegrated` first
    /// asks (its table's layout).
    extent: Option<MeshExtent>,
    base_dt: f32,
    step_cap: u32,
    entries_pipelines: EntriesPipelines,
    visible: VisibleFaces,
    frame: Option<SizedFrame>,
    /// The frame of the size rendered before `frame`'s, kept so that a viewer switching
    /// between a reduced and the full resolution does not rebuild buffers and pipelines.
    spare_frame: Option<SizedFrame>,
    /// Seconds of one empty submit and wait, subtracted from each instrumented stage.
    submit_overhead: f64,
    /// A part of a partitioned mesh: it renders segments ([`GpuRenderer::render_segments`]).
    segment_mode: bool,
    /// Rays start on the sphere of this radius about the origin ([`PartGlobals::radius`]).
    radius: f64,
    /// Wait for each window of a tiled frame before submitting the next
    /// ([`GpuRenderer::set_wait_between_windows`]).
    wait_between_windows: bool,
    /// Asked after each window waited for: give the frame up?
    cancel: Option<CancelCheck>,
    /// With `wait_between_windows`: slices each window's march is cut into.
    march_slices: u32,
    /// Part frames: the frame whose tasks march one set of entry lists
    /// ([`GpuRenderer::share_lists`]), and those lists once its first task built them.
    share_frame: Option<u64>,
    shared_lists: Option<SharedLists>,
    /// Adaptive refinement's error bound, `None` off ([`GpuRenderer::set_refinement`]).
    refine_error: Option<f32>,
}

/// Entry lists built for every row of a part frame and kept on the device, so that the
/// frame's other tasks (other rows of the same part) only march
/// (src/gpu/renderer/segments.rs).
struct SharedLists {
    frame: u64,
    size: (u32, u32),
    /// Every pixel's list offset, and the total last.
    offsets: Vec<u32>,
    /// The one window the lists fill (frames that need tiles are not shared).
    window: EntryWindowGpu,
}

impl GpuRenderer {
    /// Builds the mesh arrays, checks them against the device's bindings, uploads them
    /// with the transfer function and compiles the pipelines (view-independent, once).
    pub fn new(
        ctx: GpuContext,
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
        tf: &TransferFunction,
    ) -> Result<Self, GpuRenderError> {
        Self::build(ctx, mesh, topology, field, tf, PartGlobals::of(mesh), false)
    }

    /// One part of a partitioned mesh, with the whole mesh's `globals`: it renders
    /// segments, one per start ([`GpuRenderer::render_segments`]).
    pub fn new_part(
        ctx: GpuContext,
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
        tf: &TransferFunction,
        globals: PartGlobals,
    ) -> Result<Self, GpuRenderError> {
        Self::build(ctx, mesh, topology, field, tf, globals, true)
    }

    fn build(
        ctx: GpuContext,
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
        tf: &TransferFunction,
        globals: PartGlobals,
        segment_mode: bool,
    ) -> Result<Self, GpuRenderError> {
        let arrays = MeshArrays::new_at(mesh, topology, field, globals.origin)?;
        let eye_box = padded_box(&arrays);
        let gpu_mesh = GpuMesh::from_arrays(&ctx, &arrays)?;
        let tf_table = TfTable::new(tf);
        let gpu_tf = GpuTf::new(&ctx, &tf_table);
        let zero = ZeroIntervals::of(&tf_table);
        let visible_pipelines = VisibleFacesPipelines::new(&ctx)?;
        let visible = VisibleFaces::new(&ctx, &visible_pipelines, &gpu_mesh)?;
        let entries_pipelines = EntriesPipelines::new(&ctx)?;
        let skip_pipelines = SkipPipelines::new(&ctx)?;
        let submit_overhead = measure_submit_overhead(&ctx)?;
        let fetch = MeshFetch::auto(&ctx, &gpu_mesh);
        let mut renderer = Self {
            ctx,
            arrays,
            eye_locator: None,
            eye_box,
            base_mesh: gpu_mesh.clone(),
            fetch,
            textures: None,
            mesh: gpu_mesh,
            skip: None,
            culling: true,
            refine_error: None,
            world_box: mesh.bounds(),
            any_active: true,
            skip_pipelines,
            visible_pipelines,
            zero,
            tf: gpu_tf,
            tf_table,
            extent: None,
            base_dt: globals.base_dt,
            step_cap: globals.step_cap,
            entries_pipelines,
            visible,
            frame: None,
            spare_frame: None,
            submit_overhead,
            segment_mode,
            radius: globals.radius,
            wait_between_windows: false,
            cancel: None,
            march_slices: 1,
            share_frame: None,
            shared_lists: None,
        };
        renderer.set_skipping(true)?;
        Ok(renderer)
    }

    /// How the march reads the mesh: [`MeshFetch::auto`]'s choice unless set. Changing
    /// it rebuilds the frame's buffers (images are identical either way).
    pub fn set_mesh_fetch(&mut self, fetch: MeshFetch) -> Result<(), GpuRenderError> {
        if fetch == MeshFetch::Texture && !MeshTextures::fit(&self.ctx, &self.mesh) {
            return Err(GpuRenderError::TexturesTooLarge {
                tets: self.mesh.tet_count,
                points: self.mesh.point_count,
                max: self.ctx.limits.max_texture_dimension_2d,
            });
        }
        if fetch != self.fetch {
            self.fetch = fetch;
            self.drop_frames();
            self.sync_textures();
        }
        Ok(())
    }

    pub fn mesh_fetch(&self) -> MeshFetch {
        self.fetch
    }

    /// Drops the sized frames (the current and the spare): their passes were built for
    /// the mesh view and fetch that just changed.
    fn drop_frames(&mut self) {
        self.frame = None;
        self.spare_frame = None;
    }

    /// Brings the march's textures up to date with `mesh` (after any change of the
    /// arrays the march reads), or drops them when the march reads the buffers.
    fn sync_textures(&mut self) {
        match (self.fetch, &self.textures) {
            (MeshFetch::Buffer, _) => self.textures = None,
            // Only the neighbours differ between the mesh's views.
            (MeshFetch::Texture, Some(textures)) => {
                textures.copy_neighbors_from(&self.ctx, &self.mesh)
            }
            (MeshFetch::Texture, None) => {
                self.textures = Some(MeshTextures::new(&self.ctx, &self.mesh));
            }
        }
    }

    /// Turns empty-space skipping on or off (on by default): with it, rays march only
    /// the tets whose τ can be non-zero and start at the faces of that sub-mesh
    /// (src/gpu/skip.rs). Images agree within rounding either way; depth is then that
    /// of the first active tet. Turning it on or off rebuilds the frame's buffers (and
    /// drops a [`GpuRenderer::set_entry_limit`]).
    pub fn set_skipping(&mut self, on: bool) -> Result<(), GpuRenderError> {
        if on == self.skip.is_some() {
            return Ok(());
        }
        self.any_active = true;
        let ctx = &self.ctx;
        if on {
            let skip = ActiveSet::new(ctx, &self.skip_pipelines, &self.arrays, &self.base_mesh)?;
            skip.update(ctx, &self.base_mesh, &self.zero);
            self.mesh = skip.view_of(&self.base_mesh);
            self.skip = Some(skip);
        } else {
            self.mesh = self.base_mesh.clone();
            self.skip = None;
        }
        let sized = self.skip.as_ref().map(ActiveSet::sizing);
        self.visible = VisibleFaces::new_sized(ctx, &self.visible_pipelines, &self.mesh, sized)?;
        self.drop_frames();
        self.update_any_active();
        self.sync_textures();
        Ok(())
    }

    /// Makes a frame whose lists come in several windows ([`GpuRenderer::set_entry_limit`])
    /// wait for each window before submitting the next (off by default). A device's one
    /// queue runs submissions in order, and on lavapipe another thread's submit waits
    /// for all work queued before it: with this, a viewer's UI submitting to the same
    /// device waits for one window, not the whole frame.
    pub fn set_wait_between_windows(&mut self, on: bool) {
        self.wait_between_windows = on;
    }

    /// With [`GpuRenderer::set_wait_between_windows`], asks `check` after each window
    /// but the last whether to give the frame up: a viewer's newer request, so that a
    /// full-quality frame does not hold the device for its whole time once the user
    /// moves again. A given-up frame returns [`GpuRenderError::Cancelled`]; the next
    /// frame starts afresh (its first window resets the march's image and counters).
    pub fn set_cancel(&mut self, check: Option<CancelCheck>) {
        self.cancel = check;
    }

    /// With [`GpuRenderer::set_wait_between_windows`], cuts each window's march into
    /// `slices` runs of its pixels, each submitted and waited for (and the cancel check
    /// asked between them); the lists are filled once a window, so this costs only the
    /// waits, where more windows fill their lists again. 1 (the default): whole windows.
    pub fn set_march_slices(&mut self, slices: u32) {
        self.march_slices = slices.max(1);
    }

    /// Turns culling of part frames on or off (on by default): a part whose box lies
    /// outside the view frustum, or whose tets the TF makes wholly transparent while
    /// skipping is on, casts nothing and dispatches nothing.
    pub fn set_culling(&mut self, on: bool) {
        self.culling = on;
    }

    /// Turns adaptive image-space refinement on with the largest estimated interpolation
    /// error per channel, or off with `None` (off by default: every pixel marched).
    /// Frames of segments (parts) and frames whose lists need several windows, or whose
    /// march is sliced, march every pixel (src/gpu/refine.rs).
    pub fn set_refinement(&mut self, error: Option<f32>) {
        self.refine_error = error;
    }

    /// The candidate entry count of every pixel's ray in the last frame's lists (one
    /// window; for tests of the refinement against its twin, which decides by them).
    pub fn read_entry_counts(&self) -> Result<Vec<u32>, GpuError> {
        let frame = self.frame.as_ref().expect("a frame was rendered");
        Ok(frame.entries.read_lists(&self.ctx)?.counts)
    }

    /// Whether a part frame of `camera` does no work (see [`GpuRenderer::set_culling`]).
    pub fn culls(&self, camera: &Camera, width: u32, height: u32) -> bool {
        if !self.culling || !self.segment_mode {
            return false;
        }
        if self.skip.is_some() && !self.any_active {
            return true;
        }
        let (lo, hi) = self.world_box;
        // A relative margin far above the f32 rebasing of the rays (~1e-7 of the scene).
        let scale = (hi - lo).length() + (camera.position - (lo + hi) * 0.5).length();
        !camera.sees_box(lo, hi, width, height, 1e-5 * scale)
    }

    /// Part renderers: whether the TF leaves any tet that can be seen, and the box of
    /// those tets (with skipping only they are marched; else every tet's box).
    fn update_any_active(&mut self) {
        if !self.segment_mode {
            return;
        }
        let arrays = &self.arrays;
        let active = match self.skip {
            Some(_) => active_tets(arrays, &self.zero),
            None => vec![true; arrays.tets.len()],
        };
        let mut lo = glam::DVec3::splat(f64::INFINITY);
        let mut hi = glam::DVec3::splat(f64::NEG_INFINITY);
        for (tet, _) in arrays.tets.iter().zip(&active).filter(|(_, a)| **a) {
            for &v in tet {
                let [x, y, z, _] = arrays.points[v as usize];
                let p = glam::DVec3::new(x as f64, y as f64, z as f64);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        self.any_active = lo.x <= hi.x;
        if self.any_active {
            self.world_box = (lo + arrays.origin, hi + arrays.origin);
        }
    }

    /// With skipping, how many tets the TF leaves active (by the twin's rule on the host
    /// arrays, O(tets)); `None` with skipping off.
    pub fn active_tet_count(&self) -> Option<usize> {
        self.skip.as_ref()?;
        Some(
            active_tets(&self.arrays, &self.zero)
                .into_iter()
                .filter(|a| *a)
                .count(),
        )
    }

    /// Whether empty-space skipping is on.
    /// Whether part frames skip a part outside the view or wholly transparent.
    pub fn culling(&self) -> bool {
        self.culling
    }

    pub fn skipping(&self) -> bool {
        self.skip.is_some()
    }

    /// The skipping buffers while skipping is on (tests read them back).
    pub fn active_set(&self) -> Option<&ActiveSet> {
        self.skip.as_ref()
    }

    /// Replaces the transfer function: the TF table is uploaded again and, with skipping,
    /// the active sub-mesh is recomputed on the device; nothing else moves.
    pub fn set_transfer_function(&mut self, tf: &TransferFunction) {
        let table = TfTable::new(tf);
        self.tf = GpuTf::new(&self.ctx, &table);
        self.zero = ZeroIntervals::of(&table);
        self.tf_table = table;
        self.update_any_active();
        if let Some(skip) = &self.skip {
            skip.update(&self.ctx, &self.base_mesh, &self.zero);
            self.sync_textures();
        }
    }

    /// The host arrays as the march sees them (with skipping, the twin's active
    /// sub-mesh: src/gpu/twin/skip.rs), for the CPU twins of a frame.
    pub fn march_arrays(&self) -> MeshArrays {
        if self.skip.is_some() {
            active_arrays(&self.arrays, &self.zero)
        } else {
            self.arrays.clone()
        }
    }

    /// The march's settings for `options`, with this mesh's Δt and step cap; builds
    /// `Preintegrated`'s table on the device when this TF lacks one of its size.
    fn march_settings(&mut self, options: &GpuRenderOptions) -> Result<MarchSettings, GpuError> {
        if let Integrator::Preintegrated { size } = options.integrator {
            let arrays = &self.arrays;
            let extent = *self.extent.get_or_insert_with(|| MeshExtent::of(arrays));
            let layout = TableLayout::new(extent, &self.tf_table, size);
            self.tf.ensure_preintegrated(&self.ctx, layout)?;
        }
        Ok(MarchSettings {
            integrator: options.integrator,
            dt: options.integrator.step_parameter(self.base_dt),
            termination: options.termination,
            step_cap: self.step_cap,
        })
    }

    /// The host's copy of the arrays (mesh-local f32, as uploaded).
    /// The raster's pipelines (the segment compositor reuses their scan).
    pub(crate) fn entries_pipelines(&self) -> &EntriesPipelines {
        &self.entries_pipelines
    }

    pub fn arrays(&self) -> &MeshArrays {
        &self.arrays
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Gives the device back (e.g. for the next mesh).
    pub fn into_context(self) -> GpuContext {
        self.ctx
    }

    /// The paper's Δt before `dt_scale` (world units).
    pub fn base_dt(&self) -> f32 {
        self.base_dt
    }

    /// Makes the buffers and the march pipeline of `width` × `height` images now (a
    /// render of a new size does it itself).
    pub fn prepare(&mut self, width: u32, height: u32) -> Result<(), GpuRenderError> {
        if self
            .frame
            .as_ref()
            .is_some_and(|f| (f.width, f.height) == (width, height))
        {
            return Ok(());
        }
        if self
            .spare_frame
            .as_ref()
            .is_some_and(|f| (f.width, f.height) == (width, height))
        {
            std::mem::swap(&mut self.frame, &mut self.spare_frame);
            return Ok(());
        }
        let ctx = &self.ctx;
        let mut entries = Entries::new(
            ctx,
            &self.entries_pipelines,
            &self.mesh,
            &self.visible,
            width,
            height,
        )?;
        let march = if self.segment_mode {
            // A segment slot per entry, 4 times an entry's bytes: tiles come 4 times
            // sooner, so that one window's segments fit one binding.
            let binding = ctx
                .limits
                .max_storage_buffer_binding_size
                .min(ctx.limits.max_buffer_size);
            let pixels = width as u64 * height as u64;
            let room = binding.saturating_sub(pixels * SEGMENT_BYTES) / (SEGMENT_BYTES / 8);
            entries.set_entry_limit(ctx, room.max(8));
            MarchPass::new_segments(ctx, width, height, self.fetch)?
        } else {
            MarchPass::new(ctx, width, height, self.fetch)?
        };
        let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame readback"),
            size: readback_bytes(width, height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.spare_frame = self.frame.take();
        self.frame = Some(SizedFrame {
            width,
            height,
            entries,
            march,
            refine: None,
            staging,
        });
        Ok(())
    }

    /// Caps the entry buffer of `width` × `height` frames at `bytes` (at most one
    /// binding), so that a frame whose lists exceed it renders in tiles; for tests of
    /// the tiles on a small scene.
    pub fn set_entry_limit(
        &mut self,
        width: u32,
        height: u32,
        bytes: u64,
    ) -> Result<(), GpuRenderError> {
        self.prepare(width, height)?;
        let frame = self.frame.as_mut().expect("prepared above");
        frame.entries.set_entry_limit(&self.ctx, bytes);
        Ok(())
    }

    /// One frame, everything after the entry total in one submission.
    pub fn render(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
    ) -> Result<(Image, GpuFrameStats), GpuRenderError> {
        let (image, stats) = self.render_with(camera, width, height, options, false, true)?;
        Ok((image.expect("read back"), stats))
    }

    /// [`GpuRenderer::render`] that leaves the image on the device (in
    /// [`GpuRenderer::frame_rgba`]); only the march's counters are read back. For a
    /// viewer that draws the image from there (src/gpu/display.rs). `instrument` times
    /// the stages as [`GpuRenderer::render_instrumented`] does.
    pub fn render_on_device(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
        instrument: bool,
    ) -> Result<GpuFrameStats, GpuRenderError> {
        Ok(self
            .render_with(camera, width, height, options, instrument, false)?
            .1)
    }

    /// The last frame's premultiplied RGBA (`vec4<f32>` per pixel, row 0 at the top),
    /// with its width and height; `None` before the first frame.
    pub fn frame_rgba(&self) -> Option<(&wgpu::Buffer, u32, u32)> {
        let frame = self.frame.as_ref()?;
        Some((frame.march.rgba(), frame.width, frame.height))
    }

    /// One frame that waits after each stage and times it (`seconds.frame` is then the
    /// synchronised total, slower than [`GpuRenderer::render`]'s).
    pub fn render_instrumented(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
    ) -> Result<(Image, GpuFrameStats), GpuRenderError> {
        let (image, stats) = self.render_with(camera, width, height, options, true, true)?;
        Ok((image.expect("read back"), stats))
    }
}

impl GpuRenderer {
    /// The eye's start for a perspective `camera` whose eye lies in this mesh (the BVH
    /// over the tets, built the first time it is needed); `None` orthographic or outside.
    pub fn locate_eye(&mut self, camera: &Camera, width: u32, height: u32) -> Option<EyeStart> {
        let uniform = CameraUniform::rebased(camera, width, height, self.mesh.origin, self.radius);
        let eye_at = v3(uniform.origin);
        let (lo, hi) = self.eye_box;
        if uniform.is_orthographic() || !(eye_at.cmpge(lo).all() && eye_at.cmple(hi).all()) {
            return None;
        }
        let arrays = &self.arrays;
        self.eye_locator
            .get_or_insert_with(|| EyeLocator::new(arrays))
            .locate(arrays, eye_at)
    }
}

/// The mesh-local box of the points, grown by 1e-3 of its diagonal (empty: a point).
pub(crate) fn padded_box(arrays: &MeshArrays) -> (Vec3, Vec3) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for p in &arrays.points {
        let p = v3(*p);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if lo.x > hi.x {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let pad = Vec3::splat(1e-3 * (hi - lo).length() + f32::MIN_POSITIVE);
    (lo - pad, hi + pad)
}

/// RGBA (16 B), depth (4 B) per pixel, then the counters, then the refinement's list
/// header (listed, interpolated).
fn readback_bytes(width: u32, height: u32) -> u64 {
    width as u64 * height as u64 * 20
        + COUNTERS as u64 * 4
        + crate::gpu::refine::LIST_HEADER_WORDS * 4
}

/// The median of 5 empty submit-and-waits: the fixed cost each instrumented stage pays.
fn measure_submit_overhead(ctx: &GpuContext) -> Result<f64, GpuError> {
    let mut times = Vec::with_capacity(5);
    for _ in 0..5 {
        let start = Instant::now();
        let enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("empty"),
            });
        ctx.submit_and_wait(enc)?;
        times.push(start.elapsed().as_secs_f64());
    }
    Ok(crate::stats::median(&times).unwrap_or(0.0))
}
