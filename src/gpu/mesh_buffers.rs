//! The mesh on the device: f32 arrays relative to a mesh-local origin (the bounding-box
//! centre, so coordinates keep f32's precision wherever the mesh sits in the world),
//! checked against the device's binding and buffer limits before anything is uploaded.
//!
//! Arrays and bytes (src/info.rs `GPU_BYTES_PER_*` is the same sum):
//! - points      `vec4<f32>` per point: x, y, z relative to the origin, w = the field
//!   (16 B; the march gets a vertex's position and value in one load)
//! - tets        `vec4<u32>` vertex ids per tet (16 B)
//! - neighbors   `vec4<u32>` tet across each local face or NO_NEIGHBOR (16 B)
//! - exterior faces  [`ExteriorFaceGpu`] per exterior face (16 B)
//!
//! No face planes: the passes that need a face's plane derive it from its three
//! vertices, which they load anyway (shaders/common.wgsl `face_plane`); a per-tet plane
//! array would be the largest, 64 B per tet.

use crate::gpu::device::GpuContext;
use crate::gpu::layout::ExteriorFaceGpu;
use crate::mesh::TetMesh;
use crate::topology::Topology;
use glam::DVec3;

/// Why a mesh cannot go to the device as one set of bindings.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MeshBuffersError {
    #[error(
        "the {array} array needs {bytes} bytes, but the device allows {limit} per \
         {limit_name}; render it in parts (--partitions P; `render` picks P itself)"
    )]
    ArrayTooLarge {
        array: &'static str,
        bytes: u64,
        limit: u64,
        limit_name: &'static str,
    },
    #[error("the field has {values} values, the mesh has {points} points")]
    FieldLength { values: usize, points: usize },
    #[error(
        "the field is not finite at point {point} ({value}); the march integrates finite \
         fields only"
    )]
    NonFiniteField { point: usize, value: String },
    #[error("{count} {what} are more than the 2^32 a u32 index holds")]
    TooMany { what: &'static str, count: usize },
}

/// The host-side f32 arrays exactly as they are uploaded; the CPU twins read these.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshArrays {
    /// World position of the mesh-local zero (the bounding-box centre), f64.
    pub origin: DVec3,
    pub points: Vec<[f32; 4]>,
    /// The field per point (= `points[..][3]`), for the host's twins; not uploaded.
    pub scalars: Vec<f32>,
    pub tets: Vec<[u32; 4]>,
    pub neighbors: Vec<[u32; 4]>,
    pub exterior_faces: Vec<ExteriorFaceGpu>,
}

impl MeshArrays {
    /// The arrays of `mesh` with `topology` and one point `field`, relative to the
    /// centre of the mesh's box.
    pub fn new(
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
    ) -> Result<Self, MeshBuffersError> {
        let (lo, hi) = mesh.bounds();
        let origin = if mesh.tets.is_empty() {
            DVec3::ZERO
        } else {
            (lo + hi) * 0.5
        };
        Self::new_at(mesh, topology, field, origin)
    }

    /// The arrays relative to `origin`: the parts of a partitioned mesh all use the
    /// whole mesh's, so that a point or a plane shared by two parts is the same f32
    /// bits in both, and a ray's decisions at a cut face agree on either side.
    pub fn new_at(
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
        origin: DVec3,
    ) -> Result<Self, MeshBuffersError> {
        if let Some(point) = field.iter().position(|v| !v.is_finite()) {
            return Err(MeshBuffersError::NonFiniteField {
                point,
                value: field[point].to_string(),
            });
        }
        if field.len() != mesh.points.len() {
            return Err(MeshBuffersError::FieldLength {
                values: field.len(),
                points: mesh.points.len(),
            });
        }
        // tet * 4 + face must fit a u32.
        if mesh.tets.len() > (u32::MAX / 4) as usize {
            return Err(MeshBuffersError::TooMany {
                what: "tets × 4 faces",
                count: mesh.tets.len() * 4,
            });
        }
        let points = mesh
            .points
            .iter()
            .zip(field)
            .map(|(p, &s)| {
                let local = *p - origin;
                [local.x as f32, local.y as f32, local.z as f32, s as f32]
            })
            .collect();
        let exterior_faces = topology
            .exterior_faces
            .iter()
            .map(ExteriorFaceGpu::of)
            .collect();
        Ok(Self {
            origin,
            points,
            scalars: field.iter().map(|&s| s as f32).collect(),
            tets: mesh.tets.clone(),
            neighbors: topology.neighbors.clone(),
            exterior_faces,
        })
    }

