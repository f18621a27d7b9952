//! ParaView colour-map preset files added to the colour-map list: a JSON array of preset
//! objects ("Name", "ColorSpace", "RGBPoints", optionally "Points"), as ParaView's
//! "Choose Preset" dialog exports. Each named map is checked through the library's
//! ParaView reader when the file is added and kept as its own JSON object, which the
//! same reader turns into a TF when it is chosen (`TfEditor::rebuild`).

use crate::scene::SceneError;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tetcast::transfer::{parse_transfer_function, preset_names, LoadOptions, TfContext};

/// One colour map of a ParaView preset file.
#[derive(Debug, Clone, PartialEq)]
pub struct ParaViewMap {
    pub file: PathBuf,
    /// Its "Name", as the list shows it.
    pub name: String,
    /// The preset object alone, as JSON, for the library's reader.
    pub(crate) json: String,
}

impl ParaViewMap {
    /// How the map's file and name start the reader's errors and the TF's source.
    pub(crate) fn origin(&self) -> String {
        format!("{} preset {:?}", self.file.display(), self.name)
    }
}

/// The maps of one preset file and what was left out of it.
#[derive(Debug, Clone, PartialEq)]
pub struct PresetFile {
    pub path: PathBuf,
    pub maps: Vec<Arc<ParaViewMap>>,
    /// Entries that are not usable colour maps, each with its problem.
    pub skipped: Vec<String>,
}

/// Why a file gave no colour maps.
#[derive(Debug, Clone, PartialEq)]
pub enum PresetFileError {
    /// The file holds a TF in the simple form (`"color"` / `"opacity"`), not presets.
    SimpleForm(SceneError),
    Bad(SceneError),
}

impl PresetFileError {
    pub fn error(&self) -> &SceneError {
        match self {
            Self::SimpleForm(e) | Self::Bad(e) => e,
        }
    }
}

/// Reads the ParaView preset file `path`: its named colour maps (those the library
/// reads), the rest listed in [`PresetFile::skipped`]. A file with no usable map, or not
/// readable as JSON presets, is an error that names it.
pub fn read_preset_file(path: &Path) -> Result<PresetFile, PresetFileError> {
    let bad = |problem: String| PresetFileError::Bad(SceneError::new(path, problem));
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let value: Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
    let items = match value {
        Value::Array(items) => items,
        Value::Object(obj) if obj.contains_key("color") || obj.contains_key("opacity") => {
            return Err(PresetFileError::SimpleForm(SceneError::new(
                path,
                "a transfer function in the simple form, not ParaView colour-map presets \
                 (load it as a TF file)",
            )))
        }
        // One preset object on its own: named by its "Name", else by the file.
        Value::Object(mut obj) => {
            if !obj.contains_key("Name") {
                let stem = path.file_stem().map_or_else(
                    || "unnamed".to_string(),
                    |s| s.to_string_lossy().into_owned(),
                );
                obj.insert("Name".into(), Value::String(stem));
            }
            vec![Value::Object(obj)]
        }
        _ => {
            return Err(bad(
                "expected a JSON array of ParaView presets (objects with \"Name\" and \
                 \"RGBPoints\")"
                    .into(),
            ))
        }
    };
    // The reader's checks do not depend on the field: any range and d0 do.
    let ctx = TfContext {
        field_range: (0.0, 1.0),
        range: None,
        unit_distance: 1.0,
    };
    let mut file = PresetFile {
        path: path.to_path_buf(),
        maps: Vec::new(),
        skipped: Vec::new(),
    };
    for (k, item) in items.iter().enumerate() {
        let Value::Object(obj) = item else {
            file.skipped.push(format!("[{k}]: not an object"));
            continue;
        };
        let Some(name) = obj.get("Name").and_then(Value::as_str) else {
            file.skipped.push(format!("[{k}]: no \"Name\""));
            continue;
        };
        if file.maps.iter().any(|m| m.name == name) {
            file.skipped
                .push(format!("[{k}] {name:?}: a second map of that name"));
            continue;
        }
        let map = ParaViewMap {
            file: path.to_path_buf(),
            name: name.to_string(),
            json: item.to_string(),
        };
        let origin = map.origin();
        match parse_transfer_function(&map.json, &origin, &ctx, &LoadOptions::default()) {
            Ok(_) => file.maps.push(Arc::new(map)),
            Err(e) => {
                let e = e.to_string();
                let problem = e.strip_prefix(&format!("{origin}: ")).unwrap_or(&e);
                file.skipped.push(format!("[{k}] {name:?}: {problem}"));
            }
        }
    }
    if file.maps.is_empty() {
        let why = if file.skipped.is_empty() {
            "no presets in the file".to_string()
        } else {
            summary(&file.skipped)
        };
        return Err(bad(format!("no usable colour maps: {why}")));
    }
    Ok(file)
}

/// The first few of `problems`, and how many there are.
fn summary(problems: &[String]) -> String {
    const SHOWN: usize = 3;
    let mut text = problems[..problems.len().min(SHOWN)].join("; ");
    if problems.len() > SHOWN {
        text.push_str(&format!("; ... ({} in all)", problems.len()));
    }
    text
}

