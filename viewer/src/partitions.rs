//! The partitions panel: the open mesh split into P parts by the partitioner
//! `tetcast render --partitions P` uses (METIS by default, through the same on-disk
//! cache), each part's load, and a view of every part's exterior faces in its own colour
//! with the grid's edges drawn, as in Ma (1996), Colour Plate 1.
//!
//! The worker partitions and builds the faces once per P (METIS takes a good fraction
//! of a second on large meshes); the UI thread only projects them with the viewer's
//! camera, and only when the camera, the image's place or the view's settings change.

use egui::epaint::{Mesh, WHITE_UV};
use egui::{Color32, Pos2, Rect};
use glam::DVec3;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use tetcast::cache::{cached_partition, Cache, CacheUse};
use tetcast::camera::Camera;
use tetcast::gpu::partitioned::imbalance;
use tetcast::mesh::TetMesh;
use tetcast::partition::{partition, Partition, PartitionStats, Partitioner};
use tetcast::topology::{locally_exterior_faces, Topology};

/// The most parts the panel offers.
pub const MAX_PARTS: usize = 64;
/// Half the width of the grid lines in pixels: each triangle draws its own border, so
/// an edge two faces share is twice this wide.
const HALF_LINE_PIXELS: f32 = 0.6;

/// A partition of the open mesh and what the panel shows of it.
pub struct Parts {
    /// The mesh it partitions (a reply for a mesh since closed is dropped).
    pub path: PathBuf,
    pub method: Partitioner,
    pub partition: Partition,
    /// Tets, volume, cut and boundary faces per part, as `tetcast partition` prints them.
    pub stats: PartitionStats,
    /// Whether the partition came from the on-disk cache.
    pub cache: CacheUse,
    /// Seconds to partition (or read the cache) and build the faces.
    pub seconds: f64,
    pub surface: PartSurface,
}

impl Parts {
    /// Partitions `mesh` (read from `path`) into `parts` by `method`, through `cache`
    /// as the CLI does, and builds every part's exterior faces.
    pub fn build(
        path: PathBuf,
        mesh: &TetMesh,
        topology: &Topology,
        parts: usize,
        method: Partitioner,
        cache: Option<&Cache>,
    ) -> Result<Self, String> {
        let start = std::time::Instant::now();
        let (partition, cache) = cached_partition(cache, mesh, parts, method, || {
            partition(mesh, topology, parts, method, None)
        })
        .map_err(|e| format!("partitioning into {parts} parts: {e}"))?;
        let stats = PartitionStats::gather(mesh, topology, &partition);
        let surface = PartSurface::build(mesh, topology, &partition);
        Ok(Self {
            path,
            method,
            partition,
            stats,
            cache,
            seconds: start.elapsed().as_secs_f64(),
            surface,
        })
    }

    pub fn count(&self) -> usize {
        self.partition.parts
    }

    /// Each part's exterior faces: those on the mesh's boundary and its cut faces, what
    /// the part's visible-face pass tests each frame.
    pub fn exterior_faces(&self) -> Vec<usize> {
        let s = &self.stats;
        (0..s.parts)
            .map(|p| s.exterior_faces.per_part[p] + s.cut_faces.per_part[p])
            .collect()
    }
}

/// A partition handed to the worker to render in: equal only to itself, so requests
/// compare without comparing a part id per tet.
#[derive(Clone)]
pub struct PartsRef(pub Arc<Parts>);

impl PartialEq for PartsRef {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl std::fmt::Debug for PartsRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} parts by {}", self.0.count(), self.0.method)
    }
}

/// Every part's exterior faces as triangles in world space (cut faces once for each of
/// their two parts, facing out of each), with a vertex per point and part.
pub struct PartSurface {
    pub positions: Vec<DVec3>,
    /// The part of each vertex.
    pub vertex_part: Vec<u32>,
    /// Outward (counter-clockwise from outside the part), indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Each part's centre (mean of its vertices), for the exploded view.
    pub centres: Vec<DVec3>,
    /// The mesh's centre.
    pub centre: DVec3,
    /// The radius of the mesh's bounding sphere.
    pub radius: f64,
}

