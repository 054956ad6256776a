//! The 3-D scene of a log: `/scene` (the surface, the reference and travelled paths, the
//! contact force), `/robot` (every link's visual geometry, frame-locked to `/tf`) and
//! `/joint_states`, all in Foxglove's published schemas (`docs/mcap-log.md`, "Scene").
//!
//! Geometry here is for display: the coordinates of the surface mesh and of the path line
//! strips are rounded to 1 µm ([`SCENE_ROUNDING`]) before they are written, which keeps a
//! 10 s run's scene small; the recorded values of the `/hfmc/*` channels are untouched.

use std::collections::HashMap;
use std::path::PathBuf;

use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use hfmc_core::spatial::Se3;
use hfmc_core::{Model, VisualGeometry};

use super::json::{write_f64, write_json_string, write_u64};
use crate::error::{Error, Result};
use crate::paths::Surface;

/// Topic of the scene (surface, paths, contact force).
pub const TOPIC_SCENE: &str = "/scene";
/// Topic of the robot's visual geometry.
pub const TOPIC_ROBOT: &str = "/robot";
/// Topic of the joint states.
pub const TOPIC_JOINT_STATES: &str = "/joint_states";

/// Smallest time between two `/scene` messages (s): the scene is decimated to 50 Hz.
pub const SCENE_PERIOD: f64 = 0.02;
/// Time between two `/scene` messages that repeat the static entities (surface, reference
/// path) (s). Between them, those entities stay in place (lifetime 0) and only the moving
/// ones (travelled path, force arrow) are sent.
pub const SCENE_KEYFRAME_PERIOD: f64 = 1.0;
/// Most points of a path line strip (the paths are decimated to at most this many).
pub const SCENE_PATH_POINTS: usize = 200;
/// Length of the force arrow per newton of contact force (m/N): 20 N is 0.2 m.
pub const FORCE_ARROW_SCALE: f64 = 0.01;
/// Resolution of the scene's written coordinates (m).
pub const SCENE_ROUNDING: f64 = 1e-6;
/// Grid cells along the longest side of the box an implicit surface is meshed in.
pub const MESH_CELLS: usize = 32;
/// Most mesh-file bytes embedded into `/robot` (32 MiB: the Panda's 10.6 MB of COLLADA
/// and the UR5's 6.7 MB fit; the `/robot` message compresses with its chunk). Meshes past
/// it are referenced by a `file://` URL instead (Foxglove's desktop app opens those, its
/// web app does not).
pub const MESH_EMBED_BUDGET: usize = 32 << 20;

/// What a log needs to draw a task's scene: the surface its paths run on and the tool.
#[derive(Clone)]
pub struct RunScene {
    /// The task's surface.
    pub surface: Surface,
    /// The task's tool frame (the contact point of the force arrow).
    pub tool_frame: String,
    /// The disc's rim radius for a disc contact (drawn on the tool frame), else `None`.
    pub tool_radius: Option<f64>,
}

impl std::fmt::Debug for RunScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunScene")
            .field("surface", &self.surface)
            .field("tool_frame", &self.tool_frame)
            .field("tool_radius", &self.tool_radius)
            .finish()
    }
}

impl PartialEq for RunScene {
    /// Same tool, and the same plane or sphere, or the very same implicit surface object.
    fn eq(&self, other: &Self) -> bool {
        let surface = match (&self.surface, &other.surface) {
            (
                Surface::Plane { point, normal },
                Surface::Plane {
                    point: p,
                    normal: n,
                },
            ) => point == p && normal == n,
            (
                Surface::Sphere { center, radius },
                Surface::Sphere {
                    center: c,
                    radius: r,
                },
            ) => center == c && radius == r,
            (Surface::Implicit(a), Surface::Implicit(b)) => std::sync::Arc::ptr_eq(a, b),
            _ => false,
        };
        surface && self.tool_frame == other.tool_frame && self.tool_radius == other.tool_radius
    }
}

/// The surface as drawn: a primitive, or a triangle mesh of an implicit surface around
/// the paths.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSurface {
    /// A sphere.
    Sphere {
        /// Centre (m).
        center: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// A square patch of a plane (drawn as a 1 mm thin box under the plane).
    Plane {
        /// Centre of the patch, on the plane (m).
        center: Vector3<f64>,
        /// Unit normal.
        normal: Vector3<f64>,
        /// Half the side of the patch (m).
        half_size: f64,
    },
    /// A finite piece of a cylinder.
    Cylinder {
        /// Centre of the piece, on the axis (m).
        center: Vector3<f64>,
        /// Unit axis.
        axis: Vector3<f64>,
        /// Radius (m).
        radius: f64,
        /// Length along the axis (m).
        length: f64,
    },
    /// A triangle mesh (marching tetrahedra on `ψ = 0`).
    Mesh {
        /// Vertices (m).
        vertices: Vec<[f64; 3]>,
        /// Triangles, counter-clockwise seen from the side `ψ > 0`.
        triangles: Vec<[u32; 3]>,
    },
}

