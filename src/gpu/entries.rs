//! The raster stage on the GPU: the visible exterior faces drawn into per-pixel entry
//! lists (face, t), in exactly the layout and order of its CPU twin,
//! [`crate::gpu::twin::entries::rasterize`] (see there for the projection, the edge
//! functions and the top-left rule).
//!
//! A compute rasterizer, in two submissions with one readback between them:
//! 1. `raster_grid.wgsl` sets every visible face up once: a face whose pixel box fits
//!    one band of `raster_band_rows` rows (`RASTER_LOOP_BUDGET / (width + 2)`: 63 rows at
//!    512 px, 1 at 16,384) is counted there whole and, if it covers any pixel centre,
//!    put on the drawn list; a taller face goes on the list's other end. No loop of the
//!    raster may grow with a face: llvmpipe silently ends an invocation's loops after
//!    65,535 iterations in all (see shaders/raster_common.wgsl). `raster_dispatch.wgsl`
//!    sizes the grid of the two draw passes from the list on the GPU: x × y workgroups
//!    over the drawn faces, z the most row bands a tall face needs.
//!    `raster_count.wgsl`, dispatched indirect on that grid: one invocation per (tall
//!    face, band) loops over its band's pixel centres and atomically counts each one the
//!    face covers; then the counts are prefix-summed with the block scan of the
//!    visible-face pass (`entry_blocks.wgsl` → `scan_blocks.wgsl` → `entry_offsets.wgsl`,
//!    which also sets each pixel's fill cursor to its offset and flags lists longer than
//!    [`MAX_PIXEL_ENTRIES`] and a total past u32).
//! 2. The total and the two flags (12 bytes, one readback) are read and the entry buffer
//!    grown to fit the total — no silent loss; a list longer than [`MAX_PIXEL_ENTRIES`]
//!    is refused with [`EntriesError::TooManyPixelEntries`], a total past u32 with
//!    [`EntriesError::TotalOverflow`]. **Tiles:** a total beyond one storage binding is
//!    split into windows of whole rows (or, for a row too long alone, of pixels) whose
//!    lists fit ([`Entries::windows`], from a second readback of the offsets at each
//!    row's start, only then); each window is filled, sorted and marched in turn, the
//!    lists at `offset − entry_base` in the one entry buffer ([`EntryWindowGpu`]).
//! 3. `raster_fill.wgsl` draws each face of the drawn list again on the same grid (a
//!    one-band face whole, a tall one by bands) and writes (face, t) of the window's
//!    pixels
//!    through the pixel's atomic cursor, t recomputed from the pixel's ray and the face's
//!    plane; `entries_sort.wgsl` sorts each pixel's list by t, ties by face id
//!    (insertion sort for short lists, heapsort for long ones, both within the loop
//!    limit), so the result does not depend on the order the atomics happened in.
//!
//! Counting and filling with the same edge functions gives the same coverage twice, so
//! the counts are exact capacities (the bands only split the work, not the coverage).
//! With only small faces on screen (z = 1) each face is one invocation. A visible face
//! that covers no pixel centre costs one setup, not three: with skipping most faces are
//! between active and inactive tets, and at a preview's size most cover none. Bands rather than one
//! invocation per row: on lavapipe, where each invocation sets its face up and most
//! rows of a per-row grid belong to no face, one row per invocation made the stage 6–7×
//! slower on the forebody (benches/raster_stage.rs). Images
//! are at most [`MAX_IMAGE_SIZE`] pixels wide and high.

use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::layout::{
    BlockParams, CameraUniform, EntryWindowGpu, PixelEntryGpu, WORKGROUP_SIZE,
};
use crate::gpu::mesh_buffers::GpuMesh;
use crate::gpu::twin::entries::{Entry, EntryLists};
use crate::gpu::visible_faces::VisibleFaces;
use bytemuck::Zeroable;

/// The widest and highest image the raster stage draws, in pixels.
pub const MAX_IMAGE_SIZE: u32 = 16384;

