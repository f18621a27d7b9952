//! The viewer's file actions, as the Save section's and path fields' buttons and the
//! file dialogs call them: the view saved as an image at a chosen size (rendered again
//! by the worker), and the camera and TF JSON saved and loaded.

use super::{ViewerApp, PREVIEW_DIVISOR};
use crate::scene::SceneError;
use crate::worker::Request;
use std::path::Path;
use tetcast::camera::Camera;

/// The largest width or height an image is saved at.
pub const MAX_SAVE_SIZE: u32 = 16384;

impl ViewerApp {
    /// Renders the current view again at `width` × `height` (full quality, read back,
    /// the same camera: the aspect follows the size) and writes it to `path` (.png or
    /// .exr); the reply comes as a message. A size of 0 or over [`MAX_SAVE_SIZE`] is
    /// refused with a message.
    pub fn save_image(&mut self, path: &Path, width: u32, height: u32) {
        self.image_text = path.display().to_string();
        if let Err(problem) = check_save_size(width, height) {
            self.message = Some(format!("{}: {problem}", path.display()));
            return;
        }
        let (Some(worker), Some(request)) = (&self.worker, self.desired(width, height, false))
        else {
            return;
        };
        self.saving = true;
        worker.send(Request::Save {
            path: path.to_path_buf(),
            request,
        });
    }

    /// The size the Save section saves at: the one set, else the frame on screen's at
    /// full quality; `None` while nothing is shown.
    pub fn save_size_now(&self) -> Option<(u32, u32)> {
        self.save_size.or_else(|| self.on_screen_size())
    }

    /// The size of the frame on screen at full quality (a preview is scaled up).
    pub(crate) fn on_screen_size(&self) -> Option<(u32, u32)> {
        let r = self.shown_request()?;
        let k = if r.preview { PREVIEW_DIVISOR } else { 1 };
        Some((r.width * k, r.height * k))
    }

    /// Reads the camera JSON `path` (what `tetcast render --camera` reads) into the
    /// view; a problem goes to the message line.
    pub fn load_camera(&mut self, path: &Path) {
        self.camera_text = path.display().to_string();
        let Some(camera) = self.camera.as_mut() else {
            return;
        };
        match Camera::from_json_file(path) {
            Ok((c, _)) => {
                *camera = c;
                self.interacted();
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    /// Writes the current camera to `path` as JSON; a problem goes to the message line.
    pub fn save_camera(&mut self, path: &Path) {
        self.camera_text = path.display().to_string();
        let Some(camera) = &self.camera else { return };
        let text = serde_json::to_string_pretty(&camera.to_json()).unwrap_or_default();
        if let Err(e) = std::fs::write(path, text + "\n") {
            self.message = Some(SceneError::new(path, e).message);
        }
    }

    /// Loads the TF JSON `path` (simple or ParaView form); what came of it goes to the
    /// message line.
    pub fn load_tf(&mut self, path: &Path) {
        self.tf_text = path.display().to_string();
        let Some(scene) = &self.scene else { return };
        let result = self.tf.load(path, scene);
        let loaded = result.is_ok();
        self.report(result);
        if loaded {
            self.tf_changed();
            // Edits preview at reduced size like camera moves, then refine when idle.
            self.interacted();
        }
    }

    /// Writes the TF in its simple JSON form to `path`; what came of it goes to the
    /// message line.
    pub fn save_tf(&mut self, path: &Path) {
        self.tf_text = path.display().to_string();
        let result = self.tf.save(path);
        self.report(result);
    }

    /// Whether a save is still under way.
    pub fn saving(&self) -> bool {
        self.saving
    }
}

/// Whether `width` × `height` is a size to save at: 1 to [`MAX_SAVE_SIZE`] each way.
pub fn check_save_size(width: u32, height: u32) -> Result<(), String> {
    if (1..=MAX_SAVE_SIZE).contains(&width) && (1..=MAX_SAVE_SIZE).contains(&height) {
        Ok(())
    } else {
        Err(format!(
            "cannot save at {width} × {height} pixels: width and height must be 1 to \
             {MAX_SAVE_SIZE}"
        ))
    }
}
