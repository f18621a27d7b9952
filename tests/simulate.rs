//! The simulation past this machine (src/simulate, `tetcast bench scale`) on lavapipe:
//! the counters a partition's parts get from one whole-mesh trace are the GPU's own,
//! part by part and band by band, on a view from outside and with the eye inside; and
//! the bench's own validation (simulated against measured imbalance, in one process
//! and under mpirun) holds on a small scene.

mod support;

use tetcast::gpu::partitioned::PartitionedRenderer;
use tetcast::gpu::renderer::GpuRenderOptions;
use tetcast::gpu::twin::Integrator;
use tetcast::partition::{partition, Partitioner};
use tetcast::simulate::trace::TraceScene;
use tetcast::simulate::work::PartWork;

use support::{context, forebody_eye_inside, load_shared};

const OFF: GpuRenderOptions = GpuRenderOptions {
    integrator: Integrator::Exact,
    termination: 1.0,
};

#[test]
fn a_whole_mesh_trace_gives_every_parts_gpu_counters() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let parts = 6;
    let p = partition(&s.mesh, &s.topology, parts, Partitioner::Metis, None).expect("partition");
    let mut renderer =
        PartitionedRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf, &p)
            .expect("partitioned renderer");
    let scene = TraceScene::new(&s.mesh, &s.topology, &s.field, &s.tf, true);
    let (width, height) = (64, 48);
    for (view, camera) in [
        ("demo", s.camera.clone()),
        ("eye inside", forebody_eye_inside()),
    ] {
        let (_, stats) = renderer
            .render(&camera, width, height, &OFF)
            .expect("frame");
        let trace = scene.trace(&camera, width, height);
        let work = PartWork::of(&trace, &p.part_of, parts);
        let mut total = 0;
        for (k, gpu) in stats.parts.iter().enumerate() {
            assert_eq!(work.part_steps(k), gpu.tet_steps, "{view} part {k}: steps");
            assert_eq!(
                work.band_steps(k),
                gpu.band_steps,
                "{view} part {k}: band steps"
            );
            let starts: u64 = work.row_starts(k).iter().map(|&v| v as u64).sum();
            assert_eq!(starts, gpu.starts, "{view} part {k}: starts");
            total += gpu.tet_steps;
        }
        assert!(total > 1000, "{view}: only {total} steps");
        assert_eq!(
            trace.steps(),
            total,
            "{view}: the trace's steps are the parts' sum"
        );
        println!("{view}: {total} steps in {parts} parts, every counter equal");
    }
}