impl PartSurface {
    pub fn build(mesh: &TetMesh, topology: &Topology, partition: &Partition) -> Self {
        let mut surface = Self {
            positions: Vec::new(),
            vertex_part: Vec::new(),
            triangles: Vec::new(),
            centres: Vec::with_capacity(partition.parts),
            centre: DVec3::ZERO,
            radius: 1.0,
        };
        let part_of = &partition.part_of;
        for part in 0..partition.parts as u32 {
            // The library's rule for a part's boundary (src/partition/subdomain.rs).
            let faces = locally_exterior_faces(&mesh.tets, &topology.neighbors, |t| {
                part_of.get(t as usize) == Some(&part)
            });
            let mut vertex_of: HashMap<u32, u32> = HashMap::new();
            let first = surface.positions.len();
            for face in faces {
                let triangle = face.vertices.map(|point| {
                    *vertex_of.entry(point).or_insert_with(|| {
                        surface.positions.push(mesh.points[point as usize]);
                        surface.vertex_part.push(part);
                        (surface.positions.len() - 1) as u32
                    })
                });
                surface.triangles.push(triangle);
            }
            let own = &surface.positions[first..];
            let sum: DVec3 = own.iter().copied().sum();
            surface.centres.push(sum / own.len().max(1) as f64);
        }
        let (lo, hi) = mesh.bounds();
        surface.centre = 0.5 * (lo + hi);
        let radius = 0.5 * (hi - lo).length();
        if radius.is_finite() && radius > 0.0 {
            surface.radius = radius;
        }
        surface
    }

    /// Triangles of each part.
    pub fn triangles_per_part(&self, parts: usize) -> Vec<usize> {
        let mut counts = vec![0; parts];
        for t in &self.triangles {
            if let Some(c) = counts.get_mut(self.vertex_part[t[0] as usize] as usize) {
                *c += 1;
            }
        }
        counts
    }
}

/// The colour of part `part`: hues in golden-ratio steps, so neighbours in id differ,
/// with saturation and value varied so that 64 parts stay apart.
pub fn part_colour(part: usize) -> Color32 {
    let hue = (part as f32 * 0.618_034).fract();
    let saturation = [0.75, 0.5, 0.95][part % 3];
    let value = [0.95, 0.75][(part / 3) % 2];
    egui::ecolor::Hsva::new(hue, saturation, value, 1.0).into()
}

/// The colour of the grid lines over a part.
fn line_colour(fill: Color32) -> Color32 {
    let dark = |c: u8| (c as f32 * 0.3) as u8;
    Color32::from_rgb(dark(fill.r()), dark(fill.g()), dark(fill.b()))
}

/// How the parts are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewSettings {
    /// Each part moved away from the mesh's centre by this fraction of the distance
    /// from the centre to the part's own centre (0: in place).
    pub explode: f32,
    /// 1 hides the volume behind the faces; less shows it through them.
    pub opacity: f32,
}

impl Default for ViewSettings {
    fn default() -> Self {
        Self {
            explode: 0.0,
            opacity: 1.0,
        }
    }
}

/// What a drawn mesh was made for: when none of it changed, the last one is drawn again.
#[derive(Debug, Clone, PartialEq)]
struct DrawKey {
    camera: Camera,
    rect: Rect,
    pixels_per_point: f32,
    settings: ViewSettings,
}