    /// Each array's name and size in bytes, in upload order.
    pub fn array_bytes(&self) -> [(&'static str, u64); 4] {
        fn bytes<T>(v: &[T]) -> u64 {
            std::mem::size_of_val(v) as u64
        }
        [
            ("points", bytes(&self.points)),
            ("tets", bytes(&self.tets)),
            ("neighbors", bytes(&self.neighbors)),
            ("exterior faces", bytes(&self.exterior_faces)),
        ]
    }

    /// Bytes of all arrays together.
    pub fn memory_bytes(&self) -> u64 {
        self.array_bytes().iter().map(|(_, b)| b).sum()
    }

    /// Refuses the first array that exceeds a binding or a buffer of `limits`.
    pub fn check_limits(&self, limits: &wgpu::Limits) -> Result<(), MeshBuffersError> {
        for (array, bytes) in self.array_bytes() {
            let checks = [
                (
                    limits.max_storage_buffer_binding_size,
                    "storage buffer binding (max_storage_buffer_binding_size)",
                ),
                (limits.max_buffer_size, "buffer (max_buffer_size)"),
            ];
            for (limit, limit_name) in checks {
                if bytes > limit {
                    return Err(MeshBuffersError::ArrayTooLarge {
                        array,
                        bytes,
                        limit,
                        limit_name,
                    });
                }
            }
        }
        Ok(())
    }
}

/// The mesh's storage buffers on one device (handles: a clone shares the buffers).
#[derive(Clone)]
pub struct GpuMesh {
    /// World position of the mesh-local zero.
    pub origin: DVec3,
    pub points: wgpu::Buffer,
    pub tets: wgpu::Buffer,
    pub neighbors: wgpu::Buffer,
    pub exterior_faces: wgpu::Buffer,
    pub point_count: u32,
    pub tet_count: u32,
    pub exterior_face_count: u32,
    memory_bytes: u64,
}

impl GpuMesh {
    /// Builds the arrays of `mesh` and uploads them (see [`GpuMesh::from_arrays`]).
    pub fn upload(
        ctx: &GpuContext,
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
    ) -> Result<Self, MeshBuffersError> {
        Self::from_arrays(ctx, &MeshArrays::new(mesh, topology, field)?)
    }

    /// Uploads `arrays` after checking each against the device's limits.
    pub fn from_arrays(ctx: &GpuContext, arrays: &MeshArrays) -> Result<Self, MeshBuffersError> {
        arrays.check_limits(&ctx.limits)?;
        let count = |what: &'static str, n: usize| {
            u32::try_from(n).map_err(|_| MeshBuffersError::TooMany { what, count: n })
        };
        let b = |label, bytes: &[u8]| ctx.storage_buffer(label, bytes);
        Ok(Self {
            origin: arrays.origin,
            points: b("points", bytemuck::cast_slice(&arrays.points)),
            tets: b("tets", bytemuck::cast_slice(&arrays.tets)),
            neighbors: b("neighbors", bytemuck::cast_slice(&arrays.neighbors)),
            exterior_faces: b(
                "exterior faces",
                bytemuck::cast_slice(&arrays.exterior_faces),
            ),
            point_count: count("points", arrays.points.len())?,
            tet_count: count("tets", arrays.tets.len())?,
            exterior_face_count: count("exterior faces", arrays.exterior_faces.len())?,
            memory_bytes: arrays.memory_bytes(),
        })
    }

