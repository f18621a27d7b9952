//! Open and save dialogs for the panel's path fields. They are egui_file's, drawn in
//! egui itself: rfd's native dialogs would need GTK or libwayland-dev headers to build.
//! A file chosen in one goes where typing its path and pressing the field's button
//! would ([`choose`]), so the two ways cannot drift apart.

use crate::app::ViewerApp;
use egui_file::{FileDialog, State};
use std::path::{Path, PathBuf};

/// The mesh formats tetcast reads (`tetcast::mesh::readers::SUPPORTED`), by extension.
pub const MESH_EXTENSIONS: [&str; 5] = ["vtk", "vtu", "pvtu", "msh", "off"];

/// What a dialog's file is for: which field it fills and which button it presses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    Mesh,
    LoadCamera,
    SaveCamera,
    LoadTf,
    SaveTf,
    ColourMaps,
    SaveImage,
}

impl Purpose {
    /// The extensions its files may have (lower case).
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            Purpose::Mesh => &MESH_EXTENSIONS,
            Purpose::SaveImage => &["png", "exr"],
            _ => &["json"],
        }
    }

    /// A save dialog (a new file name may be typed) rather than an open one.
    pub fn saves(self) -> bool {
        matches!(
            self,
            Purpose::SaveCamera | Purpose::SaveTf | Purpose::SaveImage
        )
    }

    fn title(self) -> &'static str {
        match self {
            Purpose::Mesh => "Open a mesh",
            Purpose::LoadCamera => "Load a camera",
            Purpose::SaveCamera => "Save the camera",
            Purpose::LoadTf => "Load a transfer function",
            Purpose::SaveTf => "Save the transfer function",
            Purpose::ColourMaps => "Add ParaView colour-map presets",
            Purpose::SaveImage => "Save the image",
        }
    }

    /// The path in its field now.
    fn field(self, app: &ViewerApp) -> &str {
        match self {
            Purpose::Mesh => &app.path_text,
            Purpose::LoadCamera | Purpose::SaveCamera => &app.camera_text,
            Purpose::LoadTf | Purpose::SaveTf => &app.tf_text,
            Purpose::ColourMaps => &app.maps_text,
            Purpose::SaveImage => &app.image_text,
        }
    }

    /// Whether `path` has one of its extensions.
    pub fn accepts(self, path: &Path) -> bool {
        path.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| self.extensions().iter().any(|x| x.eq_ignore_ascii_case(e)))
    }
}

/// A dialog on screen and what its file is for.
pub struct Dialog {
    purpose: Purpose,
    dialog: FileDialog,
}

/// The dialog's purpose, when one is on screen.
pub fn shown(app: &ViewerApp) -> Option<Purpose> {
    app.file_dialog.as_ref().map(|d| d.purpose)
}

/// A button that opens the dialog for `purpose`.
pub fn button(app: &mut ViewerApp, ui: &mut egui::Ui, label: &str, purpose: Purpose) {
    let hover = format!(
        "{} (.{})",
        purpose.title(),
        purpose.extensions().join(", .")
    );
    if ui.button(label).on_hover_text(hover).clicked() {
        open(app, purpose);
    }
}

/// Opens the dialog for `purpose` (replacing one on screen), in the folder of the file
/// in its field, else of the open mesh, else the working directory.
pub fn open(app: &mut ViewerApp, purpose: Purpose) {
    let field = PathBuf::from(purpose.field(app).trim());
    let mesh = app.scene.as_ref().map(|s| s.path.clone());
    let start = folder_of(&field).or_else(|| mesh.as_deref().and_then(folder_of));
    let mut dialog = if purpose.saves() {
        let name = field.file_name().map(|n| n.to_string_lossy().into_owned());
        FileDialog::save_file().default_filename(name.unwrap_or_default())
    } else {
        FileDialog::open_file()
    };
    if let Some(dir) = start {
        dialog = dialog.initial_path(dir);
    }
    let mut dialog = dialog
        .title(purpose.title())
        // Fits a small window (egui_file's own default is 512 × 512).
        .default_size([480.0, 360.0])
        .show_rename(false)
        .show_new_folder(purpose.saves())
        // Folders are always listed; files only of the formats this field takes.
        .show_files_filter(Box::new(move |p: &Path| purpose.accepts(p)))
        .filename_filter(Box::new(move |name: &str| purpose.accepts(Path::new(name))));
    dialog.open();
    app.file_dialog = Some(Dialog { purpose, dialog });
}