/// The box `(lower, upper)` around `points`, grown by `max(0.05 m, 25 %` of its largest
/// side`)` on every side.
fn bounds(points: &[[f64; 3]]) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points.iter().filter(|p| p.iter().all(|x| x.is_finite())) {
        let p = Vector3::from(*p);
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    if lo.x.partial_cmp(&hi.x).is_none_or(|o| o.is_gt()) {
        return None;
    }
    let margin = (0.25 * (hi - lo).max()).max(0.05);
    Some((lo.add_scalar(-margin), hi.add_scalar(margin)))
}

fn parse_vec3(text: &str) -> Option<Vector3<f64>> {
    let v: Vec<f64> = text
        .trim_matches(|c| c == '[' || c == ']')
        .split(',')
        .map(|t| t.trim().parse().ok())
        .collect::<Option<_>>()?;
    (v.len() == 3).then(|| Vector3::new(v[0], v[1], v[2]))
}

impl SceneSurface {
    /// The drawing of `surface` around `points` (the paths, world frame): the sphere whole;
    /// a patch of the plane, or a piece of the cylinder (the ready-made implicit cylinder,
    /// recognised by its parameters), covering the points' box; any other implicit surface
    /// meshed in that box ([`MESH_CELLS`] cells along its longest side). `None` without a
    /// finite point.
    pub fn around(surface: &Surface, points: &[[f64; 3]]) -> Result<Option<Self>> {
        let Some((lo, hi)) = bounds(points) else {
            return Ok(None);
        };
        let mid = (lo + hi) * 0.5;
        let half = (hi - lo).max() * 0.5;
        Ok(Some(match surface {
            Surface::Sphere { center, radius } => Self::Sphere {
                center: *center,
                radius: *radius,
            },
            Surface::Plane { point, normal } => Self::Plane {
                center: mid - normal * normal.dot(&(mid - point)),
                normal: *normal,
                half_size: half,
            },
            Surface::Implicit(s) => {
                let params: HashMap<String, String> = s.parameters().into_iter().collect();
                let get = |k: &str| params.get(k).map(String::as_str);
                let cylinder = match (get("surface"), get("point"), get("axis"), get("radius")) {
                    (Some("cylinder"), Some(p), Some(a), Some(r)) => {
                        match (parse_vec3(p), parse_vec3(a), r.parse::<f64>().ok()) {
                            (Some(p), Some(a), Some(r)) if a.norm() > 0.0 => {
                                Some((p, a.normalize(), r))
                            }
                            _ => None,
                        }
                    }
                    _ => None,
                };
                let sphere = match (get("surface"), get("center"), get("radius")) {
                    (Some("sphere"), Some(c), Some(r)) => parse_vec3(c).zip(r.parse::<f64>().ok()),
                    _ => None,
                };
                if let Some((point, axis, radius)) = cylinder {
                    let along = axis.dot(&(mid - point));
                    Self::Cylinder {
                        center: point + axis * along,
                        axis,
                        radius,
                        length: 2.0 * half,
                    }
                } else if let Some((center, radius)) = sphere {
                    Self::Sphere { center, radius }
                } else {
                    let (vertices, triangles) =
                        marching_tetrahedra(|a| Ok(s.value(a)?), lo, hi, MESH_CELLS)?;
                    Self::Mesh {
                        vertices,
                        triangles,
                    }
                }
            }
        }))
    }
}

