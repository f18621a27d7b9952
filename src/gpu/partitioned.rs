//! The paper's algorithm in one process: a mesh split into parts (src/partition), each
//! part on the device as its own arrays with the whole mesh's origin, Δt and step cap
//! ([`PartGlobals`]), each ray-cast into segments, and the segments of all parts
//! composited by depth. The same algorithm the MPI ranks run, with the parts marched one
//! after another on one GPU. On a GPU the segments stay on the device and are
//! composited there (src/gpu/composite.rs); the CPU compositor (src/composite, the
//! device's twin) does it on a CPU adapter (faster there, measured), for a pixel too
//! deep for the device's sort, for more than [`MAX_GPU_COMPOSITE_PARTS`] parts, or when
//! asked ([`PartitionedRenderer::set_gpu_composite`]).
//!
//! **P-independence.** A point shared by two parts is the same f32 bits in both (one
//! origin), and a part's local vertex ids keep the whole mesh's order
//! (src/partition/subdomain.rs), so every edge's canonical direction, and with it every
//! Plücker sign, is the same on either side of a cut: the face a ray leaves one part by
//! is the face the next part's march enters by. The eye start goes only to the part
//! that holds the eye's tet, located once in the whole mesh.

use crate::camera::Camera;
use crate::composite::{add_eye_offsets, composite_sorted_image, count_pixels, sort_segments};
use crate::film::Image;
use crate::gpu::composite::{Composite, SegmentCompositor, MAX_GPU_COMPOSITE_PARTS};
use crate::gpu::device::GpuContext;
use crate::gpu::layout::CameraUniform;
use crate::gpu::mesh_buffers::MeshArrays;
use crate::gpu::mesh_textures::MeshFetch;
use crate::gpu::renderer::{
    padded_box, GpuFrameStats, GpuRenderError, GpuRenderOptions, GpuRenderer, PartGlobals,
    RaySegment,
};
use crate::gpu::twin::entries::{EyeLocator, EyeStart};
use crate::gpu::twin::v3;
use crate::mesh::TetMesh;
use crate::partition::subdomain::split;
use crate::partition::Partition;
use crate::topology::Topology;
use crate::transfer::TransferFunction;
use std::time::Instant;

/// Some rows of one part: a task of a partitioned frame ([`PartitionedRenderer::render_tasks`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PartRows {
    pub part: usize,
    /// Rows `begin..end`; `None`: all.
    pub rows: Option<(u32, u32)>,
}

impl PartRows {
    /// All of part `part`.
    pub fn whole(part: usize) -> Self {
        Self { part, rows: None }
    }
}

/// Counts and times of one partitioned frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PartitionedStats {
    /// Per part, its own counters and the time of its (synchronised) frame: the sums of
    /// its tasks'.
    pub parts: Vec<GpuFrameStats>,
    /// Per task of the frame, in the order given.
    pub tasks: Vec<GpuFrameStats>,
    /// Segments of all parts.
    pub segments: u64,
    /// Pixels with at least one segment.
    pub rays: u64,
    /// Pixels whose segments come from 3 or more parts, interleaved in depth (a part's
    /// segments not all contiguous in the sorted order).
    pub interleaved_pixels: u64,
    /// Seconds: ray casting (all parts, one after another), the depth sort, the merge
    /// (front-to-back over), and the whole frame.
    pub cast_seconds: f64,
    pub sort_seconds: f64,
    pub merge_seconds: f64,
    pub frame_seconds: f64,
    pub eye_inside: bool,
    /// Whether the segments were composited on the device (else on the host).
    pub gpu_composite: bool,
}

impl PartitionedStats {
    pub fn tet_steps(&self) -> u64 {
        self.parts.iter().map(|p| p.tet_steps).sum()
    }

    pub fn step_cap_hits(&self) -> u64 {
        self.parts.iter().map(|p| p.step_cap_hits).sum()
    }

    /// The paper's load imbalance 1 − avg / max (its Equation 2) of the parts' tet steps:
    /// independent of machine noise.
    pub fn imbalance_steps(&self) -> f64 {
        imbalance(self.parts.iter().map(|p| p.tet_steps as f64))
    }