/// The most entries one pixel's list may hold (shaders/raster_common.wgsl
/// `SORT_MAX_ENTRIES`): the per-pixel sort stays within llvmpipe's loop limit up to
/// there; a frame with a longer list is refused ([`EntriesError::TooManyPixelEntries`]).
pub const MAX_PIXEL_ENTRIES: u32 = 1024;

/// Words of the total buffer: the total (scan_blocks.wgsl), the longest list above
/// [`MAX_PIXEL_ENTRIES`] and the wrap flag (entry_offsets.wgsl).
const STATUS_WORDS: u64 = 3;

/// Why the entry lists could not be built.
#[derive(Debug, thiserror::Error)]
pub enum EntriesError {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(
        "one pixel's entry list holds {entries} entries ({bytes} bytes), more than the \
         {limit} bytes of one storage binding on this device: no tile can hold it"
    )]
    TooManyEntries {
        entries: u64,
        bytes: u64,
        limit: u64,
    },
    #[error(
        "the image is {width} × {height} pixels; the GPU raster draws images of at most \
         {max} × {max}"
    )]
    ImageTooLarge { width: u32, height: u32, max: u32 },
    #[error(
        "a pixel has {entries} candidate boundary faces, more than the {limit} \
         entries a pixel's list may hold (the per-pixel sort's limit)"
    )]
    TooManyPixelEntries { entries: u32, limit: u32 },
    #[error(
        "the entry lists hold more than {} entries, more than a u32 total counts",
        u32::MAX
    )]
    TotalOverflow,
}

/// The compiled pipelines of the raster stage (made once per device).
#[derive(Clone)]
pub struct EntriesPipelines {
    /// Sizes the grid pass to the selection's total (skip_dispatch.wgsl).
    grid_size: wgpu::ComputePipeline,
    grid: wgpu::ComputePipeline,
    dispatch: wgpu::ComputePipeline,
    count: wgpu::ComputePipeline,
    blocks: wgpu::ComputePipeline,
    scan: wgpu::ComputePipeline,
    offsets: wgpu::ComputePipeline,
    fill: wgpu::ComputePipeline,
    sort: wgpu::ComputePipeline,
}

impl EntriesPipelines {
    /// The scan's three pipelines (blocks, block scan, offsets), which the segment
    /// compositor runs over its own counts (src/gpu/composite.rs).
    pub(crate) fn scan(&self) -> [&wgpu::ComputePipeline; 3] {
        [&self.blocks, &self.scan, &self.offsets]
    }

    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        Ok(Self {
            grid_size: ctx.compute_pipeline("skip_dispatch.wgsl")?,
            grid: ctx.compute_pipeline("raster_grid.wgsl")?,
            dispatch: ctx.compute_pipeline("raster_dispatch.wgsl")?,
            count: ctx.compute_pipeline("raster_count.wgsl")?,
            blocks: ctx.compute_pipeline("entry_blocks.wgsl")?,
            scan: ctx.compute_pipeline("scan_blocks.wgsl")?,
            offsets: ctx.compute_pipeline("entry_offsets.wgsl")?,
            fill: ctx.compute_pipeline("raster_fill.wgsl")?,
            sort: ctx.compute_pipeline("entries_sort.wgsl")?,
        })
    }
}

/// The entry buffer, replaced when a total outgrows it, and the bind groups that use it.
struct FillState {
    entries: wgpu::Buffer,
    /// Entries the buffer holds.
    capacity: u64,
    fill_group: wgpu::BindGroup,
    sort_group: wgpu::BindGroup,
}

