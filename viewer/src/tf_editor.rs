//! The transfer-function panel's state (first slice): a built-in preset, a map of an
//! added ParaView preset file (src/colour_maps.rs) or a TF file, the scalar range it is
//! stretched to, and an opacity scale; the TF it gives comes from
//! the library's loaders, and saving writes the simple JSON `tetcast render --tf` reads
//! (field units, range and d0 baked in).

use crate::colour_maps::ParaViewMap;
use crate::opacity_editor::curve_of;
use crate::scene::{Scene, SceneError};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tetcast::transfer::{
    load_transfer_function, parse_transfer_function, preset, LoadOptions, TransferFunction,
    DEFAULT_PRESET,
};

/// Where the TF's shape comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum TfSource {
    Preset(String),
    /// A map of a ParaView preset file, stretched like a built-in preset.
    ParaView(Arc<ParaViewMap>),
    File(PathBuf),
}

/// The TF panel's settings and the TF they give.
#[derive(Debug, Clone)]
pub struct TfEditor {
    pub source: TfSource,
    /// `--range`: the span the TF is stretched to; `None`: a preset's field range, a
    /// file's own points.
    pub range: Option<(f64, f64)>,
    /// Multiplies τ everywhere (1: as loaded).
    pub opacity_scale: f64,
    /// The edited opacity curve (x across the range, opacity a, both 0–1), replacing the
    /// source's τ with a / d0 when set (src/opacity_editor.rs).
    pub opacity_curve: Option<Vec<[f64; 2]>>,
    /// The TF of the settings above, on the current scene.
    tf: Option<TransferFunction>,
}

impl Default for TfEditor {
    fn default() -> Self {
        Self {
            source: TfSource::Preset(DEFAULT_PRESET.to_string()),
            range: None,
            opacity_scale: 1.0,
            opacity_curve: None,
            tf: None,
        }
    }
}

impl TfEditor {
    /// The TF to render; `None` until [`TfEditor::rebuild`] has succeeded.
    pub fn tf(&self) -> Option<&TransferFunction> {
        self.tf.as_ref()
    }