    /// The same of the parts' frame times.
    pub fn imbalance_time(&self) -> f64 {
        imbalance(self.parts.iter().map(|p| p.seconds.frame))
    }
}

/// 1 − avg / max of `values` (0 for none or all zero).
pub fn imbalance(values: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = values.collect();
    let max = v.iter().copied().fold(0.0, f64::max);
    if v.is_empty() || max <= 0.0 {
        return 0.0;
    }
    1.0 - v.iter().sum::<f64>() / v.len() as f64 / max
}

/// Device bytes per tet of the largest array at worst: empty-space skipping's face slots,
/// one 16-byte record per unique face (src/gpu/skip.rs), at most 4 per tet (about 2 in
/// a connected mesh, so this plans conservatively).
const LARGEST_BYTES_PER_TET: u64 = 64;

/// The largest array one binding may hold on `limits`' device.
pub fn binding_bytes(limits: &wgpu::Limits) -> u64 {
    limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size)
}

/// The fewest parts whose per-tet arrays each fit one binding, for a mesh of `tets`:
/// the largest array's bytes over the binding, with 10 % for METIS's imbalance (≤ 3 %) and the
/// parts' cut-face overhead. 1 when the whole mesh fits.
pub fn parts_needed(tets: usize, limits: &wgpu::Limits) -> usize {
    let bytes = tets as u64 * LARGEST_BYTES_PER_TET;
    let binding = binding_bytes(limits).max(1);
    if bytes <= binding {
        return 1;
    }
    ((bytes as f64 * 1.1 / binding as f64).ceil() as usize).clamp(2, tets.max(2))
}

/// The variable that lowers the binding limit tetcast plans with (never what the device
/// allows): how CI forces automatic splitting on a small mesh.
pub const BINDING_LIMIT_VAR: &str = "TETCAST_MAX_BINDING_BYTES";

/// `limits` with the binding limit lowered to [`BINDING_LIMIT_VAR`]'s bytes when it is
/// set; an unreadable value is an error naming it.
pub fn apply_binding_limit_var(limits: &mut wgpu::Limits) -> Result<(), String> {
    let Ok(text) = std::env::var(BINDING_LIMIT_VAR) else {
        return Ok(());
    };
    let bytes: u64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{BINDING_LIMIT_VAR}={text}: not a byte count"))?;
    limits.max_storage_buffer_binding_size = limits.max_storage_buffer_binding_size.min(bytes);
    Ok(())
}

/// Whether every part of `partition` fits one binding (its largest array at worst).
pub fn parts_fit(partition: &Partition, limits: &wgpu::Limits) -> bool {
    oversized_part(partition, limits).is_none()
}

/// The first part of `partition` that does not fit one binding, and its tets.
pub fn oversized_part(partition: &Partition, limits: &wgpu::Limits) -> Option<(usize, usize)> {
    let binding = binding_bytes(limits);
    partition
        .counts()
        .into_iter()
        .enumerate()
        .find(|&(_, n)| n as u64 * LARGEST_BYTES_PER_TET > binding)
}

/// Where a perspective eye is, as a start in one part: located in the whole mesh's
/// arrays (host only, the parts' origin), so that exactly one part gets it.
pub struct PartEye {
    whole: MeshArrays,
    /// The whole mesh's padded box: an eye outside it is in no tet, so most views never
    /// build the BVH (on a 10M-tet mesh it took half a minute of the first frame).
    eye_box: (glam::Vec3, glam::Vec3),
    locator: Option<EyeLocator>,
    /// Per global tet: its part and its index there.
    part_of: Vec<u32>,
    local_of: Vec<u32>,
}

impl PartEye {
    /// `local_of[t]` is global tet t's index in its part `partition.part_of[t]`.
    pub fn new(whole: MeshArrays, partition: &Partition, local_of: Vec<u32>) -> Self {
        Self {
            eye_box: padded_box(&whole),
            whole,
            locator: None,
            part_of: partition.part_of.clone(),
            local_of,
        }
    }

