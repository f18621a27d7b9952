//! The paper's algorithm in one process: a mesh split into parts (src/partition), each
//! part on the device as its own arrays with the whole mesh's origin, Δt and step cap
//! ([`PartGlobals`]), each ray-cast into segments ([`GpuRenderer::render_segments`]),
//! and the segments of all parts composited by depth (src/composite). The same
//! algorithm the MPI ranks run, with the parts marched one after another on one GPU.
//!
//! **P-independence.** A point shared by two parts is the same f32 bits in both (one
//! origin), and a part's local vertex ids keep the whole mesh's order
//! (src/partition/subdomain.rs), so every edge's canonical direction, and with it every
//! Plücker sign, is the same on either side of a cut: the face a ray leaves one part by
//! is the face the next part's march enters by. The eye start goes only to the part
//! that holds the eye's tet, located once in the whole mesh.

use crate::camera::Camera;
use crate::composite::{composite_sorted_image, count_pixels, sort_segments};
use crate::film::Image;
use crate::gpu::device::GpuContext;
use crate::gpu::layout::CameraUniform;
use crate::gpu::mesh_buffers::MeshArrays;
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

/// Counts and times of one partitioned frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PartitionedStats {
    /// Per part, its own counters and the time of its (synchronised) frame.
    pub parts: Vec<GpuFrameStats>,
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

/// Device bytes per tet of the largest per-tet array (the planes: 4 × vec4<f32>).
const PLANE_BYTES_PER_TET: u64 = 64;

/// The largest array one binding may hold on `limits`' device.
pub fn binding_bytes(limits: &wgpu::Limits) -> u64 {
    limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size)
}

/// The fewest parts whose per-tet arrays each fit one binding, for a mesh of `tets`:
/// the planes' bytes over the binding, with 10 % for METIS's imbalance (≤ 3 %) and the
/// parts' cut-face overhead. 1 when the whole mesh fits.
pub fn parts_needed(tets: usize, limits: &wgpu::Limits) -> usize {
    let bytes = tets as u64 * PLANE_BYTES_PER_TET;
    let binding = binding_bytes(limits).max(1);
    if bytes <= binding {
        return 1;
    }
    ((bytes as f64 * 1.1 / binding as f64).ceil() as usize).clamp(2, tets.max(2))
}

/// Whether every part of `partition` fits one binding (its planes being the largest).
pub fn parts_fit(partition: &Partition, limits: &wgpu::Limits) -> bool {
    let binding = binding_bytes(limits);
    partition
        .counts()
        .iter()
        .all(|&n| n as u64 * PLANE_BYTES_PER_TET <= binding)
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
        Ok(Self {
            parts,
            eye: PartEye::new(whole, partition, local_of),
            setup_seconds,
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

    /// Per part, the seconds of its view-independent set-up (arrays, upload, pipelines).
    pub fn part_setup_seconds(&self) -> &[f64] {
        &self.setup_seconds
    }

    pub fn part_count(&self) -> usize {
        self.parts.len()
    }

    /// One frame: every part's segments, then the depth-sorted composite.
    pub fn render(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
    ) -> Result<(Image, PartitionedStats), GpuRenderError> {
        let start = Instant::now();
        let eye = self.eye.locate(camera, width, height);
        let mut segments: Vec<RaySegment> = Vec::new();
        let mut stats = PartitionedStats {
            eye_inside: eye.is_some(),
            ..PartitionedStats::default()
        };
        for (k, part) in self.parts.iter_mut().enumerate() {
            let part_eye = eye.filter(|(p, _)| *p as usize == k).map(|(_, e)| e);
            let (mut s, st) =
                part.render_segments(camera, width, height, options, part_eye, k as u32)?;
            segments.append(&mut s);
            stats.parts.push(st);
        }
        stats.cast_seconds = start.elapsed().as_secs_f64();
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
        stats.frame_seconds = start.elapsed().as_secs_f64();
        Ok((image, stats))
    }
}