/// The raster stage's buffers for one mesh, its visible-face selection and one image
/// size. The entry buffer grows to the largest total seen; the lists stay on the device
/// for the march ([`Entries::counts`], [`Entries::offsets`], [`Entries::entries`]).
pub struct Entries {
    pipelines: EntriesPipelines,
    width: u32,
    height: u32,
    camera: wgpu::Buffer,
    face_params: wgpu::Buffer,
    pixel_params: wgpu::Buffer,
    /// The faces the count and fill draw, set by raster_grid.wgsl (one slot per
    /// exterior face), and `[one-band faces, tall faces, most bands]`.
    drawn: wgpu::Buffer,
    drawn_status: wgpu::Buffer,
    exterior_faces: wgpu::Buffer,
    points: wgpu::Buffer,
    counts: wgpu::Buffer,
    offsets: wgpu::Buffer,
    cursors: wgpu::Buffer,
    /// `[total, longest list above MAX_PIXEL_ENTRIES or 0, 1 if the total wrapped]`.
    total: wgpu::Buffer,
    /// The (x, y, z) workgroups of the count and fill dispatches (raster_dispatch.wgsl).
    draw_grid: wgpu::Buffer,
    /// The grid pass's workgroups over the visible faces (indirect), and its sizing.
    setup_grid: wgpu::Buffer,
    grid_size_group: wgpu::BindGroup,
    grid_group: wgpu::BindGroup,
    dispatch_group: wgpu::BindGroup,
    count_group: wgpu::BindGroup,
    blocks_group: wgpu::BindGroup,
    scan_group: wgpu::BindGroup,
    offsets_group: wgpu::BindGroup,
    /// The entry buffer and the groups that bind it; set by `grow` in `new`.
    fill: Option<FillState>,
    pixel_grid: [u32; 2],
    /// The total of the last [`Entries::run`].
    last_total: u32,
    /// Uniform [`EntryWindowGpu`] of the fill, the sort and the march.
    window: wgpu::Buffer,
    /// The windows of the last total: one (the image) unless its lists exceed a binding,
    /// each clipped to the pixels of the rows cast ([`Entries::set_rows`]).
    windows: Vec<EntryWindowGpu>,
    /// The pixels `[begin, end)` of the rows cast: the whole image unless a task casts
    /// a run of rows (src/balance/dynamic.rs). The fill's sort and the march run over
    /// them only (the count and scan still run over the image, so every offset stays
    /// current).
    cast_pixels: (u32, u32),
    /// The window [`Entries::set_window`] or [`Entries::write_window`] made current.
    current: std::cell::Cell<EntryWindowGpu>,
    /// Bytes the entry buffer may take: the device's binding limit, or less for tests.
    entry_limit: u64,
}

