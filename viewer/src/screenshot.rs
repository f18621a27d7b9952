//! `--screenshot FILE.png`: once the first full-quality frame is on screen, a screenshot
//! of the whole window is saved and the viewer exits 0; past the time-out it exits 1.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What became of the screenshot.
enum Outcome {
    Saved,
    Failed(String),
}

pub struct Screenshot {
    path: PathBuf,
    deadline: Instant,
    timeout: Duration,
    pending: Option<Receiver<Outcome>>,
}

impl Screenshot {
    pub fn new(path: PathBuf, timeout: Duration) -> Self {
        Self {
            path,
            deadline: Instant::now() + timeout,
            timeout,
            pending: None,
        }
    }

    /// Called every UI frame with whether the viewer has settled at full quality.
    pub fn poll(&mut self, ctx: &egui::Context, settled: bool) {
        if let Some(receiver) = &self.pending {
            match receiver.try_recv() {
                Ok(Outcome::Saved) => {
                    eprintln!("saved {}", self.path.display());
                    std::process::exit(0);
                }
                Ok(Outcome::Failed(e)) => {
                    eprintln!("error: {}: {e}", self.path.display());
                    std::process::exit(1);
                }
                Err(_) => ctx.request_repaint_after(Duration::from_millis(50)),
            }
        } else if settled {
            let (sender, receiver) = mpsc::channel();
            let path = self.path.clone();
            let wake = ctx.clone();
            ctx.request_screenshot(move |image| {
                let _ = sender.send(match save(&path, &image) {
                    Ok(()) => Outcome::Saved,
                    Err(e) => Outcome::Failed(e),
                });
                wake.request_repaint();
            });
            self.pending = Some(receiver);
            ctx.request_repaint();
        }
        if Instant::now() > self.deadline {
            eprintln!(
                "error: no full-quality frame within {} s (--screenshot-timeout)",
                self.timeout.as_secs_f64()
            );
            std::process::exit(1);
        }
        ctx.request_repaint_after(Duration::from_millis(200));
    }
}

/// The window's pixels as an 8-bit RGBA PNG.
fn save(path: &std::path::Path, image: &Arc<egui::ColorImage>) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let [w, h] = image.size;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer
        .write_image_data(image.as_raw())
        .map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())
}