/// Vertices and triangles (indices into the vertices).
pub type TriangleMesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Triangles of `ψ = 0` in the box `[lo, hi]`: a grid of cubes (`cells` along the longest
/// side), each cut into six tetrahedra about its main diagonal, each tetrahedron cut
/// linearly. Vertices are shared along grid edges.
pub fn marching_tetrahedra(
    psi: impl Fn(&Vector3<f64>) -> Result<f64>,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    cells: usize,
) -> Result<TriangleMesh> {
    let side = (hi - lo).max();
    let h = side / cells.max(1) as f64;
    let dims = (hi - lo).map(|d| ((d / h).ceil() as usize).max(1));
    let (nx, ny, nz) = (dims.x + 1, dims.y + 1, dims.z + 1);
    let index = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
    let point = |i: usize, j: usize, k: usize| lo + Vector3::new(i as f64, j as f64, k as f64) * h;
    let mut values = vec![0.0; nx * ny * nz];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let v = psi(&point(i, j, k))?;
                if !v.is_finite() {
                    return Err(Error::Log {
                        path: String::new(),
                        reason: format!(
                            "the surface's value is {v} at {:?}: it cannot be meshed",
                            point(i, j, k).as_slice()
                        ),
                    });
                }
                values[index(i, j, k)] = v;
            }
        }
    }
    // the cube's corners (bit 0: +x, bit 1: +y, bit 2: +z) and its six tetrahedra about the
    // diagonal 0–7
    const TETS: [[usize; 4]; 6] = [
        [0, 1, 3, 7],
        [0, 3, 2, 7],
        [0, 2, 6, 7],
        [0, 6, 4, 7],
        [0, 4, 5, 7],
        [0, 5, 1, 7],
    ];
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut on_edge: HashMap<(usize, usize), u32> = HashMap::new();
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let corner = |c: usize| (i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                for tet in TETS {
                    let ids: [usize; 4] = tet.map(|c| {
                        let (a, b, cc) = corner(c);
                        index(a, b, cc)
                    });
                    let pts: [Vector3<f64>; 4] = tet.map(|c| {
                        let (a, b, cc) = corner(c);
                        point(a, b, cc)
                    });
                    let vals = ids.map(|g| values[g]);
                    let inside: Vec<usize> = (0..4).filter(|&q| vals[q] < 0.0).collect();
                    let outside: Vec<usize> = (0..4).filter(|&q| vals[q] >= 0.0).collect();
                    if inside.is_empty() || outside.is_empty() {
                        continue;
                    }
                    let mut cut = |a: usize, b: usize| -> u32 {
                        let key = (ids[a].min(ids[b]), ids[a].max(ids[b]));
                        *on_edge.entry(key).or_insert_with(|| {
                            let s = vals[a] / (vals[a] - vals[b]);
                            let p = pts[a] + (pts[b] - pts[a]) * s;
                            vertices.push([p.x, p.y, p.z]);
                            (vertices.len() - 1) as u32
                        })
                    };
                    let mut tris: Vec<[u32; 3]> = Vec::new();
                    match (inside.len(), outside.len()) {
                        (1, 3) => {
                            let a = inside[0];
                            tris.push([cut(a, outside[0]), cut(a, outside[1]), cut(a, outside[2])]);
                        }
                        (3, 1) => {
                            let b = outside[0];
                            tris.push([cut(inside[0], b), cut(inside[1], b), cut(inside[2], b)]);
                        }
                        _ => {
                            let (a, b, c, d) = (inside[0], inside[1], outside[0], outside[1]);
                            let (ac, ad, bc, bd) = (cut(a, c), cut(a, d), cut(b, c), cut(b, d));
                            tris.push([ac, ad, bd]);
                            tris.push([ac, bd, bc]);
                        }
                    }
                    // orient along the direction from the inside corners to the outside ones
                    let mean = |qs: &[usize]| {
                        qs.iter().map(|&q| pts[q]).sum::<Vector3<f64>>() / qs.len() as f64
                    };
                    let out_dir = mean(&outside) - mean(&inside);
                    for mut t in tris {
                        let v = t.map(|x| Vector3::from(vertices[x as usize]));
                        if (v[1] - v[0]).cross(&(v[2] - v[0])).dot(&out_dir) < 0.0 {
                            t.swap(1, 2);
                        }
                        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                            triangles.push(t);
                        }
                    }
                }
            }
        }
    }
    Ok((vertices, triangles))
}

// ---------------------------------------------------------------------------------------------
// JSON of Foxglove's scene types
// ---------------------------------------------------------------------------------------------

/// A JSON writer for the scene messages: numbers are written rounded (display geometry) or
/// exact; a non-finite number is refused, naming the topic and what it was.
struct Out<'b> {
    buf: &'b mut Vec<u8>,
    topic: &'static str,
}