impl Entries {
    /// Buffers for drawing the faces `visible` selects from `mesh` into a `width` ×
    /// `height` image.
    pub fn new(
        ctx: &GpuContext,
        pipelines: &EntriesPipelines,
        mesh: &GpuMesh,
        visible: &VisibleFaces,
        width: u32,
        height: u32,
    ) -> Result<Self, EntriesError> {
        if width > MAX_IMAGE_SIZE || height > MAX_IMAGE_SIZE {
            return Err(EntriesError::ImageTooLarge {
                width,
                height,
                max: MAX_IMAGE_SIZE,
            });
        }
        // At most 2^28: a u32 pixel index.
        let pixels = width as u64 * height as u64;
        let max = ctx.limits.max_compute_workgroups_per_dimension;
        let too_large = |what, items: u64| GpuError::DispatchTooLarge {
            what,
            needed: items.div_ceil(WORKGROUP_SIZE as u64),
            max,
        };
        let (face_params, _) = BlockParams::new(mesh.exterior_face_count, max)
            .ok_or_else(|| too_large("the raster", mesh.exterior_face_count as u64))?;
        let (pixel_params, pixel_grid) = BlockParams::new(pixels as u32, max)
            .ok_or_else(|| too_large("the entry scan", pixels))?;
        let pixel_bytes = pixels * 4;
        let camera = ctx.uniform_buffer(
            "raster camera",
            bytemuck::bytes_of(&CameraUniform::zeroed()),
        );
        let face_params_buffer =
            ctx.uniform_buffer("raster face params", bytemuck::bytes_of(&face_params));
        let pixel_params_buffer =
            ctx.uniform_buffer("raster pixel params", bytemuck::bytes_of(&pixel_params));
        let counts = ctx.storage_buffer_zeroed("entry counts", pixel_bytes);
        // W·H + 1 words: the total is copied to the end, the march's layout.
        let offsets = ctx.storage_buffer_zeroed("entry offsets", pixel_bytes + 4);
        let cursors = ctx.storage_buffer_zeroed("entry cursors", pixel_bytes);
        let block_sums =
            ctx.storage_buffer_zeroed("entry block sums", pixel_params.block_count as u64 * 4);
        let total = ctx.storage_buffer_zeroed("entry total", STATUS_WORDS * 4);
        let draw_grid = ctx.storage_buffer_zeroed("raster grid", 12);
        let drawn = ctx.storage_buffer_zeroed(
            "raster drawn faces",
            face_params.item_count.max(1) as u64 * 4,
        );
        let drawn_status = ctx.storage_buffer_zeroed("raster drawn status", 12);
        // skip_dispatch.wgsl's outputs: BlockParams (unused here) and the workgroups.
        let setup_params = ctx.storage_buffer_zeroed("raster setup params", 16);
        let setup_grid = ctx.storage_buffer_zeroed("raster setup grid", 12);
        let limits = ctx.uniform_buffer("raster limits", bytemuck::bytes_of(&[max, 0, 0, 0]));
        let grid_size_group = ctx.bind_group(
            "raster setup grid",
            &pipelines.grid_size,
            &[visible.total(), &setup_params, &setup_grid, &limits],
        );
        let grid_group = ctx.bind_group(
            "raster grid",
            &pipelines.grid,
            &[
                &camera,
                &face_params_buffer,
                visible.total(),
                visible.ids(),
                &mesh.exterior_faces,
                &mesh.points,
                &counts,
                &drawn,
                &drawn_status,
            ],
        );
        let dispatch_group = ctx.bind_group(
            "raster dispatch",
            &pipelines.dispatch,
            &[&face_params_buffer, &drawn_status, &draw_grid],
        );
        let count_group = ctx.bind_group(
            "raster count",
            &pipelines.count,
            &[
                &camera,
                &face_params_buffer,
                &drawn_status,
                &drawn,
                &mesh.exterior_faces,
                &mesh.points,
                &counts,
            ],
        );
        let blocks_group = ctx.bind_group(
            "entry blocks",
            &pipelines.blocks,
            &[&pixel_params_buffer, &counts, &block_sums],
        );
        let scan_group = ctx.bind_group(
            "entry scan",
            &pipelines.scan,
            &[&pixel_params_buffer, &block_sums, &total],
        );
        let offsets_group = ctx.bind_group(
            "entry offsets",
            &pipelines.offsets,
            &[
                &pixel_params_buffer,
                &counts,
                &block_sums,
                &offsets,
                &cursors,
                &total,
            ],
        );
        let mut this = Self {
            pipelines: pipelines.clone(),
            width,
            height,
            camera,
            face_params: face_params_buffer,
            pixel_params: pixel_params_buffer,
            drawn,
            drawn_status,
            exterior_faces: mesh.exterior_faces.clone(),
            points: mesh.points.clone(),
            counts,
            offsets,
            cursors,
            total,
            draw_grid,
            setup_grid,
            grid_size_group,
            grid_group,
            dispatch_group,
            count_group,
            blocks_group,
            scan_group,
            offsets_group,
            fill: None,
            pixel_grid,
            last_total: 0,
            window: ctx.uniform_buffer(
                "entry window",
                bytemuck::bytes_of(&EntryWindowGpu::whole(pixels as u32)),
            ),
            windows: vec![EntryWindowGpu::whole(pixels as u32)],
            cast_pixels: (0, pixels as u32),
            current: std::cell::Cell::new(EntryWindowGpu::whole(0)),
            entry_limit: ctx
                .limits
                .max_storage_buffer_binding_size
                .min(ctx.limits.max_buffer_size),
        };
        this.grow(ctx, pixels.max(1))?;
        Ok(this)
    }

