use tetcast::gpu::device::GpuContext;
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer, PartGlobals};
use tetcast::gpu::twin::march::line_enters_face;
use tetcast::gpu::twin::{pixel_ray, TwinOptions, TwinScene};
use tetcast::partition::{partition, subdomain::split, Partitioner};
use tetcast::stress::{build_mesh, find_case};
use tetcast::topology::Topology;
use tetcast::transfer::TransferFunction;
fn main() {
    let case = find_case("kuhn8-grazing-faces").unwrap();
    let mesh = build_mesh(&case.mesh).unwrap();
    let topo = Topology::build(&mesh);
    let field = mesh.default_field().unwrap().values.clone();
    let tau = 1.5;
    let tf = TransferFunction {
        color: vec![(-1e30, [1.0; 3]), (1e30, [1.0; 3])],
        tau: vec![(-1e30, tau), (1e30, tau)],
    };
    let (w, h) = (case.width, case.height);
    let (pi, pj) = (40u32, 32u32);
    let pix = pj * w + pi;
    let part = partition(&mesh, &topo, 2, Partitioner::Metis, None).unwrap();
    let subs = split(&mesh, &topo, &part);
    tetcast::gpu::device::ensure_runtime_dir();
    let ctx = GpuContext::new(None).unwrap();
    let globals = PartGlobals::of(&mesh);
    let whole = TwinScene::new(&mesh, &topo, &field, &tf);
    let fr = whole.prepare(&case.camera, w, h);
    let (img, _) = whole.march(
        &fr,
        &TwinOptions {
            termination: 1.0,
            ..Default::default()
        },
    );
    println!(
        "whole twin alpha {} L {}",
        img.rgba[pix as usize][3],
        -(-(img.rgba[pix as usize][3] as f64)).ln_1p() / tau
    );
    for (k, sub) in subs.iter().enumerate() {
        let pf: Vec<f64> = sub
            .global_point
            .iter()
            .map(|&g| field[g as usize])
            .collect();
        let mut r = GpuRenderer::new_part(ctx.clone(), &sub.mesh, &sub.topology, &pf, &tf, globals)
            .unwrap();
        let (segs, _) = r
            .render_segments(
                &case.camera,
                w,
                h,
                &GpuRenderOptions {
                    termination: 1.0,
                    ..Default::default()
                },
                None,
                k as u32,
            )
            .unwrap();
        for s in segs.iter().filter(|s| s.pixel == pix) {
            println!(
                "part {k} GPU segment t {}..{} alpha {} L {}",
                s.t_in,
                s.t_out,
                s.rgba[3],
                -(-(s.rgba[3] as f64)).ln_1p() / tau
            );
        }
        let mut ts = TwinScene::new(&sub.mesh, &sub.topology, &pf, &tf);
        ts.arrays = tetcast::gpu::MeshArrays::new_at(&sub.mesh, &sub.topology, &pf, globals.origin)
            .unwrap();
        ts.radius = globals.radius;
        ts.base_dt = globals.base_dt;
        ts.step_cap = globals.step_cap;
        let fr2 = ts.prepare(&case.camera, w, h);
        let (im2, _) = ts.march(
            &fr2,
            &TwinOptions {
                termination: 1.0,
                ..Default::default()
            },
        );
        println!(
            "part {k} twin alpha {} L {}",
            im2.rgba[pix as usize][3],
            -(-(im2.rgba[pix as usize][3] as f64)).ln_1p() / tau
        );
        let f = fr2;
        let inputs = tetcast::gpu::twin::march::MarchInputs {
            mesh: &ts.arrays,
            tf: &ts.tf,
            lut: &ts.lut,
            integrator: tetcast::gpu::twin::Integrator::Exact,
            dt: 0.0,
            termination: 1.0,
            step_cap: ts.step_cap,
        };
        let ray = pixel_ray(&f.camera, pi, pj);
        let pr =
            tetcast::gpu::twin::march::march_pixel(&inputs, &ray, f.entries.pixel(pi, pj), None);
        println!("part {k} twin pixel {:?}", pr);
        let line = ray.decision_line();
        let arrays = &ts.arrays;
        for e in f.entries.pixel(pi, pj) {
            let face = arrays.exterior_faces[e.face as usize];
            let vs: Vec<_> = [face.v0, face.v1, face.v2]
                .iter()
                .map(|&v| arrays.points[v as usize])
                .collect();
            println!(
                "  part {k} cand face {} t {} enters {} kind {:?} verts {:?}",
                e.face,
                e.t,
                line_enters_face(arrays, &line, face.tet(), face.local_face() as usize),
                sub.face_kind[e.face as usize],
                vs
            );
        }
    }
}
