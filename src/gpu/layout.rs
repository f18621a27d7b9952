//! The one Rust mirror of every WGSL struct in `shaders/` (keep in sync with
//! shaders/common.wgsl): `#[repr(C)]`, bytemuck `Pod`, padding spelled out.
//! tests/gpu_shaders.rs asks naga for each WGSL struct's size and member offsets and
//! compares them with these, so a drifted field fails CI without a GPU.

use crate::camera::Camera;
use bytemuck::{Pod, Zeroable};
use glam::DVec3;

/// Threads per workgroup of the 1-D passes (shaders/common.wgsl `WORKGROUP_SIZE`).
pub const WORKGROUP_SIZE: u32 = 256;

/// `CameraUniform::mode` of a perspective camera (shaders/common.wgsl).
pub const MODE_PERSPECTIVE: u32 = 0;
/// `CameraUniform::mode` of an orthographic camera (shaders/common.wgsl).
pub const MODE_ORTHOGRAPHIC: u32 = 1;

/// The camera in mesh-local f32 coordinates. Keep in sync with shaders/common.wgsl
/// `Camera`: each `[f32; 3]` is a WGSL `vec3<f32>` (align 16) whose fourth word is the
/// scalar after it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct CameraUniform {
    /// Eye (perspective) or view-plane centre (orthographic), world minus mesh origin.
    pub origin: [f32; 3],
    pub mode: u32,
    pub forward: [f32; 3],
    pub tan_half: f32,
    pub right: [f32; 3],
    pub aspect: f32,
    pub up: [f32; 3],
    pub parallel_scale: f32,
    pub near: f32,
    /// `f32::MAX` for an infinite far plane (no infinities in uniforms).
    pub far: f32,
    pub width: u32,
    pub height: u32,
    /// |F| / |π| at most, over the image: how a Plücker side value (world²) scales to the
    /// raster's edge function (pixel units), for the raster's candidate margin
    /// (shaders/raster_common.wgsl, src/gpu/twin/entries.rs).
    pub raster_rho: f32,
    /// A bound on |ray origin| over the image's rays (mesh-local), for the error bound of
    /// the Plücker side values ([`crate::gpu::twin::plucker::side_error_bound`]).
    pub origin_bound: f32,
    /// The rays' origins are rebased near the mesh (see [`CameraUniform::rebased`]): the
    /// distance along `forward` from the eye (or view plane) to the plane they start on;
    /// a pixel's t then runs from that plane, and `ray_shift` (over the ray's cosine
    /// with `forward`) is added back to its depth.
    pub ray_shift: f32,
    pub _pad0: u32,
    /// The centre of that plane (mesh-local): a pixel's origin is `ray_base + right ·
    /// x · base_x + up · y · base_y` for its NDC (x, y). Without a shift: the eye
    /// (`base_x = base_y = 0`) or the view-plane centre (`base_x = h · aspect`,
    /// `base_y = h`).
    pub ray_base: [f32; 3],
    pub base_x: f32,
    pub base_y: f32,
    /// The rows cast, `row_begin..row_end` (the whole image unless a rank casts some
    /// rows of a part, src/balance): the raster clips each face's box to them and the
    /// march leaves the other pixels without a start.
    pub row_begin: u32,
    pub row_end: u32,
    pub _pad3: u32,
}

impl CameraUniform {
    /// `camera` for a `width` × `height` image, relative to `mesh_origin` (the world
    /// position of the mesh-local zero, [`crate::gpu::mesh_buffers::MeshArrays::origin`]).
    /// The subtraction happens in f64, then each value is rounded to f32 once.
    pub fn new(camera: &Camera, width: u32, height: u32, mesh_origin: DVec3) -> Self {
        let basis = camera.basis();
        let v3 = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
        let finite = |x: f64| (x as f32).clamp(-f32::MAX, f32::MAX);
        let (near, far) = camera.clipping_range;
        let aspect = width as f64 / height.max(1) as f64;
        let (half_w, half_h) = (0.5 * width as f64, 0.5 * height as f64);
        let origin = camera.position - mesh_origin;
        // ρ = |F| / |π| (see the raster's module notes): half_w · half_h · |d0| / (T² ·
        // aspect), T the parallel scale or tan(angle / 2), |d0| ≤ √(1 + T²(aspect² + 1))
        // the unnormalised pixel direction (1 for parallel rays).
        let (rho, origin_bound) = if camera.parallel {
            let h = camera.parallel_scale;
            (
                half_w * half_h / (h * h * aspect),
                origin.length() + h * (aspect * aspect + 1.0).sqrt(),
            )
        } else {
            let tan = (camera.view_angle.to_radians() * 0.5).tan();
            let d0 = (1.0 + tan * tan * (aspect * aspect + 1.0)).sqrt();
            (half_w * half_h * d0 / (tan * tan * aspect), origin.length())
        };
        Self {
            origin: v3(camera.position - mesh_origin),
            mode: if camera.parallel {
                MODE_ORTHOGRAPHIC
            } else {
                MODE_PERSPECTIVE
            },
            forward: v3(basis.forward),
            tan_half: (camera.view_angle.to_radians() * 0.5).tan() as f32,
            right: v3(basis.right),
            aspect: aspect as f32,
            up: v3(basis.up),
            parallel_scale: camera.parallel_scale as f32,
            near: finite(near),
            far: finite(far),
            width,
            height,
            raster_rho: finite(rho * (1.0 + 1e-6)),
            origin_bound: finite(origin_bound * (1.0 + 1e-6)),
            ray_shift: 0.0,
            _pad0: 0,
            ray_base: v3(origin),
            base_x: if camera.parallel {
                (camera.parallel_scale * aspect) as f32
            } else {
                0.0
            },
            base_y: if camera.parallel {
                camera.parallel_scale as f32
            } else {
                0.0
            },
            row_begin: 0,
            row_end: height,
            _pad3: 0,
        }
    }

