//! The paper's algorithm across MPI ranks (Ma 1996, §3–4), one part per rank: rank 0
//! reads, partitions and scatters the parts ([`scatter_parts`]); each rank builds its
//! part's topology and uploads it (view-independent), ray-casts its part into segments
//! (src/gpu/renderer.rs `render_segments`), and sends each segment to the rank that owns
//! its pixel ([`exchange_segments`], src/composite/ownership.rs); each owner sorts and
//! composites its pixels (src/composite), and rank 0 gathers the image
//! ([`gather_image`]).
//!
//! Waiting is by non-blocking calls, tested and yielded between tests: on a machine with
//! fewer cores than ranks (CI runs 4 ranks on 2 cores), a rank spinning in a blocking
//! collective would take the core a rank still casting needs.

use crate::composite::ownership::Ownership;
use crate::composite::{composite_sorted, count_pixels, sort_segments};
use crate::film::Image;
use crate::gpu::renderer::{PartGlobals, RaySegment};
use crate::gpu::twin::entries::EyeStart;
use crate::mesh::{Field, FieldKind, FieldSource, TetMesh};
use crate::partition::subdomain::Subdomain;
use glam::DVec3;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::time::Instant;

/// One rank's part: its tets and points (coordinates exact), the rendered field on its
/// points, and what all parts share.
pub struct LocalPart {
    pub part: u32,
    pub mesh: TetMesh,
    pub field: Vec<f64>,
    pub globals: PartGlobals,
    /// Bytes this rank received in the scatter (rank 0: bytes it sent).
    pub scatter_bytes: u64,
}

/// Waits for a request by testing it and yielding the core between tests.
fn wait_yielding<'a, D, S: mpi::request::Scope<'a>>(mut request: mpi::request::Request<'a, D, S>) {
    loop {
        match request.test() {
            Ok(_) => return,
            Err(r) => {
                request = r;
                std::thread::yield_now();
            }
        }
    }
}

/// The parts (sub-mesh and the rendered field on its points), one per rank in rank
/// order, and what they share: what the root scatters.
pub type RootParts = (Vec<(Subdomain, Vec<f64>)>, PartGlobals);

/// Rank `root` holds `parts` (one per rank, in rank order) and the globals; every rank
/// gets its own part. The field name is the rendered field's.
pub fn scatter_parts(
    world: &SimpleCommunicator,
    root: i32,
    parts: Option<RootParts>,
    field_name: &str,
) -> LocalPart {
    let rank = world.rank();
    let root_process = world.process_at_rank(root);
    let mut header = [0.0f64; 6];
    if let Some((_, g)) = &parts {
        header = [
            g.origin.x,
            g.origin.y,
            g.origin.z,
            g.base_dt as f64,
            g.step_cap as f64,
            g.radius,
        ];
    }
    root_process.broadcast_into(&mut header[..]);
    let globals = PartGlobals {
        origin: DVec3::new(header[0], header[1], header[2]),
        base_dt: header[3] as f32,
        step_cap: header[4] as u32,
        radius: header[5],
    };
    let build = |coords: Vec<f64>, tets: Vec<u32>, field: Vec<f64>| -> TetMesh {
        let field = Field {
            name: field_name.to_string(),
            values: field,
            source: FieldSource::Point,
            kind: FieldKind::Scalar,
            array: field_name.to_string(),
        };
        super::mesh_from_flat(&coords, &tets, vec![field])
    };
    if rank == root {
        let (parts, _) = parts.expect("the root holds the parts");
        let mut own = None;
        let mut sent = 0u64;
        for (r, (sub, field)) in parts.into_iter().enumerate() {
            let coords: Vec<f64> = sub.mesh.points.iter().flat_map(|p| p.to_array()).collect();
            let tets: Vec<u32> = sub.mesh.tets.iter().flatten().copied().collect();
            if r as i32 == root {
                own = Some((coords, tets, field));
                continue;
            }
            let to = world.process_at_rank(r as i32);
            to.send(&coords[..]);
            to.send(&tets[..]);
            to.send(&field[..]);
            sent += (coords.len() * 8 + tets.len() * 4 + field.len() * 8) as u64;
        }
        let (coords, tets, field) = own.expect("a part for the root");
        let mesh = build(coords, tets, field.clone());
        LocalPart {
            part: root as u32,
            mesh,
            field,
            globals,
            scatter_bytes: sent,
        }
    } else {
        let (coords, _) = root_process.receive_vec::<f64>();
        let (tets, _) = root_process.receive_vec::<u32>();
        let (field, _) = root_process.receive_vec::<f64>();
        let bytes = (coords.len() * 8 + tets.len() * 4 + field.len() * 8) as u64;
        LocalPart {
            part: rank as u32,
            mesh: build(coords, tets, field.clone()),
            field,
            globals,
            scatter_bytes: bytes,
        }
    }
}