impl Out<'_> {
    fn raw(&mut self, s: &str) {
        self.buf.extend_from_slice(s.as_bytes());
    }

    fn num(&mut self, what: &str, x: f64) -> Result<()> {
        write_f64(self.buf, x).map_err(|()| Error::LogNonFinite {
            topic: self.topic,
            field: what.to_string(),
            value: x,
        })
    }

    fn rounded(&mut self, what: &str, x: f64) -> Result<()> {
        let r = (x / SCENE_ROUNDING).round() * SCENE_ROUNDING;
        // -0.0 and 1e-6 steps print short: 0.412345
        self.num(what, if r == 0.0 { 0.0 } else { r })
    }

    fn time(&mut self, ns: u64) {
        self.raw("{\"sec\":");
        write_u64(self.buf, ns / 1_000_000_000);
        self.raw(",\"nsec\":");
        write_u64(self.buf, ns % 1_000_000_000);
        self.raw("}");
    }

    fn vec3(&mut self, what: &str, v: &Vector3<f64>, round: bool) -> Result<()> {
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            self.raw(if k == 0 { "{\"" } else { ",\"" });
            self.raw(name);
            self.raw("\":");
            if round {
                self.rounded(what, v[k])?;
            } else {
                self.num(what, v[k])?;
            }
        }
        self.raw("}");
        Ok(())
    }

    fn pose(&mut self, what: &str, x: &Se3) -> Result<()> {
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(x.rot));
        self.raw("{\"position\":");
        self.vec3(what, &x.trans, false)?;
        self.raw(",\"orientation\":{\"x\":");
        self.num(what, q.i)?;
        self.raw(",\"y\":");
        self.num(what, q.j)?;
        self.raw(",\"z\":");
        self.num(what, q.k)?;
        self.raw(",\"w\":");
        self.num(what, q.w)?;
        self.raw("}}");
        Ok(())
    }

    fn color(&mut self, c: [f64; 4]) -> Result<()> {
        for (k, name) in ["r", "g", "b", "a"].iter().enumerate() {
            self.raw(if k == 0 { "{\"" } else { ",\"" });
            self.raw(name);
            self.raw("\":");
            self.num("color", c[k])?;
        }
        self.raw("}");
        Ok(())
    }

    fn string(&mut self, s: &str) {
        write_json_string(self.buf, s);
    }
}

/// The primitives of one entity, written as JSON arrays (empty ones included: Foxglove's
/// schema requires every list).
#[derive(Default)]
struct Primitives {
    arrows: Vec<u8>,
    cubes: Vec<u8>,
    spheres: Vec<u8>,
    cylinders: Vec<u8>,
    lines: Vec<u8>,
    triangles: Vec<u8>,
    models: Vec<u8>,
}

fn push_item(list: &mut Vec<u8>) {
    if !list.is_empty() {
        list.push(b',');
    }
}

/// Writes one `foxglove.SceneEntity`.
fn entity(o: &mut Out<'_>, ns: u64, frame_id: &str, id: &str, frame_locked: bool, p: &Primitives) {
    o.raw("{\"timestamp\":");
    o.time(ns);
    o.raw(",\"frame_id\":");
    o.string(frame_id);
    o.raw(",\"id\":");
    o.string(id);
    o.raw(",\"lifetime\":{\"sec\":0,\"nsec\":0},\"frame_locked\":");
    o.raw(if frame_locked { "true" } else { "false" });
    o.raw(",\"metadata\":[]");
    for (name, list) in [
        ("arrows", &p.arrows),
        ("cubes", &p.cubes),
        ("spheres", &p.spheres),
        ("cylinders", &p.cylinders),
        ("lines", &p.lines),
        ("triangles", &p.triangles),
        ("texts", &Vec::new()),
        ("models", &p.models),
    ] {
        o.raw(",\"");
        o.raw(name);
        o.raw("\":[");
        o.buf.extend_from_slice(list);
        o.raw("]");
    }
    o.raw("}");
}

/// `pose, size, color` of a cube or sphere, `+ bottom_scale, top_scale` of a cylinder.
fn shape(
    list: &mut Vec<u8>,
    topic: &'static str,
    pose: &Se3,
    size: Vector3<f64>,
    color: [f64; 4],
    cylinder: bool,
) -> Result<()> {
    push_item(list);
    let mut o = Out { buf: list, topic };
    o.raw("{\"pose\":");
    o.pose("pose", pose)?;
    o.raw(",\"size\":");
    o.vec3("size", &size, false)?;
    if cylinder {
        o.raw(",\"bottom_scale\":1.0,\"top_scale\":1.0");
    }
    o.raw(",\"color\":");
    o.color(color)?;
    o.raw("}");
    Ok(())
}

/// A pose whose z axis is `dir` (unit), at `at`.
fn z_along(at: Vector3<f64>, dir: &Vector3<f64>) -> Se3 {
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), dir).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    Se3::new(*rot.to_rotation_matrix().matrix(), at)
}