impl PresetFile {
    /// What adding it tells the user.
    pub fn report(&self) -> String {
        let n = self.maps.len();
        let mut text = format!(
            "{}: added {n} colour map{}",
            self.path.display(),
            if n == 1 { "" } else { "s" }
        );
        if !self.skipped.is_empty() {
            text.push_str(&format!(
                "; skipped {}: {}",
                self.skipped.len(),
                summary(&self.skipped)
            ));
        }
        text
    }
}

/// An entry of the colour-map list.
#[derive(Debug, Clone, PartialEq)]
pub enum ColourMap {
    Builtin {
        name: &'static str,
        description: &'static str,
    },
    ParaView(Arc<ParaViewMap>),
}

impl ColourMap {
    pub fn name(&self) -> &str {
        match self {
            Self::Builtin { name, .. } => name,
            Self::ParaView(map) => &map.name,
        }
    }
}

/// The colour-map list: the built-in presets, then the added files' maps.
#[derive(Debug, Clone, Default)]
pub struct ColourMaps {
    pub files: Vec<PresetFile>,
}

impl ColourMaps {
    /// Adds the preset file `path` (read again, in its place, if it was added before);
    /// what to tell the user.
    pub fn add(&mut self, path: &Path) -> Result<String, PresetFileError> {
        let file = read_preset_file(path)?;
        let report = file.report();
        match self.files.iter_mut().find(|f| f.path == file.path) {
            Some(old) => *old = file,
            None => self.files.push(file),
        }
        Ok(report)
    }

    /// Every entry, in the order the list shows them.
    pub fn list(&self) -> Vec<ColourMap> {
        let builtins = preset_names()
            .iter()
            .map(|&(name, description)| ColourMap::Builtin { name, description });
        let added = self
            .files
            .iter()
            .flat_map(|f| f.maps.iter().cloned().map(ColourMap::ParaView));
        builtins.chain(added).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("tetcast-viewer-maps-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp folder");
        let path = dir.join(name);
        std::fs::write(&path, text).expect("temp file");
        path
    }

    #[test]
    fn named_maps_are_kept_and_the_rest_skipped_with_reasons() {
        let path = temp(
            "mixed.json",
            r#"[
              {"Name": "A", "ColorSpace": "RGB", "RGBPoints": [0, 1, 0, 0, 1, 0, 0, 1]},
              {"Name": "Cats", "IndexedColors": [1, 0, 0]},
              {"ColorSpace": "RGB", "RGBPoints": [0, 1, 0, 0, 1, 0, 0, 1]},
              {"Name": "B", "ColorSpace": "Lab", "RGBPoints": [-1, 0, 1, 0, 2, 1, 1, 0],
               "Points": [-1, 0, 0.5, 0, 2, 1, 0.5, 0]},
              {"Name": "A", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]},
              3
            ]"#,
        );
        let file = read_preset_file(&path).expect("two usable maps");
        let names: Vec<&str> = file.maps.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["A", "B"]);
        assert_eq!(file.skipped.len(), 4, "{:?}", file.skipped);
        assert!(
            file.skipped[0].contains("IndexedColors"),
            "{:?}",
            file.skipped
        );
        let report = file.report();
        assert!(report.contains("added 2 colour maps"), "{report}");
        assert!(report.contains("(4 in all)"), "{report}");

        let mut maps = ColourMaps::default();
        maps.add(&path).expect("added");
        maps.add(&path).expect("added again, in place");
        let list = maps.list();
        assert_eq!(list.len(), preset_names().len() + 2);
        assert_eq!(list[list.len() - 1].name(), "B");
    }

    #[test]
    fn bad_files_name_the_file_and_the_problem() {
        let cases = [
            ("broken.json", "[{\"Name\": ", "not valid JSON"),
            ("number.json", "42", "expected a JSON array"),
            ("empty.json", "[]", "no presets"),
            (
                "space.json",
                r#"[{"Name": "X", "ColorSpace": "CMYK", "RGBPoints": [0, 0, 0, 0]}]"#,
                "\"CMYK\" is not supported",
            ),
        ];
        for (name, text, problem) in cases {
            let path = temp(name, text);
            let err = read_preset_file(&path).expect_err(name);
            let message = &err.error().message;
            assert!(
                message.starts_with(&path.display().to_string()),
                "{message}"
            );
            assert!(message.contains(problem), "{name}: {message}");
        }
        let missing = std::env::temp_dir().join("tetcast-viewer-no-such-presets.json");
        let err = read_preset_file(&missing).expect_err("missing");
        assert!(err.error().message.contains("cannot read"), "{err:?}");
        let simple = temp(
            "simple.json",
            r#"{"color": [[0, 1, 1, 1]], "opacity": [[0, 1]]}"#,
        );
        assert!(matches!(
            read_preset_file(&simple),
            Err(PresetFileError::SimpleForm(_))
        ));
    }
}
