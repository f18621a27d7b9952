//! The side panel: file, camera, transfer function, mesh info and the last frame's stats.

use crate::app::{check_save_size, ViewerApp, MAX_SAVE_SIZE};
use crate::camera_control as cam;
use crate::colour_maps::ColourMap;
use crate::file_dialogs::{self as dialogs, Purpose};
use crate::opacity_editor::{self, Histogram};
use crate::tf_editor::TfSource;
use egui::Ui;
use std::path::PathBuf;

/// One collapsible part of the panel.
type Section = fn(&mut ViewerApp, &mut Ui);

pub fn controls(app: &mut ViewerApp, ui: &mut Ui) {
    if let Some(message) = &app.message {
        ui.colored_label(egui::Color32::from_rgb(255, 110, 110), message);
        ui.separator();
    }
    file_section(app, ui);
    let sections: [(&str, Section); 6] = [
        ("Camera", camera_section),
        ("Transfer function", tf_section),
        ("Save", save_section),
        ("Mesh", |app, ui| mesh_section(app, ui)),
        ("Partitions", crate::partitions::panel),
        ("Last frame", stats_section),
    ];
    for (title, section) in sections {
        egui::CollapsingHeader::new(title)
            .default_open(true)
            .show(ui, |ui| section(app, ui));
    }
}

/// A path field with a button, then a button opening the dialog for `purpose`; the
/// path when the first button is pressed (or Enter).
fn path_row(
    app: &mut ViewerApp,
    ui: &mut Ui,
    text: fn(&mut ViewerApp) -> &mut String,
    (button, dialog, purpose): (&str, &str, Purpose),
) -> Option<PathBuf> {
    ui.horizontal(|ui| {
        let text = text(app);
        let field = ui.add(egui::TextEdit::singleline(text).desired_width(160.0));
        let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        let path = (ui.button(button).clicked() || enter)
            .then(|| PathBuf::from(text.trim()))
            .filter(|p| !p.as_os_str().is_empty());
        dialogs::button(app, ui, dialog, purpose);
        path
    })
    .inner
}

/// The "…" menu of a JSON field that is both loaded and saved: a dialog for each.
fn load_save_menu(app: &mut ViewerApp, ui: &mut Ui, load: Purpose, save: Purpose) {
    ui.menu_button("…", |ui| {
        dialogs::button(app, ui, "Load…", load);
        dialogs::button(app, ui, "Save as…", save);
    });
}

fn file_section(app: &mut ViewerApp, ui: &mut Ui) {
    ui.label("Mesh file (or drop one on the window):");
    if let Some(path) = path_row(
        app,
        ui,
        |a| &mut a.path_text,
        ("Open", "Open…", Purpose::Mesh),
    ) {
        app.open_mesh(&path, None);
    }
    ui.separator();
}

fn camera_section(app: &mut ViewerApp, ui: &mut Ui) {
    let Some(bounds) = app.scene.as_ref().map(|s| s.bounds()) else {
        ui.label("no mesh");
        return;
    };
    let Some(mut camera) = app.camera.clone() else {
        return;
    };
    let mut changed = false;
    ui.horizontal(|ui| {
        changed |= ui
            .radio_value(&mut camera.parallel, false, "perspective")
            .changed();
        changed |= ui
            .radio_value(&mut camera.parallel, true, "orthographic")
            .changed();
    });
    ui.horizontal(|ui| {
        if ui
            .button("Reset")
            .on_hover_text("frame the mesh (R)")
            .clicked()
        {
            camera = cam::reset(bounds.0, bounds.1, camera.parallel);
            changed = true;
        }
        for (label, az, el) in cam::AXIS_PRESETS {
            if ui
                .small_button(label)
                .on_hover_text(format!("look from {label}"))
                .clicked()
            {
                camera = cam::framed(bounds.0, bounds.1, az, el, camera.parallel);
                changed = true;
            }
        }
    });
    ui.label(
        "drag: orbit · right / middle / shift-drag: pan · wheel: zoom · arrows: orbit \
         (shift: pan) · +/−: zoom · W/S: fly · R: reset",
    );
    if changed {
        app.camera = Some(camera);
        app.interacted();
    }
    ui.label("Camera JSON (what tetcast render --camera reads):");
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut app.camera_text).desired_width(130.0));
        let path = PathBuf::from(app.camera_text.trim());
        if ui.button("Load").clicked() {
            app.load_camera(&path);
        }
        if ui.button("Save").clicked() {
            app.save_camera(&path);
        }
        load_save_menu(app, ui, Purpose::LoadCamera, Purpose::SaveCamera);
    });
}