fn line_strip(
    list: &mut Vec<u8>,
    topic: &'static str,
    points: impl Iterator<Item = Vector3<f64>>,
    thickness: f64,
    color: [f64; 4],
) -> Result<()> {
    push_item(list);
    let mut o = Out { buf: list, topic };
    o.raw("{\"type\":0,\"pose\":");
    o.pose("pose", &Se3::identity())?;
    o.raw(",\"thickness\":");
    o.num("thickness", thickness)?;
    o.raw(",\"scale_invariant\":false,\"points\":[");
    for (k, p) in points.enumerate() {
        if k > 0 {
            o.raw(",");
        }
        o.vec3("points", &p, true)?;
    }
    o.raw("],\"color\":");
    o.color(color)?;
    o.raw(",\"colors\":[],\"indices\":[]}");
    Ok(())
}

const SURFACE_COLOR: [f64; 4] = [0.62, 0.68, 0.74, 0.55];
const REFERENCE_COLOR: [f64; 4] = [0.15, 0.45, 0.95, 1.0];
const TRAVELLED_COLOR: [f64; 4] = [1.0, 0.55, 0.05, 1.0];
const FORCE_COLOR: [f64; 4] = [0.9, 0.1, 0.1, 1.0];
const LINK_COLOR: [f64; 4] = [0.7, 0.7, 0.72, 1.0];
const TOOL_COLOR: [f64; 4] = [0.2, 0.2, 0.25, 1.0];

fn surface_primitives(p: &mut Primitives, s: &SceneSurface) -> Result<()> {
    let t = TOPIC_SCENE;
    match s {
        SceneSurface::Sphere { center, radius } => shape(
            &mut p.spheres,
            t,
            &Se3::new(nalgebra::Matrix3::identity(), *center),
            Vector3::repeat(2.0 * radius),
            SURFACE_COLOR,
            false,
        ),
        SceneSurface::Plane {
            center,
            normal,
            half_size,
        } => {
            // a 1 mm slab whose top face is the plane
            let thick = 1e-3;
            shape(
                &mut p.cubes,
                t,
                &z_along(center - normal * (thick / 2.0), normal),
                Vector3::new(2.0 * half_size, 2.0 * half_size, thick),
                SURFACE_COLOR,
                false,
            )
        }
        SceneSurface::Cylinder {
            center,
            axis,
            radius,
            length,
        } => shape(
            &mut p.cylinders,
            t,
            &z_along(*center, axis),
            Vector3::new(2.0 * radius, 2.0 * radius, *length),
            SURFACE_COLOR,
            true,
        ),
        SceneSurface::Mesh {
            vertices,
            triangles,
        } => {
            push_item(&mut p.triangles);
            let mut o = Out {
                buf: &mut p.triangles,
                topic: t,
            };
            o.raw("{\"pose\":");
            o.pose("pose", &Se3::identity())?;
            o.raw(",\"points\":[");
            for (k, v) in vertices.iter().enumerate() {
                if k > 0 {
                    o.raw(",");
                }
                o.vec3("points", &Vector3::from(*v), true)?;
            }
            o.raw("],\"color\":");
            o.color(SURFACE_COLOR)?;
            o.raw(",\"colors\":[],\"indices\":[");
            for (k, tri) in triangles.iter().enumerate() {
                for (c, idx) in tri.iter().enumerate() {
                    if k + c > 0 {
                        o.raw(",");
                    }
                    write_u64(o.buf, u64::from(*idx));
                }
            }
            o.raw("]}");
            Ok(())
        }
    }
}

/// Indices `0, s, 2s, …` up to `last` (inclusive, always included), at most
/// [`SCENE_PATH_POINTS`] of them.
fn decimated(last: usize, total: usize) -> impl Iterator<Item = usize> {
    let stride = total.div_ceil(SCENE_PATH_POINTS - 1).max(1);
    (0..=last)
        .step_by(stride)
        .chain((!last.is_multiple_of(stride)).then_some(last))
}

/// What `/scene` shows at one sample.
pub(crate) struct SceneFrame<'a> {
    /// Reference positions (k rows of 3).
    pub reference: &'a [[f64; 3]],
    /// Travelled positions (k rows of 3); the sample is the row `index`.
    pub travelled: &'a [[f64; 3]],
    /// The sample's index.
    pub index: usize,
    /// The contact point (world, m) and the contact force (world, N).
    pub force: Option<(Vector3<f64>, Vector3<f64>)>,
    /// Whether to (re)send the static entities (surface, reference path).
    pub keyframe: bool,
}