/// The faces of `surface` seen by `camera` in `rect` (points), back to front (the
/// painter's algorithm, with back faces culled), each triangle in its part's colour
/// inside a dark border: the grid's edges.
pub fn project(
    surface: &PartSurface,
    camera: &Camera,
    rect: Rect,
    pixels_per_point: f32,
    settings: ViewSettings,
) -> Mesh {
    let mut mesh = Mesh::default();
    if !(rect.width() > 0.0 && rect.height() > 0.0) {
        return mesh;
    }
    let aspect = (rect.width() / rect.height()) as f64;
    let explode = settings.explode.clamp(0.0, 10.0) as f64;
    let near = 1e-6 * surface.radius;
    // Screen position (points) and depth of each vertex.
    let projected: Vec<(Pos2, f64)> = surface
        .positions
        .iter()
        .zip(&surface.vertex_part)
        .map(|(&p, &part)| {
            let centre = surface.centres.get(part as usize).copied();
            let shift = centre.map_or(DVec3::ZERO, |c| (c - surface.centre) * explode);
            // z is the distance along the view, for both projections.
            let ndc = camera.to_ndc(p + shift, aspect);
            let x = rect.min.x + 0.5 * (ndc.x as f32 + 1.0) * rect.width();
            let y = rect.min.y + 0.5 * (1.0 - ndc.y as f32) * rect.height();
            (Pos2::new(x, y), ndc.z)
        })
        .collect();
    let mut order: Vec<(f64, u32)> = Vec::new();
    for (k, t) in surface.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|v| projected[v as usize]);
        // Behind the eye (perspective from inside the mesh): left out, not clipped.
        if !camera.parallel && (a.1 <= near || b.1 <= near || c.1 <= near) {
            continue;
        }
        if !(a.0.x.is_finite() && b.0.x.is_finite() && c.0.x.is_finite()) {
            continue;
        }
        // Outward faces run counter-clockwise seen from outside; on screen y points
        // down, so a face towards the eye runs clockwise there.
        let (u, v) = (b.0 - a.0, c.0 - a.0);
        if u.x * v.y - u.y * v.x >= 0.0 {
            continue;
        }
        order.push((a.1 + b.1 + c.1, k as u32));
    }
    // Far first; ties by index so the image does not flicker.
    order.sort_unstable_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
    let alpha = settings.opacity.clamp(0.0, 1.0);
    let half_line = HALF_LINE_PIXELS / pixels_per_point.max(1e-3);
    mesh.reserve_vertices(6 * order.len());
    mesh.reserve_triangles(2 * order.len());
    for (_, k) in order {
        let t = surface.triangles[k as usize];
        let part = surface.vertex_part[t[0] as usize] as usize;
        let fill = part_colour(part).gamma_multiply(alpha);
        let line = line_colour(part_colour(part)).gamma_multiply(alpha);
        let corners = t.map(|v| projected[v as usize].0);
        add_triangle(&mut mesh, corners, line);
        if let Some(inner) = inset(corners, half_line) {
            add_triangle(&mut mesh, inner, fill);
        }
    }
    mesh
}

fn add_triangle(mesh: &mut Mesh, [a, b, c]: [Pos2; 3], colour: Color32) {
    let first = mesh.vertices.len() as u32;
    for p in [a, b, c] {
        mesh.vertices.push(egui::epaint::Vertex {
            pos: p,
            uv: WHITE_UV,
            color: colour,
        });
    }
    mesh.add_triangle(first, first + 1, first + 2);
}

/// The triangle with each edge moved `by` inwards (scaled about its incentre), or
/// `None` when it is too thin to keep an inside: then it is all border.
fn inset([a, b, c]: [Pos2; 3], by: f32) -> Option<[Pos2; 3]> {
    let (la, lb, lc) = ((b - c).length(), (c - a).length(), (a - b).length());
    let perimeter = la + lb + lc;
    let twice_area = ((b - a).x * (c - a).y - (b - a).y * (c - a).x).abs();
    if perimeter.is_nan() || perimeter <= 0.0 {
        return None;
    }
    let inradius = twice_area / perimeter;
    if inradius <= by {
        return None;
    }
    let centre = Pos2::new(
        (la * a.x + lb * b.x + lc * c.x) / perimeter,
        (la * a.y + lb * b.y + lc * c.y) / perimeter,
    );
    let s = (inradius - by) / inradius;
    Some([a, b, c].map(|p| centre + (p - centre) * s))
}

/// The panel's state: the P asked for, the partition shown and the view.
pub struct PartitionsView {
    /// Parts asked for: 1 is off.
    pub wanted: usize,
    /// The fewest parts the open mesh renders in (1, or more when it does not fit one
    /// storage binding: then it always renders in the parts).
    pub required: usize,
    pub method: Partitioner,
    /// Draw the parts over (or instead of) the volume.
    pub show: bool,
    /// Render the volume in the parts, as `tetcast render --partitions P` does, for
    /// each part's tet steps.
    pub render_in_parts: bool,
    pub settings: ViewSettings,
    pub parts: Option<Arc<Parts>>,
    /// The (P, method) the worker is partitioning for.
    pub pending: Option<(usize, Partitioner)>,
    pub error: Option<String>,
    drawn: Option<(DrawKey, Arc<Mesh>)>,
}