    /// The eye's part and its start there (`None` orthographic or outside the mesh).
    pub fn locate(&mut self, camera: &Camera, width: u32, height: u32) -> Option<(u32, EyeStart)> {
        let uniform = CameraUniform::new(camera, width, height, self.whole.origin);
        if uniform.is_orthographic() {
            return None;
        }
        let at = v3(uniform.origin);
        let (lo, hi) = self.eye_box;
        if !(at.cmpge(lo).all() && at.cmple(hi).all()) {
            return None;
        }
        let whole = &self.whole;
        let eye = self
            .locator
            .get_or_insert_with(|| EyeLocator::new(whole))
            .locate(whole, v3(uniform.origin))?;
        let tet = eye.tet as usize;
        Some((
            self.part_of[tet],
            EyeStart {
                tet: self.local_of[tet],
                s: eye.s,
            },
        ))
    }
}

/// A partitioned mesh on one device, ready to render any camera.
pub struct PartitionedRenderer {
    parts: Vec<GpuRenderer>,
    eye: PartEye,
    /// Per part, the seconds its arrays, upload and pipelines took (view-independent).
    setup_seconds: Vec<f64>,
    ctx: GpuContext,
    globals: PartGlobals,
    /// The device compositor of the last image size, and whether to use it.
    compositor: Option<SegmentCompositor>,
    gpu_composite: bool,
    /// Frames cast so far: numbers each frame's shared entry lists
    /// ([`GpuRenderer::share_lists`]).
    frames_cast: u64,
}

impl PartitionedRenderer {
    /// Splits `mesh` by `partition` and uploads every part to `ctx`'s device.
    pub fn new(
        ctx: GpuContext,
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
        tf: &TransferFunction,
        partition: &Partition,
    ) -> Result<Self, GpuRenderError> {
        let globals = PartGlobals::of(mesh);
        let whole = MeshArrays::new_at(mesh, topology, field, globals.origin)?;
        let subdomains = split(mesh, topology, partition);
        let mut local_of = vec![0u32; mesh.tets.len()];
        let mut parts = Vec::with_capacity(subdomains.len());
        let mut setup_seconds = Vec::with_capacity(subdomains.len());
        for sub in &subdomains {
            for (local, &global) in sub.global_tet.iter().enumerate() {
                local_of[global as usize] = local as u32;
            }
            let part_field: Vec<f64> = sub
                .global_point
                .iter()
                .map(|&g| field[g as usize])
                .collect();
            let built = Instant::now();
            parts.push(GpuRenderer::new_part(
                ctx.clone(),
                &sub.mesh,
                &sub.topology,
                &part_field,
                tf,
                globals,
            )?);
            setup_seconds.push(built.elapsed().as_secs_f64());
        }
        // On a CPU adapter (lavapipe) the host sorts faster than the device's per-pixel
        // sort (forebody 512², 1.3M segments in 8 parts: 0.13–0.21 s against 0.50–1.16 s
        // on a 2-core EPYC), so there the host composites unless asked otherwise.
        let on_gpu = ctx.info.device_type != wgpu::DeviceType::Cpu;
        Ok(Self {
            gpu_composite: on_gpu && parts.len() <= MAX_GPU_COMPOSITE_PARTS,
            parts,
            eye: PartEye::new(whole, partition, local_of),
            setup_seconds,
            ctx,
            globals,
            compositor: None,
            frames_cast: 0,
        })
    }

    /// Makes every part's buffers and march pipelines for `width` × `height` frames now
    /// (a render of a new size does it itself, inside its frame time).
    pub fn prepare(&mut self, width: u32, height: u32) -> Result<(), GpuRenderError> {
        for part in &mut self.parts {
            part.prepare(width, height)?;
        }
        Ok(())
    }

    /// Turns empty-space skipping on or off in every part ([`GpuRenderer::set_skipping`]).
    pub fn set_skipping(&mut self, on: bool) -> Result<(), GpuRenderError> {
        for part in &mut self.parts {
            part.set_skipping(on)?;
        }
        Ok(())
    }