    /// Makes the entry buffer hold at least `needed` entries, or as many as one binding
    /// takes (with headroom, so a moving camera does not reallocate every frame).
    fn grow(&mut self, ctx: &GpuContext, needed: u64) -> Result<(), EntriesError> {
        let entry_bytes = std::mem::size_of::<PixelEntryGpu>() as u64;
        let most = (self.entry_limit / entry_bytes).max(1);
        let needed = needed.min(most);
        if needed <= self.capacity() && self.fill.is_some() {
            return Ok(());
        }
        let capacity = (needed + needed / 4).min(most);
        // At least one entry: a binding of vec2 entries needs 8 bytes (a part whose
        // rays meet no active face has none).
        let entries = ctx.storage_buffer_zeroed("entries", capacity.max(1) * entry_bytes);
        let fill_group = ctx.bind_group(
            "raster fill",
            &self.pipelines.fill,
            &[
                &self.camera,
                &self.face_params,
                &self.drawn_status,
                &self.drawn,
                &self.exterior_faces,
                &self.points,
                &self.cursors,
                &entries,
                &self.window,
            ],
        );
        let sort_group = ctx.bind_group(
            "entries sort",
            &self.pipelines.sort,
            &[
                &self.pixel_params,
                &self.counts,
                &self.offsets,
                &entries,
                &self.window,
            ],
        );
        self.fill = Some(FillState {
            entries,
            capacity,
            fill_group,
            sort_group,
        });
        Ok(())
    }