    /// Builds the TF of the current settings on `scene`. On an error the previous TF
    /// stays (and, for a file, the source goes back to it) so the view keeps working.
    pub fn rebuild(&mut self, scene: &Scene) -> Result<(), SceneError> {
        let ctx = scene.tf_context(self.range);
        let loaded = match &self.source {
            TfSource::Preset(name) => {
                preset(name, &ctx).map_err(|e| SceneError::new(&scene.path, e))?
            }
            TfSource::ParaView(map) => {
                let origin = map.origin();
                parse_transfer_function(&map.json, &origin, &ctx, &LoadOptions::default())
                    .map_err(|e| SceneError::new(&map.file, e))?
            }
            TfSource::File(path) => load_transfer_function(path, &ctx).map_err(|e| SceneError {
                message: e.to_string(),
            })?,
        };
        let mut tf = loaded.tf;
        if let Some(curve) = &self.opacity_curve {
            let (lo, hi) = self.range_of(scene, &tf);
            if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
                return Err(SceneError::new(
                    &scene.path,
                    format!("the opacity curve needs a range, not [{lo}, {hi}]: set one"),
                ));
            }
            let d0 = scene.unit_distance;
            tf.tau = curve
                .iter()
                .map(|&[x, a]| (lo + x * (hi - lo), a / d0))
                .collect();
        }
        for point in &mut tf.tau {
            point.1 *= self.opacity_scale;
        }
        self.tf = Some(tf);
        Ok(())
    }

    /// Switches to the TF file `path`; on an error the settings are left as they were.
    pub fn load(&mut self, path: &Path, scene: &Scene) -> Result<(), SceneError> {
        let before = self.clone();
        self.source = TfSource::File(path.to_path_buf());
        self.range = None;
        self.rebuild(scene).inspect_err(|_| *self = before)
    }

    /// Switches to the colour map `source` (a preset or a ParaView file's map). A
    /// ParaView map brings only its colours: the current opacity stays, as the opacity
    /// curve, and so does the current range (a file's own span becomes the set range).
    /// On an error the settings are left as they were.
    pub fn choose(&mut self, source: TfSource, scene: &Scene) -> Result<(), SceneError> {
        let before = self.clone();
        if matches!(source, TfSource::ParaView(_)) {
            if self.range.is_none() && matches!(self.source, TfSource::File(_)) {
                self.range = Some(self.shown_range(scene));
            }
            if self.opacity_curve.is_none() {
                self.opacity_curve = self.current_curve(scene);
            }
        }
        self.source = source;
        self.rebuild(scene).inspect_err(|_| *self = before)
    }

    /// The opacity curve of the current TF (before the opacity scale, which
    /// [`TfEditor::rebuild`] applies on top), over [`TfEditor::shown_range`].
    pub fn current_curve(&self, scene: &Scene) -> Option<Vec<[f64; 2]>> {
        let tf = self.tf.as_ref()?;
        let scale = self.opacity_scale;
        let d0 = if scale > 0.0 {
            scene.unit_distance / scale
        } else {
            scene.unit_distance
        };
        Some(curve_of(tf, self.shown_range(scene), d0))
    }

    /// Writes the current TF as the simple JSON, in field units.
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        let tf = self
            .tf
            .as_ref()
            .ok_or_else(|| SceneError::new(path, "no transfer function yet"))?;
        let text =
            serde_json::to_string_pretty(&tf.to_json()).map_err(|e| SceneError::new(path, e))?;
        std::fs::write(path, text + "\n").map_err(|e| SceneError::new(path, e))
    }

    /// The range shown in the panel (and the opacity curve's span): the set one, else
    /// a preset's field range, a file's own span.
    pub fn shown_range(&self, scene: &Scene) -> (f64, f64) {
        match &self.tf {
            Some(tf) => self.range_of(scene, tf),
            None => self.range.unwrap_or(scene.field_range),
        }
    }

    fn range_of(&self, scene: &Scene, loaded: &TransferFunction) -> (f64, f64) {
        if let Some(r) = self.range {
            return r;
        }
        match &self.source {
            TfSource::File(_) => {
                let points = loaded.breakpoints();
                (points[0], points[points.len() - 1])
            }
            TfSource::Preset(_) | TfSource::ParaView(_) => scene
                .tf_context(None)
                .target_range()
                .unwrap_or(scene.field_range),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tetcast::transfer::{load_transfer_function, TfContext};

    fn cube() -> Scene {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cube.vtu");
        Scene::open(&path, None).expect("the shipped cube")
    }

    #[test]
    fn a_saved_tf_is_what_the_cli_loads() {
        let scene = cube();
        let mut editor = TfEditor {
            source: TfSource::Preset("viridis".into()),
            range: Some((0.2, 0.7)),
            opacity_scale: 2.5,
            opacity_curve: Some(vec![[0.0, 0.0], [0.4, 0.9], [1.0, 0.1]]),
            tf: None,
        };
        editor.rebuild(&scene).expect("preset");
        let path = std::env::temp_dir().join("tetcast-viewer-tf-roundtrip.json");
        editor.save(&path).expect("save");
        // As `tetcast render --tf` reads it: no --range, any field range and d0.
        let ctx = TfContext {
            field_range: (-5.0, 5.0),
            range: None,
            unit_distance: 123.0,
        };
        let loaded = load_transfer_function(&path, &ctx).expect("load");
        assert_eq!(Some(&loaded.tf), editor.tf());
        let tau_max = editor.tf().map(|tf| tf.max_tau()).unwrap_or(0.0);
        assert!(tau_max > 0.0);
    }

    #[test]
    fn a_paraview_map_brings_its_colours_and_keeps_the_opacity() {
        let scene = cube();
        let path = std::env::temp_dir().join("tetcast-viewer-tf-paraview-maps.json");
        std::fs::write(
            &path,
            r#"[{"Name": "Red to blue", "ColorSpace": "RGB",
                 "RGBPoints": [0, 1, 0, 0, 10, 0, 0, 1],
                 "Points": [0, 1, 0.5, 0, 10, 1, 0.5, 0]}]"#,
        )
        .expect("temp file");
        let file = crate::colour_maps::read_preset_file(&path).expect("one map");
        let map = file.maps[0].clone();
        // From a TF file with its own span, the opacity scaled ×2.
        let tf_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/tf_cube.json");
        let mut editor = TfEditor::default();
        editor.load(&tf_path, &scene).expect("the shipped TF");
        editor.opacity_scale = 2.0;
        editor.rebuild(&scene).expect("scaled");
        let before = editor.tf().cloned().expect("a TF");
        let (lo, hi) = editor.shown_range(&scene);
        editor
            .choose(TfSource::ParaView(map.clone()), &scene)
            .expect("the map");
        assert_eq!(editor.source, TfSource::ParaView(map));
        assert_eq!(editor.shown_range(&scene), (lo, hi));
        let after = editor.tf().cloned().expect("a TF");
        // The map's colours, stretched from [0, 10] to the range ...
        assert_eq!(after.color_at(lo), [1.0, 0.0, 0.0]);
        assert_eq!(after.color_at(hi), [0.0, 0.0, 1.0]);
        let mid = after.color_at(0.5 * (lo + hi));
        assert!(
            (mid[0] - 0.5).abs() < 1e-9 && (mid[2] - 0.5).abs() < 1e-9,
            "{mid:?}"
        );
        // ... and the opacity as it was (not the map's constant 1, not scaled twice),
        // where its a = τ·d0 / scale is within the curve's 0–1.
        for k in 0..=20 {
            let s = lo + (hi - lo) * k as f64 / 20.0;
            let (a, b) = (before.tau_at(s), after.tau_at(s));
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                "τ({s}): {a} then {b}"
            );
        }
        assert!(before.max_tau() > 0.0);
    }

    #[test]
    fn a_bad_tf_file_is_named_and_the_old_tf_stays() {
        let scene = cube();
        let mut editor = TfEditor::default();
        editor.rebuild(&scene).expect("default preset");
        let before = editor.tf().cloned();
        let path = std::env::temp_dir().join("tetcast-viewer-bad-tf.json");
        std::fs::write(&path, "{\"color\": [[0, 1, 1]]}").expect("temp file");
        let err = editor.load(&path, &scene).expect_err("a bad TF");
        assert!(
            err.message.contains(&path.display().to_string()),
            "{}",
            err.message
        );
        assert_eq!(editor.tf().cloned(), before);
        assert_eq!(editor.source, TfSource::Preset(DEFAULT_PRESET.into()));
    }
}