    /// Sets how every part's march reads its mesh ([`GpuRenderer::set_mesh_fetch`]).
    pub fn set_mesh_fetch(&mut self, fetch: MeshFetch) -> Result<(), GpuRenderError> {
        for part in &mut self.parts {
            part.set_mesh_fetch(fetch)?;
        }
        Ok(())
    }

    /// How the parts' marches read their meshes (the first part's: they choose alike
    /// unless a part's arrays exceed the device's textures).
    pub fn mesh_fetch(&self) -> MeshFetch {
        self.parts
            .first()
            .map_or(MeshFetch::Buffer, GpuRenderer::mesh_fetch)
    }

    /// Turns culling on or off in every part ([`GpuRenderer::set_culling`]).
    pub fn set_culling(&mut self, on: bool) {
        for part in &mut self.parts {
            part.set_culling(on);
        }
    }

    /// Replaces every part's transfer function ([`GpuRenderer::set_transfer_function`]).
    pub fn set_transfer_function(&mut self, tf: &TransferFunction) {
        for part in &mut self.parts {
            part.set_transfer_function(tf);
        }
    }

    /// Caps every part's entry buffer of `width` × `height` frames at `bytes`
    /// ([`GpuRenderer::set_entry_limit`]), so that tests can make part frames need tiles.
    pub fn set_entry_limit(
        &mut self,
        width: u32,
        height: u32,
        bytes: u64,
    ) -> Result<(), GpuRenderError> {
        for part in &mut self.parts {
            part.set_entry_limit(width, height, bytes)?;
        }
        Ok(())
    }

    /// Per part, the seconds of its view-independent set-up (arrays, upload, pipelines).
    pub fn part_setup_seconds(&self) -> &[f64] {
        &self.setup_seconds
    }

    /// Per part, the bytes it takes on the wire as the MPI scatter sends it: x, y, z
    /// and the field per point (f64 each), 4 vertex ids per tet (what a rank fetches to
    /// cast a part it does not hold, src/balance/dynamic.rs).
    pub fn part_bytes(&self) -> Vec<u64> {
        self.parts
            .iter()
            .map(|p| {
                let a = p.arrays();
                a.points.len() as u64 * 32 + a.tets.len() as u64 * 16
            })
            .collect()
    }

    /// Per part, its exterior faces (what its visible-face pass tests each frame).
    pub fn part_exterior_faces(&self) -> Vec<u64> {
        let faces = |p: &GpuRenderer| p.arrays().exterior_faces.len() as u64;
        self.parts.iter().map(faces).collect()
    }

    pub fn part_count(&self) -> usize {
        self.parts.len()
    }

    /// Composite on the device (the default on a GPU, up to [`MAX_GPU_COMPOSITE_PARTS`]
    /// parts) or on the host (the default on a CPU adapter).
    pub fn set_gpu_composite(&mut self, on: bool) {
        self.gpu_composite = on && self.parts.len() <= MAX_GPU_COMPOSITE_PARTS;
    }

    /// One frame: every part's segments, then the depth-sorted composite. Depth is from
    /// the eye (or view plane), as the unpartitioned renderer's.
    pub fn render(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
    ) -> Result<(Image, PartitionedStats), GpuRenderError> {
        let tasks: Vec<PartRows> = (0..self.parts.len()).map(PartRows::whole).collect();
        self.render_tasks(camera, width, height, options, &tasks)
    }

    /// One frame cast as `tasks` (each some rows of one part, src/balance), in order,
    /// then composited. The tasks must cover each part's rows once for the whole image;
    /// `stats.tasks` has each task's counters, `stats.parts` each part's sum.
    pub fn render_tasks(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
        tasks: &[PartRows],
    ) -> Result<(Image, PartitionedStats), GpuRenderError> {
        let mut queue = tasks.iter().copied();
        self.render_pool(camera, width, height, options, &mut |_| queue.next())
    }

