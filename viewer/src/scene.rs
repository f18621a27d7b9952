//! The open mesh: loaded through the library's readers, its topology, the field shown and
//! what the panels say about it; errors carry the file's name for the UI.

use glam::DVec3;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tetcast::mesh::{Field, TetMesh};
use tetcast::topology::Topology;
use tetcast::transfer::{
    default_unit_distance, preset, TfContext, TransferFunction, DEFAULT_PRESET,
};

/// A problem with a file the user gave, said in one line that starts with its name.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub message: String,
}

impl SceneError {
    /// `problem` about `path`; the library's errors that already start with the file's
    /// name keep it once.
    pub fn new(path: &Path, problem: impl std::fmt::Display) -> Self {
        let (name, problem) = (path.display().to_string(), problem.to_string());
        let message = if problem.starts_with(&name) {
            problem
        } else {
            format!("{name}: {problem}")
        };
        Self { message }
    }
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// A loaded mesh and the field being rendered.
#[derive(Clone)]
pub struct Scene {
    pub path: PathBuf,
    pub mesh: Arc<TetMesh>,
    pub topology: Arc<Topology>,
    field: usize,
    pub field_range: (f64, f64),
    /// The mesh's bounding box, kept: the panels ask for it every UI frame.
    bounds: (DVec3, DVec3),
    /// d0 as `tetcast render` picks it by default (ParaView's unit distance).
    pub unit_distance: f64,
    /// The CLI's default TF for this field (the cool-warm preset on its range).
    pub default_tf: TransferFunction,
    pub load_seconds: f64,
    /// The fewest parts it renders in on this device: 1 when it fits one storage
    /// binding, else what `tetcast render` would split it into (set by the worker).
    pub parts_needed: usize,
}

impl Scene {
    /// Reads `path` (any format `tetcast` reads) and selects `field` (else the default).
    pub fn open(path: &Path, field: Option<&str>) -> Result<Self, SceneError> {
        let start = std::time::Instant::now();
        let mesh = tetcast::mesh::load_mesh(path).map_err(|e| SceneError::new(path, e))?;
        let topology = Topology::build(&mesh);
        let bounds = mesh.bounds();
        let scene = Self {
            path: path.to_path_buf(),
            mesh: Arc::new(mesh),
            topology: Arc::new(topology),
            field: 0,
            field_range: (0.0, 1.0),
            bounds,
            unit_distance: 1.0,
            default_tf: TransferFunction {
                color: vec![(0.0, [1.0; 3])],
                tau: vec![(0.0, 0.0)],
            },
            load_seconds: start.elapsed().as_secs_f64(),
            parts_needed: 1,
        };
        let name = match field {
            Some(name) => name.to_string(),
            None => match scene.mesh.default_field() {
                Some(f) => f.name.clone(),
                None => return Err(SceneError::new(path, "the mesh has no fields to render")),
            },
        };
        scene.with_field(&name)
    }

    /// This mesh with field `name` rendered (refused if absent or not finite).
    pub fn with_field(mut self, name: &str) -> Result<Self, SceneError> {
        let Some(index) = self.mesh.fields.iter().position(|f| f.name == name) else {
            let names: Vec<&str> = self.field_names().collect();
            return Err(SceneError::new(
                &self.path,
                format!("no field \"{name}\" (fields: {})", names.join(", ")),
            ));
        };
        let field = &self.mesh.fields[index];
        if let Some(point) = field.values.iter().position(|v| !v.is_finite()) {
            return Err(SceneError::new(
                &self.path,
                format!(
                    "field \"{name}\" is not finite (point {point} holds {}); pick another field",
                    field.values[point]
                ),
            ));
        }
        self.field = index;
        self.field_range = self.mesh.field_range(field);
        let (lo, hi) = self.bounds;
        self.unit_distance = default_unit_distance((hi - lo).length(), self.mesh.tets.len());
        self.default_tf = preset(DEFAULT_PRESET, &self.tf_context(None))
            .map_err(|e| SceneError::new(&self.path, e))?
            .tf;
        Ok(self)
    }

    pub fn field(&self) -> &Field {
        &self.mesh.fields[self.field]
    }

    pub fn field_names(&self) -> impl Iterator<Item = &str> {
        self.mesh.fields.iter().map(|f| f.name.as_str())
    }

    /// What the library's TF loaders need: this field's range, `range`, and d0.
    pub fn tf_context(&self, range: Option<(f64, f64)>) -> TfContext {
        TfContext {
            field_range: self.field_range,
            range,
            unit_distance: self.unit_distance,
        }
    }

    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.bounds
    }

    pub fn file_name(&self) -> String {
        self.path.file_name().map_or_else(
            || self.path.display().to_string(),
            |n| n.to_string_lossy().into(),
        )
    }
}

/// The demo the CLI's scripts/demo.sh renders first: the forebody in `data/`, with its
/// camera and TF. Looked for beside the working folder, then from the executable
/// (`target/<profile>/tetcast-viewer`), then where this crate was built.
pub struct Demo {
    pub mesh: PathBuf,
    pub camera: PathBuf,
    pub tf: PathBuf,
}

pub fn find_demo() -> Option<Demo> {
    let exe_root = std::env::current_exe()
        .ok()
        .and_then(|exe| Some(exe.parent()?.parent()?.parent()?.to_path_buf()));
    let candidates = [
        Some(PathBuf::from(".")),
        exe_root,
        Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("..")),
    ];
    candidates.into_iter().flatten().find_map(|root| {
        let data = root.join("data");
        let demo = Demo {
            mesh: data.join("forebody.vtu"),
            camera: data.join("cam_fb.json"),
            tf: data.join("tf_fb.json"),
        };
        (demo.mesh.is_file() && demo.camera.is_file() && demo.tf.is_file()).then_some(demo)
    })
}
