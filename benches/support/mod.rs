//! What the render benchmarks share: the demo meshes of `data/` with their cameras and
//! transfer functions.

use std::path::Path;
use tetcast::camera::Camera;
use tetcast::mesh::{load_mesh, TetMesh};
use tetcast::transfer::{load_transfer_function, TfContext, TransferFunction};

/// One demo scene: mesh, its default field, camera and transfer function.
pub struct DemoScene {
    pub name: &'static str,
    pub mesh: TetMesh,
    pub field: Vec<f64>,
    pub camera: Camera,
    pub tf: TransferFunction,
}

/// The cube and the forebody, each with its own camera and transfer function.
pub fn demo_scenes() -> Vec<DemoScene> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    [
        ("cube", "cube.vtu", "cam_cube.json", "tf_cube.json"),
        ("forebody", "forebody.vtu", "cam_fb.json", "tf_fb.json"),
    ]
    .into_iter()
    .map(|(name, mesh_file, camera_file, tf_file)| {
        let mesh = load_mesh(&data.join(mesh_file)).expect("demo mesh loads");
        let field = mesh.default_field().expect("a field");
        let (camera, _) = Camera::from_json_file(data.join(camera_file)).expect("camera");
        let ctx = TfContext {
            field_range: mesh.field_range(field),
            range: None,
            unit_distance: 1.0,
        };
        let tf = load_transfer_function(&data.join(tf_file), &ctx)
            .expect("transfer function")
            .tf;
        DemoScene {
            name,
            field: field.values.clone(),
            mesh,
            camera,
            tf,
        }
    })
    .collect()
}