/// The folder `path` is in (or `path`, a folder), when it exists; canonical, so that
/// the dialog's path line says plainly where it is.
fn folder_of(path: &Path) -> Option<PathBuf> {
    let dir = if path.is_dir() { path } else { path.parent()? };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    dir.canonicalize().ok().filter(|d| d.is_dir())
}

/// Draws the dialog on screen, if any; a file chosen goes to [`choose`].
pub fn show(app: &mut ViewerApp, ctx: &egui::Context) {
    let Some(Dialog { purpose, dialog }) = app.file_dialog.as_mut() else {
        return;
    };
    let purpose = *purpose;
    match dialog.show(ctx).state() {
        State::Open => {}
        State::Selected => {
            let path = dialog.path().map(Path::to_path_buf);
            app.file_dialog = None;
            if let Some(path) = path {
                choose(app, purpose, &path);
            }
        }
        State::Closed | State::Cancelled => app.file_dialog = None,
    }
}

/// Uses `path` for `purpose` as if typed into its field and its button pressed.
pub fn choose(app: &mut ViewerApp, purpose: Purpose, path: &Path) {
    match purpose {
        Purpose::Mesh => app.open_mesh(path, None),
        Purpose::LoadCamera => app.load_camera(path),
        Purpose::SaveCamera => app.save_camera(path),
        Purpose::LoadTf => app.load_tf(path),
        Purpose::SaveTf => app.save_tf(path),
        Purpose::ColourMaps => app.add_colour_map_file(path),
        Purpose::SaveImage => match app.save_size_now() {
            Some((w, h)) => app.save_image(path, w, h),
            None => app.image_text = path.display().to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mesh_filter_is_the_library_s_formats() {
        let supported = tetcast::mesh::readers::SUPPORTED;
        for ext in MESH_EXTENSIONS {
            assert!(
                supported.contains(&format!(".{ext}")),
                "{ext} in {supported}"
            );
        }
        // Every ".xyz" the library names is in the filter.
        let named = supported
            .split(|c: char| c != '.' && !c.is_ascii_alphanumeric())
            .filter_map(|w| w.strip_prefix('.'))
            .filter(|w| !w.is_empty() && !w.chars().next().unwrap().is_ascii_digit())
            .count();
        assert_eq!(named, MESH_EXTENSIONS.len(), "{supported}");
    }

    #[test]
    fn filters_take_their_extensions_in_any_case() {
        assert!(Purpose::Mesh.accepts(Path::new("a/cube.VTU")));
        assert!(Purpose::Mesh.accepts(Path::new("m.msh")));
        assert!(!Purpose::Mesh.accepts(Path::new("cam.json")));
        assert!(!Purpose::Mesh.accepts(Path::new("vtu")));
        assert!(Purpose::LoadTf.accepts(Path::new("tf.json")));
        assert!(!Purpose::ColourMaps.accepts(Path::new("tf.png")));
        assert!(Purpose::SaveImage.accepts(Path::new("view.exr")));
        assert!(!Purpose::SaveImage.accepts(Path::new("view.jpg")));
        assert!(Purpose::SaveImage.saves() && !Purpose::Mesh.saves());
    }

    #[test]
    fn the_dialog_starts_beside_the_file() {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data");
        let dir = data.canonicalize().unwrap();
        assert_eq!(folder_of(&data.join("cube.vtu")), Some(dir.clone()));
        assert_eq!(folder_of(&data), Some(dir));
        // A new file's folder counts; a missing folder does not.
        assert!(folder_of(&data.join("not-yet.png")).is_some());
        assert_eq!(folder_of(Path::new("/no/such/folder/x.json")), None);
        let here = Path::new(".").canonicalize().unwrap();
        assert_eq!(folder_of(Path::new("tetcast-view.png")), Some(here));
    }
}
