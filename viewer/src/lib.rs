//! tetcast's interactive viewer (egui on eframe's wgpu device): the pieces behind the
//! `tetcast-viewer` binary, a library so that tests can draw it headless.

pub mod app;
pub mod camera_control;
pub mod colour_maps;
pub mod file_dialogs;
pub mod gpu_setup;
pub mod image_paint;
pub mod opacity_editor;
pub mod panels;
pub mod partitions;
pub mod save;
pub mod scene;
pub mod screenshot;
pub mod tf_editor;
pub mod worker;

pub use app::{OpenOptions, ViewerApp};