/// Writes one `foxglove.SceneUpdate` of `/scene` into `buf`.
pub(crate) fn write_scene(
    buf: &mut Vec<u8>,
    ns: u64,
    surface: Option<&SceneSurface>,
    f: &SceneFrame<'_>,
) -> Result<()> {
    let t = TOPIC_SCENE;
    buf.clear();
    let mut entities: Vec<(&str, Primitives)> = Vec::new();
    if f.keyframe {
        if let Some(s) = surface {
            let mut p = Primitives::default();
            surface_primitives(&mut p, s)?;
            entities.push(("surface", p));
        }
        let mut p = Primitives::default();
        let k = f.reference.len();
        if k > 0 {
            line_strip(
                &mut p.lines,
                t,
                decimated(k - 1, k).map(|i| Vector3::from(f.reference[i])),
                0.004,
                REFERENCE_COLOR,
            )?;
        }
        entities.push(("reference_path", p));
    }
    let mut p = Primitives::default();
    let k = f.travelled.len();
    line_strip(
        &mut p.lines,
        t,
        decimated(f.index, k).map(|i| Vector3::from(f.travelled[i])),
        0.004,
        TRAVELLED_COLOR,
    )?;
    entities.push(("travelled_path", p));
    let mut p = Primitives::default();
    if let Some((at, force)) = f.force {
        let n = force.norm();
        if n > 1e-9 {
            let length = n * FORCE_ARROW_SCALE;
            // an arrow points along its pose's +x
            let rot = UnitQuaternion::rotation_between(&Vector3::x(), &(force / n)).unwrap_or_else(
                || UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
            );
            let pose = Se3::new(*rot.to_rotation_matrix().matrix(), at);
            push_item(&mut p.arrows);
            let mut o = Out {
                buf: &mut p.arrows,
                topic: t,
            };
            o.raw("{\"pose\":");
            o.pose("contact force arrow pose", &pose)?;
            let head = (0.25 * length).min(0.04);
            o.raw(",\"shaft_length\":");
            o.num("shaft_length", length - head)?;
            o.raw(",\"shaft_diameter\":0.008,\"head_length\":");
            o.num("head_length", head)?;
            o.raw(",\"head_diameter\":0.02,\"color\":");
            o.color(FORCE_COLOR)?;
            o.raw("}");
        }
    }
    entities.push(("contact_force", p));
    let mut o = Out { buf, topic: t };
    o.raw("{\"deletions\":[],\"entities\":[");
    for (k, (id, p)) in entities.iter().enumerate() {
        if k > 0 {
            o.raw(",");
        }
        entity(&mut o, ns, "world", id, false, p);
    }
    o.raw("]}");
    Ok(())
}

/// The media type Foxglove reads a mesh file as, from its extension.
pub fn mesh_media_type(path: &std::path::Path) -> Option<&'static str> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    Some(match ext.as_str() {
        "stl" => "model/stl",
        "dae" => "model/vnd.collada+xml",
        "glb" => "model/gltf-binary",
        "gltf" => "model/gltf+json",
        "obj" => "model/obj",
        _ => return None,
    })
}

fn base64(bytes: &[u8], out: &mut Vec<u8>) {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(T[(n >> 18) as usize & 63]);
        out.push(T[(n >> 12) as usize & 63]);
        out.push(if c.len() > 1 {
            T[(n >> 6) as usize & 63]
        } else {
            b'='
        });
        out.push(if c.len() > 2 {
            T[n as usize & 63]
        } else {
            b'='
        });
    }
}

/// The `/tf` frame a body's geometry is locked to (its link frame), `"world"` for the base;
/// `None` if the body has no frame of its own in `/tf`.
fn body_frame(model: &Model, body: Option<usize>) -> Option<String> {
    match body {
        None => Some("world".to_string()),
        Some(b) => {
            let name = &model.joints()[b].body_name;
            model
                .frames()
                .iter()
                .any(|f| &f.name == name)
                .then(|| name.clone())
        }
    }
}