    /// [`PartitionedRenderer::render_tasks`] with each task chosen by `next` once the one
    /// before is cast: it gets the last task's counters (`None` before the first) and
    /// gives the next task, or `None` when the frame is done (a pool or a steal decides
    /// by what the tasks cast so far cost).
    pub fn render_pool(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
        next: &mut dyn FnMut(Option<&GpuFrameStats>) -> Option<PartRows>,
    ) -> Result<(Image, PartitionedStats), GpuRenderError> {
        let start = Instant::now();
        // The tasks of one part in this frame march the lists its first task builds:
        // every virtual rank casts on this one device.
        self.frames_cast += 1;
        let serial = self.frames_cast;
        let mut tasks = Vec::new();
        let eye = self.eye.locate(camera, width, height);
        let mut stats = PartitionedStats {
            eye_inside: eye.is_some(),
            gpu_composite: self.gpu_composite,
            ..PartitionedStats::default()
        };
        let part_eye = |k: usize| eye.filter(|(p, _)| *p as usize == k).map(|(_, e)| e);
        let mut image = None;
        let mut segments: Vec<RaySegment> = Vec::new();
        if self.gpu_composite {
            if self.compositor.as_ref().map(|c| c.size()) != Some((width, height)) {
                let entries = self.parts[0].entries_pipelines();
                self.compositor = Some(SegmentCompositor::new(&self.ctx, entries, width, height)?);
            }
            let compositor = self.compositor.as_mut().expect("made above");
            compositor.begin()?;
            while let Some(task) = next(stats.tasks.last()) {
                tasks.push(task);
                let k = task.part;
                self.parts[k].share_lists(Some(serial));
                let st = self.parts[k].render_segments_on_device(
                    camera,
                    width,
                    height,
                    options,
                    part_eye(k),
                    k as u32,
                    task.rows,
                    compositor,
                )?;
                stats.tasks.push(st);
            }
            stats.cast_seconds = start.elapsed().as_secs_f64();
            let sort_start = Instant::now();
            match compositor.finish()? {
                Composite::Done {
                    image: composited,
                    segments,
                    rays,
                    interleaved,
                } => {
                    // One submission sorts and merges: its time is the sort's.
                    stats.sort_seconds = sort_start.elapsed().as_secs_f64();
                    stats.segments = segments;
                    stats.rays = rays;
                    stats.interleaved_pixels = interleaved;
                    image = Some(composited);
                }
                Composite::TooDeep { .. } => {
                    stats.gpu_composite = false;
                    segments = compositor.read_segments()?;
                }
            }
        } else {
            while let Some(task) = next(stats.tasks.last()) {
                tasks.push(task);
                let k = task.part;
                self.parts[k].share_lists(Some(serial));
                let (mut s, st) = self.parts[k].render_segments(
                    camera,
                    width,
                    height,
                    options,
                    part_eye(k),
                    k as u32,
                    task.rows,
                )?;
                segments.append(&mut s);
                stats.tasks.push(st);
            }
            stats.cast_seconds = start.elapsed().as_secs_f64();
        }
        let mut image = match image {
            Some(image) => image,
            None => {
                stats.segments = segments.len() as u64;
                let sort_start = Instant::now();
                sort_segments(&mut segments);
                stats.sort_seconds = sort_start.elapsed().as_secs_f64();
                let merge_start = Instant::now();
                let image = composite_sorted_image(width, height, &segments);
                stats.merge_seconds = merge_start.elapsed().as_secs_f64();
                let (rays, interleaved) = count_pixels(&segments);
                stats.rays = rays;
                stats.interleaved_pixels = interleaved;
                image
            }
        };
        let uniform = CameraUniform::rebased(
            camera,
            width,
            height,
            self.globals.origin,
            self.globals.radius,
        );
        add_eye_offsets(&mut image, &uniform);
        stats.parts = (0..self.parts.len())
            .map(|k| {
                let of_part = tasks.iter().zip(&stats.tasks).filter(|(t, _)| t.part == k);
                GpuFrameStats::sum(of_part.map(|(_, st)| st))
            })
            .collect();
        stats.frame_seconds = start.elapsed().as_secs_f64();
        Ok((image, stats))
    }
}