/// The tet centre nearest `point` over every rank's part (`mesh`: this rank's): where a
/// `--frames` zoom ends ([`crate::camera::sequence::inside_near`] of the whole mesh; ties
/// to the lower rank). Collective.
pub fn inside_near_all(world: &SimpleCommunicator, mesh: &TetMesh, point: DVec3) -> DVec3 {
    let mine = if mesh.tets.is_empty() {
        [f64::INFINITY, point.x, point.y, point.z]
    } else {
        let c = crate::camera::sequence::inside_near(mesh, point);
        [c.distance_squared(point), c.x, c.y, c.z]
    };
    let mut all = vec![0.0f64; 4 * world.size() as usize];
    world.all_gather_into(&mine[..], &mut all[..]);
    all.chunks_exact(4)
        .min_by(|a, b| a[0].total_cmp(&b[0]))
        .map_or(point, |c| DVec3::new(c[1], c[2], c[3]))
}

/// The eye start found by `root` (as `(part, start in that part)`), given to every rank.
pub fn broadcast_eye(
    world: &SimpleCommunicator,
    root: i32,
    eye: Option<(u32, EyeStart)>,
) -> Option<(u32, EyeStart)> {
    let mut words = match eye {
        Some((part, e)) => [part, e.tet, e.s.to_bits()],
        None => [u32::MAX; 3],
    };
    world.process_at_rank(root).broadcast_into(&mut words[..]);
    (words[0] != u32::MAX).then(|| {
        (
            words[0],
            EyeStart {
                tet: words[1],
                s: f32::from_bits(words[2]),
            },
        )
    })
}

/// Words of one segment on the wire.
pub(super) const SEGMENT_WORDS: usize = 8;

pub(super) fn encode(s: &RaySegment) -> [u32; SEGMENT_WORDS] {
    [
        s.pixel,
        s.part,
        s.t_in.to_bits(),
        s.t_out.to_bits(),
        s.rgba[0].to_bits(),
        s.rgba[1].to_bits(),
        s.rgba[2].to_bits(),
        s.rgba[3].to_bits(),
    ]
}

pub(super) fn decode(w: &[u32]) -> RaySegment {
    RaySegment {
        pixel: w[0],
        part: w[1],
        t_in: f32::from_bits(w[2]),
        t_out: f32::from_bits(w[3]),
        rgba: [4, 5, 6, 7].map(|k| f32::from_bits(w[k])),
    }
}

/// What one rank's delivery moved.
#[derive(Debug, Clone, Copy, Default)]
pub struct Delivery {
    pub segments_sent: u64,
    pub segments_received: u64,
    pub bytes_sent: u64,
}

