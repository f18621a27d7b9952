//! The stress sweep (`tetcast::stress::sweep`, scripts/stress_sweep.sh) at a few sizes:
//! its f64 boundary chords against the reference renderer, every check passing on the
//! views and sizes that found the last two faults (an axis view at 65² whose pixel got
//! 1,119 candidates, over the sort's limit, and a chord double-counted on an edge), and
//! `tetcast stress --sweep` from the command line.

mod support;

use tetcast::reference::Scene;
use tetcast::stress::sweep::{boundary_crossings, sweep_views, Sweep, SweepSettings};
use tetcast::stress::{build_mesh, MeshSpec};
use tetcast::topology::Topology;
use tetcast::transfer::TransferFunction;

use support::context;

#[test]
fn boundary_chords_equal_the_references_on_every_pixel_of_every_view() {
    let mesh = build_mesh(&MeshSpec::Shipped("forebody.vtu")).expect("forebody");
    let topology = Topology::build(&mesh);
    let field = mesh.default_field().expect("a field").values.clone();
    let tau = 0.2;
    let tf = TransferFunction {
        color: vec![(-1e30, [1.0; 3]), (1e30, [1.0; 3])],
        tau: vec![(-1e30, tau), (1e30, tau)],
    };
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    let n = 64;
    for view in sweep_views() {
        let exact = boundary_crossings(&mesh, &topology, &view.camera, n, n);
        let rays = view.camera.rays(n, n);
        let mut covered = 0;
        for j in 0..n {
            for i in 0..n {
                let c = exact[(j * n + i) as usize];
                let alpha = scene.trace(&rays.ray(i, j), None).alpha;
                let l = -(-alpha).ln_1p() / tau;
                assert!(
                    (l - c.chord).abs() <= 1e-9 * l.max(1.0),
                    "{} pixel ({i}, {j}): reference chord {l}, boundary sum {} ({} entries, \
                     {} exits, near an edge: {})",
                    view.name,
                    c.chord,
                    c.entries,
                    c.exits,
                    c.near_edge
                );
                // Away from edges, what comes in goes out.
                if !c.near_edge {
                    assert_eq!(c.entries, c.exits, "{} pixel ({i}, {j})", view.name);
                }
                covered += usize::from(l > 0.0);
            }
        }
        assert!(
            covered > (n * n / 4) as usize,
            "{}: {covered} pixels",
            view.name
        );
    }
}

#[test]
fn the_reported_and_the_minus_x_views_pass_at_64_to_66() {
    let settings = SweepSettings {
        sizes: (64, 66),
        march_every: 1,
        ..SweepSettings::default()
    };
    let mut sweep = Sweep::new(context(), settings).expect("sweep set-up");
    for view in sweep_views()
        .iter()
        .filter(|v| ["fb-x", "fb-nx"].contains(&v.name))
    {
        for n in 64..=66 {
            let o = sweep.run(view, n).expect("both checks run");
            println!("{}", o.row());
            assert!(o.passed(), "{} at {n}²: {o:?}", view.name);
            assert!(o.sign_entries > 1000, "{o:?}");
            // The signs filter leaves few candidates the march rejects (it was 22 % on
            // the reported view before it; a pixel of fb-nx at 65² had 1,119).
            assert!(
                o.gpu_candidates >= o.sign_entries
                    && (o.gpu_candidates as f64) < 1.05 * o.sign_entries as f64,
                "{o:?}"
            );
            let over = o.chord_over_bound.expect("marched");
            assert!(over > 0.0 && over < 1.0, "{o:?}");
        }
    }
}

#[test]
fn stress_sweep_runs_from_the_command_line_and_names_unknown_views() {
    let run = support::tetcast;
    // 64 and the last size march; 65 checks the entries only.
    let (ok, stdout, stderr) = run(&["stress", "--sweep", "fb-y", "--sizes", "64..66"]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(stdout.contains("3 sizes swept (2 marched"), "{stdout}");
    assert_eq!(stdout.matches(" pass\n").count(), 3, "{stdout}");
    let (ok, _, stderr) = run(&["stress", "--sweep", "fb-w", "--sizes", "64"]);
    assert!(!ok);
    assert!(
        stderr.contains("no view \"fb-w\"") && stderr.contains("fb-nx"),
        "{stderr}"
    );
    let (ok, _, stderr) = run(&["stress", "--sweep", "all", "--sizes", "90..80"]);
    assert!(!ok);
    assert!(stderr.contains("larger than the last"), "{stderr}");
}