    /// This uniform casting only rows `rows.0..rows.1` (clamped to the image).
    pub fn with_rows(mut self, rows: Option<(u32, u32)>) -> Self {
        if let Some((begin, end)) = rows {
            self.row_end = end.min(self.height);
            self.row_begin = begin.min(self.row_end);
        }
        self
    }

    /// [`CameraUniform::new`] with every ray's origin moved, in f64, to the plane
    /// perpendicular to the view that touches the sphere of `radius` about the mesh-local
    /// zero (when the eye or view plane lies farther away): far eyes keep their precision,
    /// since a Plücker side's rounding grows with |origin| (src/gpu/twin/plucker.rs) and
    /// an f32 eye 1e6 diagonals away is itself off by 0.1 diagonal. The rays are the same
    /// lines; t starts on the plane, and depths get the shift back.
    pub fn rebased(
        camera: &Camera,
        width: u32,
        height: u32,
        mesh_origin: DVec3,
        radius: f64,
    ) -> Self {
        let mut u = Self::new(camera, width, height, mesh_origin);
        let basis = camera.basis();
        let origin = camera.position - mesh_origin;
        // Distance along forward from the eye to the sphere's nearest plane.
        let shift = (-origin.dot(basis.forward) - radius).max(0.0);
        if shift > 0.0 && shift.is_finite() {
            let base = origin + basis.forward * shift;
            let aspect = width as f64 / height.max(1) as f64;
            let (bx, by) = if camera.parallel {
                let h = camera.parallel_scale;
                (h * aspect, h)
            } else {
                let tan = (camera.view_angle.to_radians() * 0.5).tan();
                (shift * tan * aspect, shift * tan)
            };
            u.ray_shift = shift as f32;
            u.ray_base = [base.x as f32, base.y as f32, base.z as f32];
            u.base_x = bx as f32;
            u.base_y = by as f32;
            u.origin_bound = ((base.length() + (bx * bx + by * by).sqrt()) * (1.0 + 1e-6)) as f32;
        }
        u
    }

    pub fn is_orthographic(&self) -> bool {
        self.mode == MODE_ORTHOGRAPHIC
    }
}

/// Sizes of a blocked 1-D pass. Keep in sync with shaders/common.wgsl `BlockParams`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct BlockParams {
    pub item_count: u32,
    /// `ceil(item_count / WORKGROUP_SIZE)`, at least 1.
    pub block_count: u32,
    /// Workgroups along x of the 2-D dispatch grid.
    pub workgroups_x: u32,
    pub _pad0: u32,
}

impl BlockParams {
    /// The blocks of `item_count` items and a 2-D grid of at most
    /// `max_workgroups_per_dimension` along each axis; `None` if even that is too small.
    pub fn new(item_count: u32, max_workgroups_per_dimension: u32) -> Option<(Self, [u32; 2])> {
        let block_count = item_count.div_ceil(WORKGROUP_SIZE).max(1);
        let max = max_workgroups_per_dimension.max(1);
        let workgroups_x = block_count.min(max);
        let workgroups_y = block_count.div_ceil(workgroups_x);
        (workgroups_y <= max).then_some((
            Self {
                item_count,
                block_count,
                workgroups_x,
                _pad0: 0,
            },
            [workgroups_x, workgroups_y],
        ))
    }
}