fn tf_section(app: &mut ViewerApp, ui: &mut Ui) {
    let Some(scene) = app.scene.clone() else {
        ui.label("no mesh");
        return;
    };
    let mut changed = false;
    let current = scene.field().name.clone();
    let mut field = current.clone();
    egui::ComboBox::from_label("field")
        .selected_text(&field)
        .show_ui(ui, |ui| {
            for name in scene.field_names() {
                ui.selectable_value(&mut field, name.to_string(), name);
            }
        });
    if field != current {
        app.switch_field(&field);
        return;
    }
    let shown = match &app.tf.source {
        TfSource::Preset(name) => name.clone(),
        TfSource::ParaView(map) => map.name.clone(),
        TfSource::File(path) => format!("file {}", path.display()),
    };
    let mut chosen = None;
    egui::ComboBox::from_label("colour map")
        .selected_text(shown)
        .show_ui(ui, |ui| {
            let mut file = None;
            for map in app.colour_maps() {
                let (selected, hover) = match &map {
                    ColourMap::Builtin { name, description } => (
                        app.tf.source == TfSource::Preset(name.to_string()),
                        description.to_string(),
                    ),
                    ColourMap::ParaView(m) => {
                        if file != Some(m.file.clone()) {
                            ui.separator();
                            let name = m.file.file_name().unwrap_or(m.file.as_os_str());
                            ui.weak(name.to_string_lossy().into_owned());
                            file = Some(m.file.clone());
                        }
                        (
                            app.tf.source == TfSource::ParaView(m.clone()),
                            format!(
                                "from {}: its colours over the range, the opacity kept",
                                m.file.display()
                            ),
                        )
                    }
                };
                if ui
                    .selectable_label(selected, map.name())
                    .on_hover_text(hover)
                    .clicked()
                {
                    chosen = Some(map);
                }
            }
        });
    if let Some(map) = chosen {
        app.choose_colour_map(&map);
    }
    ui.label("ParaView colour-map presets (.json; or drop one on the window):");
    if let Some(path) = path_row(
        app,
        ui,
        |a| &mut a.maps_text,
        ("Add", "…", Purpose::ColourMaps),
    ) {
        app.add_colour_map_file(&path);
    }
    let (mut lo, mut hi) = app.tf.shown_range(&scene);
    let speed = ((hi - lo).abs() * 1e-3).max(1e-12);
    ui.horizontal(|ui| {
        ui.label("range");
        let a = ui.add(egui::DragValue::new(&mut lo).speed(speed));
        let b = ui.add(egui::DragValue::new(&mut hi).speed(speed));
        if (a.changed() || b.changed()) && lo < hi {
            app.tf.range = Some((lo, hi));
            changed = true;
        }
        if ui
            .small_button("field")
            .on_hover_text("the field's own range")
            .clicked()
        {
            app.tf.range = Some(scene.field_range);
            changed = true;
        }
    });
    let scale = ui.add(
        egui::Slider::new(&mut app.tf.opacity_scale, 0.01..=100.0)
            .logarithmic(true)
            .text("opacity ×"),
    );
    changed |= scale.changed();
    changed |= opacity_section(app, ui, &scene);
    if changed {
        app.tf_changed();
        // Edits preview at reduced size like camera moves, then refine when idle.
        app.interacted();
    }
    ui.label("TF JSON (simple or ParaView; saved as the simple form):");
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut app.tf_text).desired_width(130.0));
        let path = PathBuf::from(app.tf_text.trim());
        if ui.button("Load").clicked() {
            app.load_tf(&path);
        }
        if ui.button("Save").clicked() {
            app.save_tf(&path);
        }
        load_save_menu(app, ui, Purpose::LoadTf, Purpose::SaveTf);
    });
}

fn mesh_section(app: &ViewerApp, ui: &mut Ui) {
    let Some(scene) = &app.scene else {
        ui.label("no mesh");
        return;
    };
    let (lo, hi) = scene.bounds();
    let m = &scene.mesh;
    egui::Grid::new("mesh info").num_columns(2).show(ui, |ui| {
        let mut row = |k: &str, v: String| {
            ui.label(k);
            ui.label(v);
            ui.end_row();
        };
        row("file", scene.file_name());
        row("points", m.points.len().to_string());
        row("tets", m.tets.len().to_string());
        row(
            "exterior faces",
            scene.topology.exterior_faces.len().to_string(),
        );
        row("bounds min", format!("{:.4} {:.4} {:.4}", lo.x, lo.y, lo.z));
        row("bounds max", format!("{:.4} {:.4} {:.4}", hi.x, hi.y, hi.z));
        let (a, b) = scene.field_range;
        row(
            "field",
            format!("{} [{a:.4e}, {b:.4e}]", scene.field().name),
        );
        row("d0", format!("{:.4e}", scene.unit_distance));
        let r = &m.report;
        row("inverted (fixed)", r.inverted_reoriented.to_string());
        row("zero volume", r.zero_volume_tets.to_string());
        row(
            "non-manifold faces",
            scene.topology.non_manifold_faces.len().to_string(),
        );
        row("duplicate points", r.duplicate_points.to_string());
        row("load", format!("{:.2} s", scene.load_seconds));
    });
}