impl Default for PartitionsView {
    fn default() -> Self {
        Self {
            wanted: 1,
            required: 1,
            method: Partitioner::Metis,
            show: true,
            render_in_parts: false,
            settings: ViewSettings::default(),
            parts: None,
            pending: None,
            error: None,
            drawn: None,
        }
    }
}

impl PartitionsView {
    /// The partition shown, when it is the one asked for.
    pub fn current(&self) -> Option<&Parts> {
        self.parts
            .as_deref()
            .filter(|p| self.wanted > 1 && p.count() == self.wanted && p.method == self.method)
    }

    /// What to ask the worker for now, if anything: the wanted partition when it is
    /// neither shown, nor being made, nor known to fail.
    pub fn next_request(&self) -> Option<(usize, Partitioner)> {
        let want = (self.wanted, self.method);
        (self.wanted > 1
            && self.pending.is_none()
            && self.error.is_none()
            && self.current().is_none())
        .then_some(want)
    }

    /// The partition frames are to be rendered in, if any: the one shown.
    pub fn render_in(&self) -> Option<PartsRef> {
        self.current()?;
        let parts = self
            .parts
            .clone()
            .filter(|_| self.render_in_parts || self.required > 1)?;
        Some(PartsRef(parts))
    }

    /// A mesh that renders in at least `parts` parts was opened: beyond one binding
    /// (`parts` > 1) it is partitioned at once, shown in the volume, not coloured; a
    /// mesh that fits after one that did not gets the panel's defaults back (the P and
    /// view the automatic split chose were not the user's).
    pub fn require(&mut self, parts: usize) {
        let was_split = self.required > 1;
        self.required = parts.max(1);
        if self.required > 1 {
            self.wanted = self.wanted.max(self.required);
            self.show = false;
        } else if was_split {
            let defaults = Self::default();
            self.wanted = defaults.wanted;
            self.show = defaults.show;
        }
    }

    /// Forgets the partition (another mesh was opened).
    pub fn clear(&mut self) {
        self.parts = None;
        self.pending = None;
        self.error = None;
        self.drawn = None;
    }