/// An exterior face. Keep in sync with shaders/common.wgsl `ExteriorFace`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct ExteriorFaceGpu {
    /// `tet * 4 + local face`: also the index of the face's plane in the planes array.
    pub tet_face: u32,
    /// Vertex ids, counter-clockwise seen from outside the mesh.
    pub v0: u32,
    pub v1: u32,
    pub v2: u32,
}

impl ExteriorFaceGpu {
    /// The device's record of a topology face.
    pub fn of(face: &crate::topology::ExteriorFace) -> Self {
        let [v0, v1, v2] = face.vertices;
        Self {
            tet_face: face.tet * 4 + face.face as u32,
            v0,
            v1,
            v2,
        }
    }

    pub fn tet(&self) -> u32 {
        self.tet_face >> 2
    }
    pub fn local_face(&self) -> u32 {
        self.tet_face & 3
    }
}

/// `MarchParamsGpu::integrator` of the exact segments (shaders/march_common.wgsl).
pub const MARCH_EXACT: u32 = 0;
/// `MarchParamsGpu::integrator` of the fixed Δt (shaders/march_common.wgsl).
pub const MARCH_FIXED: u32 = 1;
/// `MarchParamsGpu::integrator` of the adaptive per-tet rate (shaders/march_common.wgsl).
pub const MARCH_ADAPTIVE: u32 = 2;
/// `MarchParamsGpu::integrator` of the pre-integration table (shaders/march_common.wgsl).
pub const MARCH_PREINTEGRATED: u32 = 3;

/// The march's settings. Keep in sync with shaders/march_common.wgsl `MarchParams`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct MarchParamsGpu {
    /// Stop a ray once its optical depth reaches this
    /// ([`crate::gpu::twin::integrate::termination_depth`]; f32::MAX never stops).
    pub termination_depth: f32,
    pub step_cap: u32,
    /// Breakpoints in the TF table buffer.
    pub tf_count: u32,
    /// The perspective eye's tet, or `NO_NEIGHBOR`.
    pub eye_tet: u32,
    pub eye_s: f32,
    /// [`MARCH_EXACT`], [`MARCH_FIXED`], [`MARCH_ADAPTIVE`] or [`MARCH_PREINTEGRATED`].
    pub integrator: u32,
    /// [`crate::gpu::twin::Integrator::step_parameter`]: Δt of the fixed integrator
    /// (world units), ε of the adaptive one.
    pub dt: f32,
    pub workgroups_x: u32,
    /// The TF lookup table of the fixed integrator (`crate::gpu::twin::integrate::TfLut`),
    /// after the control points in the TF buffer: s of its entry 0, entries per unit s,
    /// entries.
    pub lut_s0: f32,
    pub lut_per_unit: f32,
    pub lut_count: u32,
    /// Segment mode: the slot of pixel `p`'s eye-start segment is this plus
    /// `p − window.pixel_begin` (the entries' slots come first).
    pub segment_eye_base: u32,
    /// The pre-integration table's layout
    /// ([`crate::gpu::twin::preintegrate::TableLayout`]); zero for other integrators.
    pub preint_size: u32,
    pub preint_lengths: u32,
    pub preint_s0: f32,
    pub preint_per_unit: f32,
    pub preint_l_max: f32,
    /// Which pixels one invocation each: MARCH_PIXELS_ALL (the window's), _ANCHORS (the
    /// refinement's every other pixel of every other row) or _LISTED (its list), as
    /// src/gpu/refine.rs says.
    pub pixel_mode: u32,
    pub preint_pad1: u32,
    pub preint_pad2: u32,
}

/// The march's compositing state (function-local in WGSL; mirrored because it is a
/// shared struct). Keep in sync with shaders/march_common.wgsl `MarchComposite`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct MarchCompositeGpu {
    pub rgb: [f32; 3],
    pub depth: f32,
    pub transmittance: f32,
    /// WGSL rounds the struct up to vec3's 16-byte alignment.
    pub _pad: [f32; 3],
}