    /// Sets the camera of the next encode; its width and height must be this stage's.
    pub fn write_camera(&self, ctx: &GpuContext, camera: &CameraUniform) {
        debug_assert_eq!((camera.width, camera.height), (self.width, self.height));
        ctx.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(camera));
    }

    /// Records pass 1 (grid, count and scan) into `encoder`, after the visible-face
    /// selection.
    pub fn encode_count(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.counts, 0, None);
        encoder.clear_buffer(&self.draw_grid, 0, None);
        encoder.clear_buffer(&self.drawn_status, 0, None);
        encoder.clear_buffer(&self.total, 0, None);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("entry count"),
            timestamp_writes: None,
        });
        let [px, py] = self.pixel_grid;
        pass.set_pipeline(&self.pipelines.grid_size);
        pass.set_bind_group(0, &self.grid_size_group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
        pass.set_pipeline(&self.pipelines.grid);
        pass.set_bind_group(0, &self.grid_group, &[]);
        pass.dispatch_workgroups_indirect(&self.setup_grid, 0);
        pass.set_pipeline(&self.pipelines.dispatch);
        pass.set_bind_group(0, &self.dispatch_group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
        pass.set_pipeline(&self.pipelines.count);
        pass.set_bind_group(0, &self.count_group, &[]);
        pass.dispatch_workgroups_indirect(&self.draw_grid, 0);
        pass.set_pipeline(&self.pipelines.blocks);
        pass.set_bind_group(0, &self.blocks_group, &[]);
        pass.dispatch_workgroups(px, py, 1);
        pass.set_pipeline(&self.pipelines.scan);
        pass.set_bind_group(0, &self.scan_group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
        pass.set_pipeline(&self.pipelines.offsets);
        pass.set_bind_group(0, &self.offsets_group, &[]);
        pass.dispatch_workgroups(px, py, 1);
        drop(pass);
        // offsets[W·H] = total, so the march reads pixel p's list as offsets[p .. p + 1].
        let end = self.width as u64 * self.height as u64 * 4;
        encoder.copy_buffer_to_buffer(&self.total, 0, &self.offsets, end, 4);
    }

    /// Records pass 2 (fill and sort) into `encoder`; the entry buffer must already hold
    /// the total ([`Entries::run`] sees to it).
    pub fn encode_fill(&self, encoder: &mut wgpu::CommandEncoder) {
        let Some(fill) = &self.fill else {
            return;
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("entry fill"),
            timestamp_writes: None,
        });
        let px = self.pixel_grid[0];
        pass.set_pipeline(&self.pipelines.fill);
        pass.set_bind_group(0, &fill.fill_group, &[]);
        // The grid pass 1 computed for this camera: the same bands as the count.
        pass.dispatch_workgroups_indirect(&self.draw_grid, 0);
        pass.set_pipeline(&self.pipelines.sort);
        pass.set_bind_group(0, &fill.sort_group, &[]);
        // The current window's pixels only (entries_sort.wgsl counts from its start).
        let [wx, wy] = window_grid(px, self.current.get().pixels());
        pass.dispatch_workgroups(wx, wy, 1);
    }

    /// Builds the entry lists for `camera`, after the visible-face selection for the same
    /// camera has been submitted: count and scan, read the total and flags (12 bytes),
    /// grow the entry buffer if needed, fill and sort, and wait. Returns the total. With
    /// tiles ([`Entries::windows`]) only the first window's lists are filled; the
    /// renderer fills and marches the others in turn.
    pub fn run(&mut self, ctx: &GpuContext, camera: &CameraUniform) -> Result<u32, EntriesError> {
        // The whole image's lists (a part's tasks set their rows themselves).
        self.set_rows(None);
        self.write_camera(ctx, camera);
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("entry count"),
            });
        self.encode_count(&mut encoder);
        ctx.queue.submit([encoder.finish()]);
        let total = self.read_total(ctx)?;
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("entry fill"),
            });
        self.encode_fill(&mut encoder);
        ctx.submit_and_wait(encoder)?;
        Ok(total)
    }

    /// After a submitted [`Entries::encode_count`]: reads the total with the scan's two
    /// flags (12 bytes, one readback, waiting for the count), refuses a list longer
    /// than [`MAX_PIXEL_ENTRIES`] or a total past u32, and grows the entry buffer to hold
    /// the total, so [`Entries::encode_fill`] can follow. Returns the total.
    pub fn read_total(&mut self, ctx: &GpuContext) -> Result<u32, EntriesError> {
        let status = ctx.read_u32s("entry total", &self.total, STATUS_WORDS as usize)?;
        let (total, longest, wrapped) = (status[0], status[1], status[2]);
        if wrapped != 0 {
            return Err(EntriesError::TotalOverflow);
        }
        if longest > 0 {
            return Err(EntriesError::TooManyPixelEntries {
                entries: longest,
                limit: MAX_PIXEL_ENTRIES,
            });
        }
        self.grow(ctx, total as u64)?;
        let windows = if total as u64 <= self.capacity() {
            vec![EntryWindowGpu::whole(self.width * self.height)]
        } else {
            self.plan_windows(ctx)?
        };
        // Only the rows cast: no pixel outside them has an entry (the raster clips its
        // boxes to them).
        self.windows = clip_windows(&windows, self.cast_pixels);
        self.set_window(ctx, 0);
        self.last_total = total;
        Ok(total)
    }

    /// Windows of whole rows whose lists fit the entry buffer, a row too long alone in
    /// windows of pixels, from the offsets at each row's (and then pixel's) start.
    fn plan_windows(&self, ctx: &GpuContext) -> Result<Vec<EntryWindowGpu>, EntriesError> {
        let cap = self.capacity();
        let (w, h) = (self.width as u64, self.height as u64);
        let window = |begin: u64, end: u64, base: u32| EntryWindowGpu {
            pixel_begin: begin as u32,
            pixel_end: end as u32,
            entry_base: base,
            _pad: 0,
        };
        // Greedy runs of items (rows or pixels) from `starts` (one more than items).
        let runs = |starts: &[u32], item: u64, first: u64| -> Vec<(u64, u64, u32)> {
            let mut out = Vec::new();
            let (mut i, n) = (0usize, starts.len() - 1);
            while i < n {
                let mut j = i;
                while j < n && (starts[j + 1] - starts[i]) as u64 <= cap {
                    j += 1;
                }
                out.push((
                    first + i as u64 * item,
                    first + j.max(i) as u64 * item,
                    starts[i],
                ));
                i = j.max(i + 1);
            }
            out
        };
        let row_starts = self.read_offsets(ctx, (0..=h).map(|r| r * w))?;
        let mut windows = Vec::new();
        for (begin, end, base) in runs(&row_starts, w, 0) {
            if end > begin {
                windows.push(window(begin, end, base));
                continue;
            }
            // One row whose lists alone exceed the buffer: split it by pixels.
            let starts = self.read_offsets(ctx, (0..=w).map(|i| begin + i))?;
            for (b, e, base) in runs(&starts, 1, begin) {
                if e == b {
                    let entries = (starts[(b - begin) as usize + 1] - base) as u64;
                    let bytes = entries * std::mem::size_of::<PixelEntryGpu>() as u64;
                    return Err(EntriesError::TooManyEntries {
                        entries,
                        bytes,
                        limit: self.entry_limit,
                    });
                }
                windows.push(window(b, e, base));
            }
        }
        Ok(windows)
    }

    /// The offsets at these pixel indices (≤ W·H, the last being the total).
    fn read_offsets(
        &self,
        ctx: &GpuContext,
        indices: impl Iterator<Item = u64>,
    ) -> Result<Vec<u32>, GpuError> {
        let indices: Vec<u64> = indices.collect();
        let gathered = ctx.storage_buffer_zeroed("tile offsets", indices.len() as u64 * 4);
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("tile offsets"),
            });
        for (k, &i) in indices.iter().enumerate() {
            encoder.copy_buffer_to_buffer(&self.offsets, i * 4, &gathered, k as u64 * 4, 4);
        }
        ctx.queue.submit([encoder.finish()]);
        ctx.read_u32s("tile offsets", &gathered, indices.len())
    }

    /// The windows of the last total, in order ([`Entries::read_total`]).
    pub fn windows(&self) -> &[EntryWindowGpu] {
        &self.windows
    }

    /// Makes window `index` the one the next fill, sort and march use.
    pub fn set_window(&self, ctx: &GpuContext, index: usize) {
        self.write_window(ctx, &self.windows[index]);
    }

    /// Makes `window` (one of [`Entries::windows`], or part of one: the same entry base)
    /// the one the next fill, sort and march use.
    pub fn write_window(&self, ctx: &GpuContext, window: &EntryWindowGpu) {
        ctx.queue
            .write_buffer(&self.window, 0, bytemuck::bytes_of(window));
        self.current.set(*window);
    }

    /// Casts only rows `begin..end` (`None`: all) from the next [`Entries::read_total`]
    /// on: its windows hold their pixels only.
    pub fn set_rows(&mut self, rows: Option<(u32, u32)>) {
        self.cast_pixels = rows_pixels(rows, self.width, self.height);
    }

    /// The uniform [`EntryWindowGpu`] buffer (for the march's bind group).
    pub fn window(&self) -> &wgpu::Buffer {
        &self.window
    }

    /// Caps the entry buffer at `bytes` (at most the device's binding), so that tests
    /// can make a frame need tiles; takes effect at the next total.
    pub fn set_entry_limit(&mut self, ctx: &GpuContext, bytes: u64) {
        self.entry_limit = bytes.min(
            ctx.limits
                .max_storage_buffer_binding_size
                .min(ctx.limits.max_buffer_size),
        );
        self.fill = None;
    }

    /// The selection and the entry lists for `camera`, one after the other.
    pub fn build(
        &mut self,
        ctx: &GpuContext,
        visible: &VisibleFaces,
        camera: &CameraUniform,
    ) -> Result<u32, EntriesError> {
        visible.run(ctx, camera)?;
        self.run(ctx, camera)
    }

    /// The lists of the last [`Entries::run`], read back in the twin's layout (for tests;
    /// a frame keeps them on the device).
    pub fn read_lists(&self, ctx: &GpuContext) -> Result<EntryLists, GpuError> {
        let pixels = self.width as usize * self.height as usize;
        let counts = ctx.read_u32s("entry counts", &self.counts, pixels)?;
        let offsets = ctx.read_u32s("entry offsets", &self.offsets, pixels)?;
        let total = self.last_total;
        let entry_bytes = std::mem::size_of::<PixelEntryGpu>() as u64;
        let bytes = match &self.fill {
            Some(fill) if total > 0 => {
                ctx.read_buffer("entries", &fill.entries, total as u64 * entry_bytes)?
            }
            _ => Vec::new(),
        };
        let raw: Vec<PixelEntryGpu> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(EntryLists {
            width: self.width,
            height: self.height,
            counts,
            offsets,
            total,
            entries: raw
                .into_iter()
                .map(|e| Entry {
                    face: e.face,
                    t: e.t,
                })
                .collect(),
        })
    }

    /// The (x, y, z) workgroups of the last count and fill dispatches, read back (for
    /// tests): x × y blocks over the drawn faces, z row bands.
    pub fn read_draw_grid(&self, ctx: &GpuContext) -> Result<[u32; 3], GpuError> {
        let grid = ctx.read_u32s("raster grid", &self.draw_grid, 3)?;
        Ok([grid[0], grid[1], grid[2]])
    }

    /// `[p]`: how many entries pixel `p = j · width + i` has.
    pub fn counts(&self) -> &wgpu::Buffer {
        &self.counts
    }

    /// `[p]`: where pixel `p`'s entries start; `[W·H]`: the total (`W·H + 1` words).
    pub fn offsets(&self) -> &wgpu::Buffer {
        &self.offsets
    }

    /// The [`PixelEntryGpu`] lists, each sorted by t then face.
    pub fn entries(&self) -> &wgpu::Buffer {
        &self.fill.as_ref().expect("set in new").entries
    }

    /// `[0]`: the total entry count of the last run (then two status words, see
    /// shaders/entry_offsets.wgsl).
    pub fn total(&self) -> &wgpu::Buffer {
        &self.total
    }

    /// The total entry count of the last run.
    pub fn last_total(&self) -> u32 {
        self.last_total
    }

    /// Entries the entry buffer holds now.
    pub fn capacity(&self) -> u64 {
        self.fill.as_ref().map_or(0, |f| f.capacity)
    }

    /// Bytes of this stage's buffers (the shared mesh and selection buffers excluded).
    pub fn memory_bytes(&self) -> u64 {
        let pixels = self.width as u64 * self.height as u64;
        3 * pixels * 4
            + self.pixel_grid_blocks() * 4
            + STATUS_WORDS * 4
            + 12
            + self.drawn.size()
            + 12
            + 16
            + 12
            + 16
            + self.capacity() * std::mem::size_of::<PixelEntryGpu>() as u64
            + std::mem::size_of::<CameraUniform>() as u64
            + 2 * std::mem::size_of::<BlockParams>() as u64
    }

    fn pixel_grid_blocks(&self) -> u64 {
        (self.width as u64 * self.height as u64)
            .div_ceil(WORKGROUP_SIZE as u64)
            .max(1)
    }
}