    /// The worker's answer to the pending request.
    pub fn answered(&mut self, result: Result<Arc<Parts>, String>) {
        self.pending = None;
        match result {
            Ok(parts) => {
                self.parts = Some(parts);
                self.error = None;
                self.drawn = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// The coloured parts to draw over the image in `rect`, if the view is on; made
    /// again only when something it depends on changed.
    pub fn mesh(
        &mut self,
        camera: &Camera,
        rect: Rect,
        pixels_per_point: f32,
    ) -> Option<Arc<Mesh>> {
        if !self.show {
            return None;
        }
        let surface = &self.current()?.surface;
        let key = DrawKey {
            camera: camera.clone(),
            rect,
            pixels_per_point,
            settings: self.settings,
        };
        if let Some((k, mesh)) = &self.drawn {
            if *k == key {
                return Some(mesh.clone());
            }
        }
        let mesh = Arc::new(project(
            surface,
            camera,
            rect,
            pixels_per_point,
            self.settings,
        ));
        self.drawn = Some((key, mesh.clone()));
        Some(mesh)
    }
}

/// The panel: P and the partitioner, the view's settings and each part's load.
pub fn panel(app: &mut crate::app::ViewerApp, ui: &mut egui::Ui) {
    let Some(tets) = app.scene.as_ref().map(|s| s.mesh.tets.len()) else {
        ui.label("no mesh");
        return;
    };
    // The frame on screen's steps per part, and the partition it was rendered in.
    let shown_steps = app.shown.as_ref().and_then(|s| {
        let f = &s.frame;
        Some((f.request.in_parts.clone()?, f.part_steps.clone()?))
    });
    let view = &mut app.partitions;
    let before = (view.wanted, view.method);
    let most = MAX_PARTS.min(tets.max(1)).max(view.required);
    if view.required > 1 {
        ui.label(format!(
            "the mesh does not fit one storage binding of this device: it renders in at \
             least {} parts (METIS by default), as `tetcast render` splits it",
            view.required
        ));
        ui.add(egui::Slider::new(&mut view.wanted, view.required..=most).text("parts"));
    } else {
        ui.add(egui::Slider::new(&mut view.wanted, 1..=most).text("parts (1: off)"));
    }
    egui::ComboBox::from_label("partitioner")
        .selected_text(view.method.name())
        .show_ui(ui, |ui| {
            for method in Partitioner::ALL {
                ui.selectable_value(&mut view.method, method, method.name());
            }
        });
    if (view.wanted, view.method) != before {
        // A new choice gets a new try, also after a failure.
        view.error = None;
    }
    if view.wanted <= 1 {
        ui.label("the mesh is one part: choose P > 1 to partition it as `tetcast render --partitions P` does");
        return;
    }
    if let Some(e) = &view.error {
        ui.colored_label(Color32::from_rgb(255, 110, 110), e);
    }
    if let Some((p, m)) = view.pending {
        ui.label(format!("partitioning into {p} parts by {m} …"));
    }
    ui.checkbox(
        &mut view.show,
        "colour the parts' exterior faces (Ma 1996, Colour Plate 1)",
    );
    ui.add_enabled(
        view.show,
        egui::Slider::new(&mut view.settings.explode, 0.0..=1.0).text("explode"),
    );
    ui.add_enabled(
        view.show,
        egui::Slider::new(&mut view.settings.opacity, 0.0..=1.0).text("opacity"),
    );
    let mut in_parts = view.render_in_parts || view.required > 1;
    ui.add_enabled(
        view.required <= 1,
        egui::Checkbox::new(&mut in_parts, "render in the parts (each part's tet steps)"),
    )
    .on_hover_text(
        "as tetcast render --partitions P: each part ray-cast into segments, all \
             composited by depth on the host; slower than the whole mesh",
    );
    if view.required <= 1 {
        view.render_in_parts = in_parts;
    }
    let Some(parts) = view.current() else { return };
    let steps = shown_steps
        .filter(|(k, steps)| std::ptr::eq(&*k.0, parts) && steps.len() == parts.count())
        .map(|(_, steps)| steps);
    ui.label(format!(
        "{} parts by {} in {:.2} s (partition cache: {})",
        parts.count(),
        parts.method,
        parts.seconds,
        parts.cache.name()
    ));
    let s = &parts.stats;
    let faces = parts.exterior_faces();
    let of = |v: &[usize]| imbalance(v.iter().map(|&n| n as f64));
    let mut line = format!(
        "imbalance 1 − mean/max (Ma's Eq. 2): tets {:.3}, exterior faces {:.3}",
        of(&s.elements.per_part),
        of(&faces)
    );
    if let Some(steps) = &steps {
        let steps = imbalance(steps.iter().map(|&n| n as f64));
        line += &format!(", tet steps {steps:.3} (the frame on screen)");
    }
    ui.label(line);
    // Scrolled sideways rather than widening the panel (and shrinking the image).
    egui::ScrollArea::horizontal()
        .id_salt("parts table")
        .show(ui, |ui| parts_table(ui, parts, &faces, steps.as_deref()));
}

/// One row per part: its colour, tets, exterior and cut faces, volume and tet steps.
fn parts_table(ui: &mut egui::Ui, parts: &Parts, faces: &[usize], steps: Option<&[u64]>) {
    let s = &parts.stats;
    egui::Grid::new("parts")
        .num_columns(6)
        .striped(true)
        .show(ui, |ui| {
            ui.label("part");
            ui.label("tets");
            ui.label("faces").on_hover_text(
                "exterior faces: on the mesh's boundary or cut towards another part, \
                 what the part's visible-face pass tests each frame",
            );
            ui.label("tet steps")
                .on_hover_text("in the frame on screen, with \"render in the parts\" on");
            ui.label("cut")
                .on_hover_text("of its faces, those cut towards another part");
            ui.label("vol %");
            ui.end_row();
            for (p, faces) in faces.iter().enumerate() {
                ui.horizontal(|ui| {
                    let (rect, _) =
                        ui.allocate_exact_size(egui::vec2(12.0, 12.0), egui::Sense::hover());
                    ui.painter().rect_filled(rect, 2.0, part_colour(p));
                    ui.label(p.to_string());
                });
                ui.label(s.elements.per_part[p].to_string());
                ui.label(faces.to_string());
                ui.label(
                    steps
                        .and_then(|v| v.get(p))
                        .map_or("–".into(), u64::to_string),
                );
                ui.label(s.cut_faces.per_part[p].to_string());
                ui.label(format!("{:.1}", 100.0 * s.volume.fraction[p]));
                ui.end_row();
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mesh_that_fits_after_one_that_did_not_gets_the_defaults_back() {
        let mut view = PartitionsView::default();
        view.require(3);
        assert_eq!((view.required, view.wanted, view.show), (3, 3, false));
        view.require(1);
        assert_eq!((view.required, view.wanted, view.show), (1, 1, true));
        assert!(view.next_request().is_none(), "no partition asked for");
        // The user's own P stays when nothing was split.
        view.wanted = 4;
        view.require(1);
        assert_eq!(view.wanted, 4);
    }

    #[test]
    fn part_colours_are_distinct_and_not_black() {
        let colours: Vec<Color32> = (0..MAX_PARTS).map(part_colour).collect();
        for (i, a) in colours.iter().enumerate() {
            assert!(a.r().max(a.g()).max(a.b()) > 100, "part {i}: {a:?}");
            for (j, b) in colours.iter().enumerate().skip(i + 1) {
                let d = (a.r() as i32 - b.r() as i32).abs()
                    + (a.g() as i32 - b.g() as i32).abs()
                    + (a.b() as i32 - b.b() as i32).abs();
                assert!(d > 12, "parts {i} and {j}: {a:?} {b:?}");
            }
        }
    }

    #[test]
    fn a_box_seen_along_x_shows_its_x_side_and_the_parts_keep_their_faces() {
        use tetcast::mesh::generate::{generate, GridParams, MeshKind};
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [4, 4, 4])).expect("grid");
        let topology = Topology::build(&mesh);
        let parts = Parts::build("grid".into(), &mesh, &topology, 2, Partitioner::Rcb, None)
            .expect("two parts");
        let counts = parts.surface.triangles_per_part(2);
        assert_eq!(counts, parts.exterior_faces());
        assert!(parts.stats.total_cut_faces > 0);
        // Seen from +X, orthographic: of the boundary only the x = 1 side faces the eye,
        // 4 × 4 cells of 2 triangles; cut faces facing +X lie behind it.
        let (lo, hi) = mesh.bounds();
        let camera = crate::camera_control::framed(lo, hi, 0.0, 0.0, true);
        let rect = Rect::from_min_size(Pos2::new(10.0, 20.0), egui::vec2(400.0, 400.0));
        let drawn = project(&parts.surface, &camera, rect, 1.0, ViewSettings::default());
        let fills = |part: usize| {
            let colour = part_colour(part);
            drawn.vertices.iter().filter(|v| v.color == colour).count() / 3
        };
        let cut_towards_x: usize = parts.stats.cut_faces.total / 2;
        let front = fills(0) + fills(1);
        assert!(front >= 32, "{front} faces towards the eye");
        assert!(front <= 32 + cut_towards_x, "{front} faces towards the eye");
        // Every vertex lands inside the view the camera frames.
        assert!(drawn
            .vertices
            .iter()
            .all(|v| rect.expand(1.0).contains(v.pos)));
    }

    #[test]
    fn an_inset_moves_each_edge_inwards_and_drops_slivers() {
        let t = [
            Pos2::new(0.0, 0.0),
            Pos2::new(10.0, 0.0),
            Pos2::new(0.0, 10.0),
        ];
        let inner = inset(t, 1.0).expect("room inside");
        // The edge on y = 0 moves to y = 1, the one on x = 0 to x = 1.
        assert!((inner[0].x - 1.0).abs() < 1e-4 && (inner[0].y - 1.0).abs() < 1e-4);
        assert!((inner[1].y - 1.0).abs() < 1e-4);
        let sliver = [
            Pos2::new(0.0, 0.0),
            Pos2::new(10.0, 0.0),
            Pos2::new(5.0, 0.5),
        ];
        assert_eq!(inset(sliver, 1.0), None);
        assert_eq!(inset([Pos2::ZERO; 3], 1.0), None);
    }
}