/// One WGSL struct and its Rust mirror, for the layout test: the struct's name in
/// shaders/common.wgsl, the mirror's size and its members' names and offsets in order.
pub struct MirroredStruct {
    pub wgsl_name: &'static str,
    pub size: usize,
    pub members: Vec<(&'static str, usize)>,
}

macro_rules! mirrored {
    ($wgsl:literal, $ty:ty, [$($field:ident),* $(,)?]) => {
        MirroredStruct {
            wgsl_name: $wgsl,
            size: std::mem::size_of::<$ty>(),
            members: vec![$((stringify!($field), std::mem::offset_of!($ty, $field))),*],
        }
    };
}

/// Every mirrored struct (tests/gpu_shaders.rs checks each against naga's layout).
pub fn mirrored_structs() -> Vec<MirroredStruct> {
    vec![
        mirrored!(
            "Camera",
            CameraUniform,
            [
                origin,
                mode,
                forward,
                tan_half,
                right,
                aspect,
                up,
                parallel_scale,
                near,
                far,
                width,
                height,
                raster_rho,
                origin_bound,
                ray_shift,
                _pad0,
                ray_base,
                base_x,
                base_y,
                row_begin,
                row_end,
                _pad3
            ]
        ),
        mirrored!(
            "BlockParams",
            BlockParams,
            [item_count, block_count, workgroups_x, _pad0]
        ),
        mirrored!("ExteriorFace", ExteriorFaceGpu, [tet_face, v0, v1, v2]),
        mirrored!("PixelEntry", PixelEntryGpu, [face, t]),
        mirrored!(
            "FrameSegment",
            FrameSegmentGpu,
            [rgba, t_in, t_out, pixel, key]
        ),
        mirrored!(
            "SegmentGather",
            SegmentGatherGpu,
            [part, has_eye, eye_base, _pad]
        ),
        mirrored!(
            "MarchParams",
            MarchParamsGpu,
            [
                termination_depth,
                step_cap,
                tf_count,
                eye_tet,
                eye_s,
                integrator,
                dt,
                workgroups_x,
                lut_s0,
                lut_per_unit,
                lut_count,
                segment_eye_base,
                preint_size,
                preint_lengths,
                preint_s0,
                preint_per_unit,
                preint_l_max,
                pixel_mode,
                preint_pad1,
                preint_pad2
            ]
        ),
        mirrored!(
            "MarchComposite",
            MarchCompositeGpu,
            [rgb, depth, transmittance]
        ),
        mirrored!(
            "EntryWindow",
            EntryWindowGpu,
            [pixel_begin, pixel_end, entry_base, _pad]
        ),
    ]
}

/// The pixels whose entry lists are on the device at once and their entries' base
/// offset (src/gpu/entries.rs tiles). Keep in sync with shaders/common.wgsl
/// `EntryWindow`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct EntryWindowGpu {
    pub pixel_begin: u32,
    pub pixel_end: u32,
    pub entry_base: u32,
    pub _pad: u32,
}

impl EntryWindowGpu {
    /// All `pixels` of the image, lists from offset 0.
    pub fn whole(pixels: u32) -> Self {
        Self {
            pixel_begin: 0,
            pixel_end: pixels,
            entry_base: 0,
            _pad: 0,
        }
    }

    /// The window's pixel count.
    pub fn pixels(&self) -> u32 {
        self.pixel_end.saturating_sub(self.pixel_begin)
    }
}

/// One entry of a pixel's list. Keep in sync with shaders/raster_common.wgsl
/// `PixelEntry` (CPU twin: `crate::gpu::twin::entries::Entry`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PixelEntryGpu {
    /// Exterior face id (index into the exterior-face array).
    pub face: u32,
    /// Ray parameter where the pixel's ray crosses the face's plane.
    pub t: f32,
}

/// One ray segment of a partitioned frame on the device. Keep in sync with
/// shaders/segments_common.wgsl `FrameSegment` (CPU twin:
/// `crate::gpu::renderer::RaySegment`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct FrameSegmentGpu {
    /// Premultiplied RGB and alpha of the segment alone.
    pub rgba: [f32; 4],
    /// t of its first and last points integrated, in the rebased frame.
    pub t_in: f32,
    pub t_out: f32,
    pub pixel: u32,
    /// part << 11 | the start's place in the part's list for the pixel.
    pub key: u32,
}

/// The uniform of shaders/segments_gather.wgsl (`SegmentGather`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct SegmentGatherGpu {
    pub part: u32,
    /// 1 when the part's slots hold an eye segment per window pixel from `eye_base` on.
    pub has_eye: u32,
    pub eye_base: u32,
    pub _pad: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_params_cover_the_items() {
        let (p, [x, y]) = BlockParams::new(1_000_000, 65_535).expect("fits");
        assert_eq!(p.block_count, 3907);
        assert!(x * y >= p.block_count && x == p.workgroups_x);
        let (p, [x, y]) = BlockParams::new(300 * 256, 100).expect("fits");
        assert_eq!((p.block_count, x, y), (300, 100, 3));
        assert!(BlockParams::new(u32::MAX, 10).is_none());
        assert_eq!(BlockParams::new(0, 65_535).expect("fits").0.block_count, 1);
    }
}