/// Writes the one `foxglove.SceneUpdate` of `/robot`: every visual of `model` as a
/// primitive in its body's link frame, `frame_locked` to the `/tf` frames. Without any
/// visual, each body is drawn as a stick figure (a sphere at each joint, a cylinder to each
/// child joint and frame). The disc of a disc tool is drawn on the tool frame. Mesh files
/// are embedded (`data`, base64) up to [`MESH_EMBED_BUDGET`] bytes, then referenced by URL.
pub(crate) fn write_robot(
    buf: &mut Vec<u8>,
    ns: u64,
    model: &Model,
    tool: Option<(&str, f64)>,
) -> Result<()> {
    let t = TOPIC_ROBOT;
    let mut by_frame: Vec<(String, Primitives)> = Vec::new();
    let mut slot = |frame: String, by_frame: &mut Vec<(String, Primitives)>| -> usize {
        match by_frame.iter().position(|(f, _)| *f == frame) {
            Some(i) => i,
            None => {
                by_frame.push((frame, Primitives::default()));
                by_frame.len() - 1
            }
        }
    };
    let mut embedded = 0usize;
    for v in model.visuals() {
        let Some(frame) = body_frame(model, v.body) else {
            continue;
        };
        let i = slot(frame, &mut by_frame);
        let p = &mut by_frame[i].1;
        let color = v.color.unwrap_or(LINK_COLOR);
        let x = &v.body_from_visual;
        match &v.geometry {
            VisualGeometry::Box { size } => {
                shape(&mut p.cubes, t, x, Vector3::from(*size), color, false)?
            }
            VisualGeometry::Sphere { radius } => shape(
                &mut p.spheres,
                t,
                x,
                Vector3::repeat(2.0 * radius),
                color,
                false,
            )?,
            VisualGeometry::Cylinder { radius, length } => shape(
                &mut p.cylinders,
                t,
                x,
                Vector3::new(2.0 * radius, 2.0 * radius, *length),
                color,
                true,
            )?,
            VisualGeometry::Mesh {
                filename,
                path,
                scale,
            } => {
                let Some(path) = path else { continue };
                let Some(media) = mesh_media_type(path) else {
                    continue;
                };
                let bytes = if embedded < MESH_EMBED_BUDGET {
                    std::fs::read(path).ok()
                } else {
                    None
                };
                let bytes = bytes.filter(|b| embedded + b.len() <= MESH_EMBED_BUDGET);
                push_item(&mut p.models);
                let mut o = Out {
                    buf: &mut p.models,
                    topic: t,
                };
                o.raw("{\"pose\":");
                o.pose(filename, x)?;
                o.raw(",\"scale\":");
                o.vec3("scale", &Vector3::from(*scale), false)?;
                o.raw(",\"color\":");
                o.color(color)?;
                // a URDF colour overrides the mesh's own; without one the mesh keeps its own
                o.raw(",\"override_color\":");
                o.raw(if v.color.is_some() { "true" } else { "false" });
                o.raw(",\"url\":");
                match &bytes {
                    Some(_) => o.string(""),
                    None => o.string(&file_url(path)),
                }
                o.raw(",\"media_type\":");
                o.string(media);
                o.raw(",\"data\":\"");
                if let Some(b) = &bytes {
                    embedded += b.len();
                    base64(b, o.buf);
                }
                o.raw("\"}");
            }
        }
    }
    if model.visuals().is_empty() {
        stick_figure(model, &mut by_frame, &mut slot)?;
    }
    if let Some((frame, radius)) = tool
        && model.frames().iter().any(|f| f.name == frame)
    {
        let i = slot(frame.to_string(), &mut by_frame);
        // a 5 mm disc whose face is the tool frame's xy plane, on the +z side (the tool's
        // z axis leaves the surface along its normal)
        let thick = 5e-3;
        shape(
            &mut by_frame[i].1.cylinders,
            t,
            &Se3::new(
                nalgebra::Matrix3::identity(),
                Vector3::new(0.0, 0.0, thick / 2.0),
            ),
            Vector3::new(2.0 * radius, 2.0 * radius, thick),
            TOOL_COLOR,
            true,
        )?;
    }
    buf.clear();
    let mut o = Out { buf, topic: t };
    o.raw("{\"deletions\":[],\"entities\":[");
    for (k, (frame, p)) in by_frame.iter().enumerate() {
        if k > 0 {
            o.raw(",");
        }
        entity(&mut o, ns, frame, &format!("link/{frame}"), true, p);
    }
    o.raw("]}");
    Ok(())
}

fn file_url(path: &std::path::Path) -> String {
    let abs: PathBuf = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    format!("file://{}", abs.display())
}