/// The pixels `[begin, end)` of rows `begin..end` (`None`: all) of a `width` × `height`
/// image.
pub fn rows_pixels(rows: Option<(u32, u32)>, width: u32, height: u32) -> (u32, u32) {
    let pixels = width * height;
    match rows {
        Some((begin, end)) => {
            let b = (begin * width).min(pixels);
            (b, (end * width).min(pixels).max(b))
        }
        None => (0, pixels),
    }
}

/// `windows` clipped to the pixels `[begin, end)`; a clipped window keeps its entry
/// base. At least one window, empty if need be: the first resets the march's counters.
pub fn clip_windows(windows: &[EntryWindowGpu], (begin, end): (u32, u32)) -> Vec<EntryWindowGpu> {
    let clipped: Vec<EntryWindowGpu> = windows
        .iter()
        .map(|w| EntryWindowGpu {
            pixel_begin: w.pixel_begin.max(begin),
            pixel_end: w.pixel_end.min(end),
            ..*w
        })
        .filter(|w| w.pixel_begin < w.pixel_end)
        .collect();
    if clipped.is_empty() {
        vec![EntryWindowGpu {
            pixel_begin: begin,
            pixel_end: begin,
            ..windows[0]
        }]
    } else {
        clipped
    }
}

/// The dispatch over `pixels` pixels of a pass whose shader takes blocks as
/// `block_index(wg, workgroups_x)`: at most `workgroups_x` along x, so that the index
/// means the same as in the whole grid.
pub fn window_grid(workgroups_x: u32, pixels: u32) -> [u32; 2] {
    let blocks = pixels.div_ceil(WORKGROUP_SIZE);
    let x = blocks.min(workgroups_x);
    if x == 0 {
        return [0, 0];
    }
    [x, blocks.div_ceil(x)]
}