/// Sends every segment to the owner of its pixel and returns the segments this rank
/// owns (its own included), from all ranks.
pub fn exchange_segments(
    world: &SimpleCommunicator,
    segments: &[RaySegment],
    ownership: Ownership,
    (width, height): (u32, u32),
) -> (Vec<RaySegment>, Delivery) {
    let ranks = world.size() as usize;
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); ranks];
    for s in segments {
        buckets[ownership.owner(s.pixel, width, height, ranks)].extend(encode(s));
    }
    let send_counts: Vec<i32> = buckets.iter().map(|b| b.len() as i32).collect();
    let mut recv_counts = vec![0i32; ranks];
    world.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
    let displs = |counts: &[i32]| -> Vec<i32> {
        counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect()
    };
    let send: Vec<u32> = buckets.concat();
    let send_displs = displs(&send_counts);
    let recv_displs = displs(&recv_counts);
    let total: i32 = recv_counts.iter().sum();
    let mut recv = vec![0u32; total as usize];
    {
        let send_part = Partition::new(&send[..], &send_counts[..], &send_displs[..]);
        let mut recv_part = PartitionMut::new(&mut recv[..], &recv_counts[..], &recv_displs[..]);
        mpi::request::scope(|scope| {
            let request =
                world.immediate_all_to_all_varcount_into(scope, &send_part, &mut recv_part);
            wait_yielding(request);
        });
    }
    let me = world.rank() as usize;
    let words = SEGMENT_WORDS as i32;
    let delivery = Delivery {
        segments_sent: ((send.len() as i32 - send_counts[me]) / words) as u64,
        segments_received: ((total - recv_counts[me]) / words) as u64,
        bytes_sent: ((send.len() as i32 - send_counts[me]) as u64) * 4,
    };
    let received = recv.chunks_exact(SEGMENT_WORDS).map(decode).collect();
    (received, delivery)
}

/// What one owner composited: per pixel `(pixel, rgba, depth)`, the sort's and the
/// merge's seconds, and its pixels with interleaved segments of 3 or more parts.
pub struct Owned {
    pub pixels: Vec<[u32; 6]>,
    pub sort_seconds: f64,
    pub merge_seconds: f64,
    pub interleaved_pixels: u64,
}

/// Sorts and composites the segments this rank owns.
pub fn composite_owned(mut segments: Vec<RaySegment>) -> Owned {
    let start = Instant::now();
    sort_segments(&mut segments);
    let sort = start.elapsed().as_secs_f64();
    let (_, interleaved_pixels) = count_pixels(&segments);
    let start = Instant::now();
    let out = segments
        .chunk_by(|a, b| a.pixel == b.pixel)
        .map(|run| {
            let c = composite_sorted(run);
            [
                run[0].pixel,
                c.rgba[0].to_bits(),
                c.rgba[1].to_bits(),
                c.rgba[2].to_bits(),
                c.rgba[3].to_bits(),
                c.depth.to_bits(),
            ]
        })
        .collect();
    Owned {
        pixels: out,
        sort_seconds: sort,
        merge_seconds: start.elapsed().as_secs_f64(),
        interleaved_pixels,
    }
}

/// Gathers every rank's composited pixels on `root` into the image (others: `None`).
pub fn gather_image(
    world: &SimpleCommunicator,
    root: i32,
    pixels: &[[u32; 6]],
    (width, height): (u32, u32),
) -> Option<Image> {
    let flat: Vec<u32> = pixels.iter().flatten().copied().collect();
    let root_process = world.process_at_rank(root);
    let count = flat.len() as i32;
    if world.rank() != root {
        root_process.gather_into(&count);
        root_process.gather_varcount_into(&flat[..]);
        return None;
    }
    let mut counts = vec![0i32; world.size() as usize];
    root_process.gather_into_root(&count, &mut counts[..]);
    let displs: Vec<i32> = counts
        .iter()
        .scan(0, |acc, &c| {
            let d = *acc;
            *acc += c;
            Some(d)
        })
        .collect();
    let mut all = vec![0u32; counts.iter().sum::<i32>() as usize];
    {
        let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
        root_process.gather_varcount_into_root(&flat[..], &mut part);
    }
    let mut image = Image::new(width, height);
    for w in all.chunks_exact(6) {
        let p = w[0] as usize;
        image.rgba[p] = [1, 2, 3, 4].map(|k| f32::from_bits(w[k]));
        image.depth[p] = f32::from_bits(w[5]);
    }
    Some(image)
}

/// Gathers one fixed-size report per rank on `root` (rank order).
pub fn gather_reports<const N: usize>(
    world: &SimpleCommunicator,
    root: i32,
    report: [f64; N],
) -> Option<Vec<[f64; N]>> {
    let root_process = world.process_at_rank(root);
    if world.rank() != root {
        root_process.gather_into(&report[..]);
        return None;
    }
    let mut all = vec![0.0f64; N * world.size() as usize];
    root_process.gather_into_root(&report[..], &mut all[..]);
    Some(
        all.chunks_exact(N)
            .map(|c| c.try_into().expect("N values"))
            .collect(),
    )
}