fn save_section(app: &mut ViewerApp, ui: &mut Ui) {
    let Some(size) = app.on_screen_size() else {
        ui.label("nothing shown yet");
        return;
    };
    ui.label("Image (.png over black or .exr), the view rendered again at full quality:");
    let (mut w, mut h) = app.save_size.unwrap_or(size);
    let aspect = "the image is rendered again at this size with the same camera: the \
                  vertical view stays, the aspect follows the size (a wider image shows \
                  more at the sides)";
    let mut edited = false;
    ui.horizontal(|ui| {
        edited |= ui
            .add(egui::DragValue::new(&mut w).speed(4.0))
            .on_hover_text(aspect)
            .changed();
        ui.label("×");
        edited |= ui
            .add(egui::DragValue::new(&mut h).speed(4.0))
            .on_hover_text(aspect)
            .changed();
        ui.label("pixels");
        let on_screen = app.save_size.is_none();
        if ui
            .add_enabled(!on_screen, egui::Button::new("as on screen").small())
            .on_hover_text(format!("{} × {}", size.0, size.1))
            .clicked()
        {
            app.save_size = None;
        }
    });
    if edited {
        app.save_size = Some((w, h));
    }
    let (w, h) = app.save_size.unwrap_or(size);
    match check_save_size(w, h) {
        Err(problem) => {
            ui.colored_label(egui::Color32::from_rgb(255, 110, 110), problem);
        }
        Ok(()) if app.save_size.is_none() => {
            ui.label("as on screen");
        }
        Ok(()) => {}
    }
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut app.image_text).desired_width(130.0));
        let button = ui
            .add_enabled(!app.saving(), egui::Button::new("Save image"))
            .on_hover_text(format!(
                "{w} × {h} pixels (1 to {MAX_SAVE_SIZE} each way); {aspect}"
            ));
        if button.clicked() {
            let path = PathBuf::from(app.image_text.trim());
            app.save_image(&path, w, h);
        }
        ui.add_enabled_ui(!app.saving(), |ui| {
            dialogs::button(app, ui, "…", Purpose::SaveImage);
        });
    });
}

fn stats_section(app: &mut ViewerApp, ui: &mut Ui) {
    ui.checkbox(
        &mut app.time_stages,
        "time each stage (waits between stages)",
    );
    ui.label(format!("UI {:.0} fps", app.ui_fps()));
    if let Some(t) = app.time_to_full {
        ui.label(format!("full quality {:.2} s after the mouse stopped", t));
    }
    let Some(shown) = &app.shown else { return };
    let f = &shown.frame;
    let s = &f.stats;
    egui::Grid::new("frame stats")
        .num_columns(2)
        .show(ui, |ui| {
            let mut row = |k: &str, v: String| {
                ui.label(k);
                ui.label(v);
                ui.end_row();
            };
            let kind = if f.request.preview { "preview" } else { "full" };
            row(
                "size",
                format!("{} × {} ({kind})", f.request.width, f.request.height),
            );
            if let Some(parts) = &f.request.in_parts {
                row("rendered in", format!("{parts:?}"));
            }
            row("frame", format!("{:.1} ms", f.seconds * 1e3));
            row("renderer", format!("{:.1} ms", s.seconds.frame * 1e3));
            let stage =
                |t: Option<f64>| t.map_or("–".to_string(), |t| format!("{:.1} ms", t * 1e3));
            row("visible faces", stage(s.seconds.visible_faces));
            row("raster", stage(s.seconds.raster));
            row("march", stage(s.seconds.march));
            row("rays", s.rays.to_string());
            row("entries", s.entries.to_string());
            row("windows", s.entry_tiles.to_string());
            row("tet steps", s.tet_steps.to_string());
            row("eye inside", s.eye_inside.to_string());
            if s.step_cap_hits > 0 {
                row("step-cap hits", s.step_cap_hits.to_string());
            }
        });
}

/// The opacity curve over the field's histogram; whether it changed.
fn opacity_section(app: &mut ViewerApp, ui: &mut Ui, scene: &crate::scene::Scene) -> bool {
    let mut custom = app.tf.opacity_curve.is_some();
    let toggled = ui.checkbox(&mut custom, "edit the opacity curve").changed();
    if !custom {
        if toggled {
            app.tf.opacity_curve = None;
        }
        return toggled;
    }
    let range = app.tf.shown_range(scene);
    if app.tf.opacity_curve.is_none() {
        // The TF's own opacity, before the opacity scale (applied on top of the curve).
        let curve = app
            .tf
            .current_curve(scene)
            .unwrap_or_else(|| vec![[0.0, 0.0], [1.0, 1.0]]);
        app.tf.opacity_curve = Some(curve);
    }
    let key = (scene.field().name.clone(), range);
    if app.histogram.as_ref().is_none_or(|(k, _)| *k != key) {
        let h = Histogram::of(&scene.field().values, range, 128);
        app.histogram = Some((key, h));
    }
    let tf = app.tf.tf().cloned();
    let (Some(curve), Some((_, histogram))) = (app.tf.opacity_curve.as_mut(), &app.histogram)
    else {
        return false;
    };
    opacity_editor::show(ui, curve, histogram, tf.as_ref()) || toggled
}