    /// Bytes of the mesh's arrays on the device (empty arrays' 4-byte stand-ins aside).
    pub fn memory_bytes(&self) -> u64 {
        self.memory_bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::info::{GPU_BYTES_PER_EXTERIOR_FACE, GPU_BYTES_PER_POINT, GPU_BYTES_PER_TET};
    use crate::mesh::generate::{generate, GridParams, MeshKind};

    fn mesh_and_topology() -> (TetMesh, Topology) {
        let mut params = GridParams::new(MeshKind::Cavity, [3, 3, 3]);
        params.bounds = (
            DVec3::new(1000.0, 2000.0, 3000.0),
            DVec3::new(1001.0, 2002.0, 3003.0),
        );
        let mesh = generate(&params).expect("valid grid");
        let topology = Topology::build(&mesh);
        (mesh, topology)
    }

    fn arrays() -> MeshArrays {
        let (mesh, topology) = mesh_and_topology();
        let field = mesh.default_field().expect("a field").values.clone();
        MeshArrays::new(&mesh, &topology, &field).expect("fits")
    }

    #[test]
    fn memory_matches_the_info_estimate() {
        let a = arrays();
        let estimate = a.points.len() as u64 * GPU_BYTES_PER_POINT
            + a.tets.len() as u64 * GPU_BYTES_PER_TET
            + a.exterior_faces.len() as u64 * GPU_BYTES_PER_EXTERIOR_FACE;
        assert_eq!(a.memory_bytes(), estimate);
    }

    #[test]
    fn origin_is_the_box_centre_and_derived_face_planes_are_the_f64_planes() {
        let (mesh, topology) = mesh_and_topology();
        let a = MeshArrays::new(&mesh, &topology, &vec![0.0; mesh.points.len()]).unwrap();
        assert_eq!(a.origin, DVec3::new(1000.5, 2001.0, 3001.5));
        // Every face of every tet, in its outward order: the plane derived from the f32
        // local points (what the passes use) is topology's f64 plane, moved to the origin.
        for (t, tet) in a.tets.iter().enumerate() {
            for (face, local) in crate::topology::FACE_VERTICES.iter().enumerate() {
                let p = local.map(|k| crate::gpu::twin::v3(a.points[tet[k] as usize]));
                let ids = local.map(|k| tet[k]);
                let derived = crate::gpu::twin::entries::face_plane(ids, p);
                // The tet across the face gets the exact negation.
                let mut reversed = (ids, p);
                reversed.0.swap(0, 1);
                reversed.1.swap(0, 1);
                let back = crate::gpu::twin::entries::face_plane(reversed.0, reversed.1);
                assert_eq!(back, derived.map(|v| -v), "tet {t} face {face}");
                let exact = topology.planes[t][face];
                let offset = exact.offset - exact.normal.dot(a.origin);
                let want = [exact.normal.x, exact.normal.y, exact.normal.z, offset];
                for k in 0..4 {
                    let err = (derived[k] as f64 - want[k]).abs();
                    assert!(err < 1e-5, "tet {t} face {face} component {k}: {err}");
                }
            }
        }
    }

    #[test]
    fn oversized_arrays_are_refused_with_their_size() {
        let a = arrays();
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: 1000,
            ..wgpu::Limits::default()
        };
        let err = a.check_limits(&limits).unwrap_err();
        let MeshBuffersError::ArrayTooLarge {
            array,
            bytes,
            limit,
            ..
        } = &err
        else {
            panic!("{err}")
        };
        assert_eq!((*array, *limit), ("points", 1000));
        assert_eq!(*bytes, a.points.len() as u64 * 16);
        assert!(err.to_string().contains("max_storage_buffer_binding_size"));
    }

    #[test]
    fn a_non_finite_field_is_refused() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [2, 2, 2])).expect("grid");
        let topology = Topology::build(&mesh);
        let mut field = mesh.default_field().expect("a field").values.clone();
        field[5] = f64::NAN;
        let err = MeshArrays::new(&mesh, &topology, &field).expect_err("NaN");
        assert_eq!(
            err,
            MeshBuffersError::NonFiniteField {
                point: 5,
                value: "NaN".into()
            }
        );
    }
}