/// A sphere at each body's joint and a cylinder from it to each child joint and to each
/// frame placed on the body.
fn stick_figure(
    model: &Model,
    by_frame: &mut Vec<(String, Primitives)>,
    slot: &mut impl FnMut(String, &mut Vec<(String, Primitives)>) -> usize,
) -> Result<()> {
    let t = TOPIC_ROBOT;
    const RADIUS: f64 = 0.025;
    let joints = model.joints();
    for b in 0..joints.len() {
        let Some(frame) = body_frame(model, Some(b)) else {
            continue;
        };
        let i = slot(frame, by_frame);
        let p = &mut by_frame[i].1;
        shape(
            &mut p.spheres,
            t,
            &Se3::identity(),
            Vector3::repeat(2.2 * RADIUS),
            LINK_COLOR,
            false,
        )?;
        let ends = joints
            .iter()
            .filter(|j| j.parent == Some(b))
            .map(|j| j.parent_from_joint.trans)
            .chain(
                model
                    .frames()
                    .iter()
                    .filter(|f| f.body == Some(b) && f.name != joints[b].body_name)
                    .map(|f| f.body_from_frame.trans),
            );
        for end in ends {
            let len = end.norm();
            if len > 1e-6 {
                shape(
                    &mut p.cylinders,
                    t,
                    &z_along(end * 0.5, &(end / len)),
                    Vector3::new(2.0 * RADIUS, 2.0 * RADIUS, len),
                    LINK_COLOR,
                    true,
                )?;
            }
        }
    }
    Ok(())
}

/// Writes one `foxglove.JointStates` of `/joint_states`.
pub(crate) fn write_joint_states(
    buf: &mut Vec<u8>,
    ns: u64,
    names: &[String],
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<()> {
    buf.clear();
    let mut o = Out {
        buf,
        topic: TOPIC_JOINT_STATES,
    };
    o.raw("{\"timestamp\":");
    o.time(ns);
    o.raw(",\"joints\":[");
    for (i, name) in names.iter().enumerate() {
        if i > 0 {
            o.raw(",");
        }
        o.raw("{\"name\":");
        o.string(name);
        o.raw(",\"position\":");
        o.num(&format!("joints[{i}].position"), q[i])?;
        o.raw(",\"velocity\":");
        o.num(&format!("joints[{i}].velocity"), qd[i])?;
        o.raw(",\"effort\":");
        o.num(&format!("joints[{i}].effort"), tau[i])?;
        o.raw("}");
    }
    o.raw("]}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648() {
        for (raw, enc) in [
            (&b""[..], ""),
            (b"f", "Zg=="),
            (b"fo", "Zm8="),
            (b"foo", "Zm9v"),
            (b"foob", "Zm9vYg=="),
            (b"fooba", "Zm9vYmE="),
            (b"foobar", "Zm9vYmFy"),
        ] {
            let mut out = Vec::new();
            base64(raw, &mut out);
            assert_eq!(String::from_utf8(out).unwrap(), enc);
        }
    }

    #[test]
    fn decimation_keeps_ends_and_bounds_the_count() {
        let all: Vec<usize> = decimated(9999, 10000).collect();
        assert_eq!(all[0], 0);
        assert_eq!(*all.last().unwrap(), 9999);
        assert!(all.len() <= SCENE_PATH_POINTS, "{}", all.len());
        let few: Vec<usize> = decimated(3, 4).collect();
        assert_eq!(few, [0, 1, 2, 3]);
    }

    #[test]
    fn sphere_mesh_lies_on_the_sphere() {
        // ψ = |a| − 0.3 meshed in a box: every vertex is the linear cut of a grid edge (at
        // most the cube's diagonal, L = √3 h, h = 0.8/32 = 0.025 m), and the linear
        // interpolation of |a| − r along a chord of length L is off by at most L²/(8r) =
        // 3h²/(8r) ≈ 7.8e-4 m.
        let (v, t) = marching_tetrahedra(
            |a| Ok(a.norm() - 0.3),
            Vector3::repeat(-0.4),
            Vector3::repeat(0.4),
            32,
        )
        .unwrap();
        assert!(t.len() > 1000, "{} triangles", t.len());
        for p in &v {
            let r = Vector3::from(*p).norm();
            assert!(
                (r - 0.3).abs() < 3.0 * 0.025f64.powi(2) / (8.0 * 0.3),
                "{r}"
            );
        }
        // outward orientation: each triangle's normal points away from the centre
        for tri in &t {
            let [a, b, c] = tri.map(|i| Vector3::from(v[i as usize]));
            assert!((b - a).cross(&(c - a)).dot(&(a + b + c)) > 0.0);
        }
        // closed surface: every edge is shared by exactly two triangles
        let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
        for tri in &t {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2));
    }
}
