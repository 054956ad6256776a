//! Loading a [`Model`] from a URDF description.
//!
//! ```
//! use hfmc_core::urdf::{from_urdf_str, UrdfOptions};
//! let xml = r#"<robot name="pendulum">
//!   <link name="base"/>
//!   <link name="bob">
//!     <inertial><origin xyz="0 0 -1"/><mass value="2"/>
//!       <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
//!   </link>
//!   <joint name="swing" type="continuous">
//!     <parent link="base"/><child link="bob"/><axis xyz="0 1 0"/>
//!   </joint>
//! </robot>"#;
//! let model = from_urdf_str(xml, &UrdfOptions::default()).unwrap();
//! assert_eq!(model.dof(), 1);
//! assert_eq!(model.frame_names(), ["base", "bob"]);
//! ```
//!
//! # How a URDF becomes a [`Model`]
//!
//! - The root link (the one link that is no joint's child) is the fixed base: its inertia,
//!   and that of every link fixed to it, is dropped.
//! - `revolute` → [`JointKind::Revolute`], `continuous` → [`JointKind::Continuous`] (one
//!   angle coordinate), `prismatic` → [`JointKind::Prismatic`]; `fixed` joints (and joints
//!   named in [`UrdfOptions::lock_joints`]) are merged: the child link's inertia is combined
//!   into the parent body's. `floating`, `planar` and any other type are refused
//!   ([`Error::UnsupportedJoint`]).
//! - A link's frame is its parent joint's frame. A missing `<axis>` means `(1, 0, 0)`, in the
//!   joint frame; axes are normalised.
//! - `<inertial>`: `origin` places the inertial frame in the link frame, and `ixx … izz` are
//!   about the centre of mass in the inertial frame's axes, so the link's inertia is
//!   `Inertia { mass, com: xyz, inertia: R I Rᵀ }` with `R` from `rpy`. A link without
//!   `<inertial>` has no mass and no inertia.
//! - Bodies are numbered depth-first from the root, a link's children in the order their
//!   joints appear in the file. Every link becomes a [`crate::model::Frame`] named after it,
//!   in the same depth-first order (the root first, on the base at the identity).
//! - Joint friction: `<dynamics damping friction>` becomes the joint's
//!   [`JointDynamics`] ([`Model::joint_dynamics`]; absent attributes and joints without the
//!   element: 0). Both are checked as the other numbers, and a negative value is
//!   [`Error::InvalidParameter`] naming the joint.
//! - Limits: a `revolute` or `prismatic` joint with a `<limit>` element gets
//!   [`JointLimits`] (for URDF ≥ 1.2 an omitted bound is ±∞, as urdf-rs reads it); one
//!   without, and every `continuous` joint, has `limits: None`.
//!
//! # Strictness
//!
//! urdf-rs accepts `NaN` and `inf` as numbers and silently drops tokens it cannot parse
//! inside a number list (`xyz="1 abc 2 3"` reads as `(1, 2, 3)`). Before urdf-rs sees the
//! text, this loader parses the raw XML itself and checks every number it uses (joint origin
//! `xyz`/`rpy`/`quat_xyzw`, axis `xyz`, limit `lower`/`upper`/`effort`/`velocity`, mimic
//! `multiplier`/`offset`, inertial origin, mass `value`, inertia `ixx … izz`): each must be
//! a list of exactly the expected count of numbers ([`Error::InvalidNumber`]), all finite
//! ([`Error::NonFiniteModel`]). It also refuses duplicate link or joint names
//! ([`Error::DuplicateName`]), which urdf-rs accepts. Then the tree is checked: missing
//! links ([`Error::MissingLink`]), a link that is the child of several joints or a cycle
//! ([`Error::ClosedLoop`]), several roots ([`Error::MultipleRoots`]), no root
//! ([`Error::NoRoot`]), zero axes ([`Error::ZeroAxis`]), unphysical inertias
//! ([`Error::NegativeMass`], [`Error::InvalidInertia`], checked for every link whose
//! inertia enters the model: that of the root and of links fixed to it is dropped unseen;
//! see [Inertias](#inertias)), and a moving subtree without mass
//! ([`Error::MasslessSubtree`]). No input makes the loader panic or overflow its stack
//! (see [Limits](#limits)).
//!
//! # Limits
//!
//! Any document, however deep, long or odd, gives a model or an error. Before any parser
//! runs, the text is measured against [`UrdfOptions::limits`] ([`UrdfLimits`]), and a
//! document beyond one is [`Error::UrdfTooLarge`] naming the limit, the limit and the
//! document's value:
//!
//! | limit | default | what it counts |
//! |---|---|---|
//! | [`max_bytes`](UrdfLimits::max_bytes) | 32 MiB | bytes of text |
//! | [`max_depth`](UrdfLimits::max_depth) | 64 | element nesting (`<robot>` is 1) |
//! | [`max_elements`](UrdfLimits::max_elements) | 1 000 000 | elements |
//! | [`max_attributes`](UrdfLimits::max_attributes) | 256 | attributes on one element |
//! | [`max_dof`](UrdfLimits::max_dof) | 1000 | moving, unlocked joints of the model |
//!
//! Depth, elements and attributes come from one lexical scan of the text (a loop: no
//! recursion, no allocation) that skips comments, CDATA, processing instructions,
//! declarations and quoted values. The strict pre-pass then parses with roxmltree (which
//! keeps its tree in flat arrays and does not recurse) under a node limit of
//! `4 · max_elements + 16`, which caps what entity references in a `<!DOCTYPE>` expand to
//! (also [`Error::UrdfTooLarge`]). urdf-rs, whose XML parser and serde deserialiser recurse
//! once per level, never reads the user's text: it reads a copy written from roxmltree's
//! tree holding `<robot>` and its `<link>`, `<joint>` and `<material>` elements three levels
//! down (all urdf-rs reads), so its recursion is at most five deep whatever the input, and
//! both parsers read the same document. The degrees of freedom are counted before the
//! model's `n`-sized tables are built. Every walk over the tree (here, in [`ModelBuilder`]
//! and in the algorithms) is a loop over the flat arrays, so a model within the limits —
//! e.g. 10⁵ links fixed in a chain — loads and runs on a small stack.
//!
//! # Inertias
//!
//! Every real body's principal moments obey the triangle inequality (`I₁ ≤ I₂ + I₃`), but
//! CAD exports and vendor packages often carry inertias that break it while positive
//! definite (example-robot-data's Allegro hand, `link_3.0`); Pinocchio loads them. With
//! [`InertiaCheck::Warn`] (the default, [`UrdfOptions::inertia`]) such an inertia is loaded
//! as written and named in [`Model::warnings`] (`"link 'link_3.0': principal moments …
//! break the triangle inequality; …"`, one entry per link, in the bodies' depth-first
//! order); with [`InertiaCheck::Strict`] it is [`Error::InvalidInertia`]. An inertia that
//! is not finite, has a negative mass or is not positive semidefinite is refused in both
//! modes. The tolerances are those of [`crate::model::check_inertia_with`].
//!
//! # Mimic joints
//!
//! With [`MimicPolicy::Independent`] (the default, as Pinocchio does) every mimic joint keeps
//! its own coordinate and the coupling is listed by [`Model::ignored_mimics`]. Only
//! couplings between two joints that are coordinates of the model are listed: a locked (or
//! fixed) mimic joint is no coupling any more, and a coupling whose mimicked joint is locked
//! or fixed is dropped (its mimic joint stays an independent coordinate). With
//! [`MimicPolicy::Error`] every joint that carries a `<mimic>` and is a coordinate of the
//! model is refused ([`Error::MimicRefused`]), whatever its mimicked joint; lock it to load
//! the robot. A `<mimic>` naming a joint the URDF does not have is
//! [`Error::UnknownJoint`] under either policy.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
pub use crate::model::InertiaCheck;
use crate::model::{
    Joint, JointDynamics, JointKind, JointLimits, MimicCoupling, Model, ModelBuilder, Visual,
    VisualGeometry, check_inertia_with, merge_fixed_inertia,
};
use crate::spatial::{Inertia, Se3, axis_angle};

/// What to do with URDF `<mimic>` joints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MimicPolicy {
    /// Each mimic joint keeps its own coordinate; the coupling is recorded and reported by
    /// [`Model::ignored_mimics`] (Pinocchio's behaviour).
    #[default]
    Independent,
    /// Refuse any mimic joint that is a coordinate of the model ([`Error::MimicRefused`]).
    Error,
}

/// Options of [`from_urdf_str`] and [`from_urdf_file`].
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfOptions {
    /// Gravity in the world (root link) frame. Default `(0, 0, −9.81)`.
    pub gravity: Vector3<f64>,
    /// How mimic joints are treated. Default [`MimicPolicy::Independent`].
    pub mimic: MimicPolicy,
    /// Joints to lock, each at the given position: the joint becomes a fixed joint whose
    /// placement is evaluated at that position (a rotation about the axis by `q` for revolute
    /// and continuous joints, a translation along the axis by `q` for prismatic ones).
    /// Naming a fixed joint is allowed and changes nothing; a name that is no joint of the
    /// URDF is [`Error::UnknownJoint`]; a name given twice or a non-finite position is
    /// [`Error::InvalidOption`]. The position is not checked against the joint's limits.
    /// Default: none.
    pub lock_joints: Vec<(String, f64)>,
    /// What to do with a positive semidefinite inertia that breaks the triangle inequality
    /// (see [`InertiaCheck`]). Default [`InertiaCheck::Warn`]: load it as written and name
    /// the link in [`Model::warnings`].
    pub inertia: InertiaCheck,
    /// Size limits of the document and of the model. Default [`UrdfLimits::default`].
    pub limits: UrdfLimits,
    /// Where `package://PKG/REST` mesh files are looked for: for each directory `D`, first
    /// `D/PKG/REST`, then `D/REST` (`D` is the package itself). After these, the loader
    /// looks for an ancestor directory named `PKG` of the URDF file ([`from_urdf_file`]).
    /// A relative filename is resolved against the URDF file's directory, `file://` paths
    /// as written. A mesh that is not found keeps `path: None` (see
    /// [`VisualGeometry::Mesh`]). Default: none.
    pub package_dirs: Vec<std::path::PathBuf>,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        Self {
            gravity: Vector3::new(0.0, 0.0, -9.81),
            mimic: MimicPolicy::Independent,
            lock_joints: Vec::new(),
            inertia: InertiaCheck::Warn,
            limits: UrdfLimits::default(),
            package_dirs: Vec::new(),
        }
    }
}

/// Size limits of [`from_urdf_str`] and [`from_urdf_file`]: a document beyond one is refused
/// with [`Error::UrdfTooLarge`] naming the limit, before any code whose stack or memory
/// grows with that size runs. See [Limits](self#limits) in the module docs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UrdfLimits {
    /// Largest document, in bytes of UTF-8 text. Default 32 MiB (33 554 432): real URDFs,
    /// xacro-expanded ones included, are below a few MB.
    pub max_bytes: usize,
    /// Deepest element nesting (`<robot>` is depth 1, `<link>` 2, `<visual>` 3, …).
    /// Default 64: the URDF format needs 5 (`robot/link/visual/geometry/mesh`); vendor
    /// extensions (`<gazebo>` plugins) rarely reach 10.
    pub max_depth: usize,
    /// Most elements in the document. Default 1 000 000 (a 10⁵-link chain with inertials
    /// has ~9·10⁵). This also bounds the parser's memory.
    pub max_elements: usize,
    /// Most attributes on one element. Default 256 (a URDF `<inertia>` has 6).
    pub max_attributes: usize,
    /// Most degrees of freedom (moving, unlocked joints) of the model. Default 1000: the
    /// dynamics workspace ([`crate::Data`]) holds several `n × n` matrices (8 MB each at
    /// n = 1000) and the joint-space algorithms cost O(n²) to O(n³).
    pub max_dof: usize,
}

impl Default for UrdfLimits {
    fn default() -> Self {
        Self {
            max_bytes: 32 << 20,
            max_depth: 64,
            max_elements: 1_000_000,
            max_attributes: 256,
            max_dof: 1000,
        }
    }
}

/// Loads a model from URDF text. See the [module docs](self) for the mapping and the checks.
pub fn from_urdf_str(xml: &str, options: &UrdfOptions) -> Result<Model> {
    load(xml, options, None)
}

fn load(xml: &str, options: &UrdfOptions, urdf_dir: Option<&Path>) -> Result<Model> {
    check_limits(xml, &options.limits)?;
    let (mut raw, shallow) = prepass(xml, &options.limits)?;
    for visuals in raw.visuals.values_mut() {
        for v in visuals {
            if let VisualGeometry::Mesh { filename, path, .. } = &mut v.geometry {
                *path = resolve_mesh(filename, urdf_dir, &options.package_dirs);
            }
        }
    }
    let robot = urdf_rs::read_from_string(&shallow).map_err(|e| Error::UrdfParse {
        reason: e.to_string(),
    })?;
    build(&robot, &raw, options)
}

/// Loads a model from a URDF file ([`Error::Io`] if it cannot be read). See
/// [`from_urdf_str`]. At most [`UrdfLimits::max_bytes`] + 1 bytes are read: a larger file
/// (or an endless one, such as a device) is [`Error::UrdfTooLarge`] without being read.
pub fn from_urdf_file(path: impl AsRef<Path>, options: &UrdfOptions) -> Result<Model> {
    use std::io::Read;
    let path = path.as_ref();
    let io = |e: std::io::Error| Error::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let max = options.limits.max_bytes;
    let on_disk = file.metadata().map_err(io)?.len();
    let mut bytes = Vec::new();
    file.take((max as u64).saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() > max {
        return Err(Error::UrdfTooLarge {
            what: "document size in bytes",
            limit: max,
            got: usize::try_from(on_disk)
                .unwrap_or(usize::MAX)
                .max(bytes.len()),
        });
    }
    let xml = String::from_utf8(bytes)
        .map_err(|_| io(std::io::Error::from(std::io::ErrorKind::InvalidData)))?;
    load(&xml, options, path.parent())
}

/// The file a mesh `filename` names, if it exists (see [`UrdfOptions::package_dirs`]).
fn resolve_mesh(
    filename: &str,
    urdf_dir: Option<&Path>,
    package_dirs: &[std::path::PathBuf],
) -> Option<std::path::PathBuf> {
    let existing = |p: std::path::PathBuf| p.is_file().then_some(p);
    if let Some(rest) = filename.strip_prefix("package://") {
        let (pkg, rel) = rest.split_once('/')?;
        for d in package_dirs {
            if let Some(p) = existing(d.join(pkg).join(rel)).or_else(|| existing(d.join(rel))) {
                return Some(p);
            }
        }
        let mut dir = urdf_dir;
        while let Some(d) = dir {
            if d.file_name().is_some_and(|n| n == pkg)
                && let Some(p) = existing(d.join(rel))
            {
                return Some(p);
            }
            dir = d.parent();
        }
        return None;
    }
    if let Some(abs) = filename.strip_prefix("file://") {
        return existing(std::path::PathBuf::from(abs));
    }
    let p = Path::new(filename);
    if p.is_absolute() {
        existing(p.to_path_buf())
    } else {
        urdf_dir.and_then(|d| existing(d.join(p)))
    }
}

// ---------------------------------------------------------------------------------------
// Limits: a lexical scan of the raw text, before any parser runs.
// ---------------------------------------------------------------------------------------

/// What the lexical scan counts.
#[derive(Debug, Default, PartialEq, Eq)]
struct Counts {
    /// Deepest element nesting.
    depth: usize,
    /// Start tags (an empty-element tag `<a/>` counts once).
    elements: usize,
    /// Most attributes (`=` outside quotes) on one start tag.
    attributes: usize,
}

/// The first index `≥ from` where `pattern` starts, or `bytes.len()`.
fn find(bytes: &[u8], from: usize, pattern: &[u8]) -> usize {
    bytes
        .get(from..)
        .and_then(|rest| rest.windows(pattern.len()).position(|w| w == pattern))
        .map_or(bytes.len(), |p| from + p)
}

/// One pass over the bytes, in a loop (no recursion, no allocation): counts start tags,
/// their nesting and their attributes, skipping comments, CDATA sections, processing
/// instructions, declarations (`<!DOCTYPE …>` with its internal subset) and quoted values.
/// On well-formed XML the counts are exact; on malformed XML they are whatever they are, and
/// the parser that runs next refuses the document.
fn scan(xml: &str) -> Counts {
    let b = xml.as_bytes();
    let n = b.len();
    let mut counts = Counts::default();
    let mut depth = 0usize;
    let mut i = find(b, 0, b"<");
    while i < n {
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = find(b, i + 4, b"-->") + 3;
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(b, i + 9, b"]]>") + 3;
        } else if rest.starts_with(b"<?") {
            i = find(b, i + 2, b"?>") + 2;
        } else if rest.starts_with(b"<!") {
            // a declaration: up to the '>' outside brackets and quotes
            let mut j = i + 2;
            let (mut bracket, mut quote) = (0usize, None);
            while j < n {
                match (quote, b[j]) {
                    (Some(q), c) if c == q => quote = None,
                    (Some(_), _) => {}
                    (None, b'"' | b'\'') => quote = Some(b[j]),
                    (None, b'<') if b[j..].starts_with(b"<!--") => j = find(b, j + 4, b"-->") + 2,
                    (None, b'[') => bracket += 1,
                    (None, b']') => bracket = bracket.saturating_sub(1),
                    (None, b'>') if bracket == 0 => break,
                    _ => {}
                }
                j += 1;
            }
            i = j + 1;
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find(b, i + 2, b">") + 1;
        } else {
            // a start tag: up to the '>' outside quotes
            counts.elements += 1;
            depth += 1;
            counts.depth = counts.depth.max(depth);
            let mut j = i + 1;
            let (mut attributes, mut quote) = (0usize, None);
            while j < n {
                match (quote, b[j]) {
                    (Some(q), c) if c == q => quote = None,
                    (Some(_), _) => {}
                    (None, b'"' | b'\'') => quote = Some(b[j]),
                    (None, b'=') => attributes += 1,
                    (None, b'>') => {
                        if b[j - 1] == b'/' {
                            depth -= 1; // an empty-element tag closes itself
                        }
                        break;
                    }
                    _ => {}
                }
                j += 1;
            }
            counts.attributes = counts.attributes.max(attributes);
            i = j + 1;
        }
        i = find(b, i.min(n), b"<");
    }
    counts
}

/// The document-level limits, from the raw text.
fn check_limits(xml: &str, limits: &UrdfLimits) -> Result<()> {
    let too_large = |what, limit, got| Error::UrdfTooLarge { what, limit, got };
    if xml.len() > limits.max_bytes {
        return Err(too_large(
            "document size in bytes",
            limits.max_bytes,
            xml.len(),
        ));
    }
    let counts = scan(xml);
    if counts.depth > limits.max_depth {
        return Err(too_large("nesting depth", limits.max_depth, counts.depth));
    }
    if counts.elements > limits.max_elements {
        return Err(too_large(
            "element count",
            limits.max_elements,
            counts.elements,
        ));
    }
    if counts.attributes > limits.max_attributes {
        return Err(too_large(
            "attributes on one element",
            limits.max_attributes,
            counts.attributes,
        ));
    }
    Ok(())
}

/// roxmltree's node limit for a document within `limits`: every element, the text runs
/// between its tags, comments and processing instructions are nodes, so a document the scan
/// passed has fewer than `4 · max_elements + 16` of them unless entity references (a
/// `<!DOCTYPE>` internal subset) expand into more. This caps that expansion.
fn nodes_limit(limits: &UrdfLimits) -> usize {
    limits
        .max_elements
        .saturating_mul(4)
        .saturating_add(16)
        .min(u32::MAX as usize)
}

// ---------------------------------------------------------------------------------------
// What urdf-rs reads: a shallow copy of the elements it knows, written from roxmltree's tree.
// ---------------------------------------------------------------------------------------

/// Below a `<link>`, `<joint>` or `<material>`, urdf-rs reads at most three levels
/// (`link/visual/geometry/mesh`, `link/visual/material/color`).
const URDF_RS_DEPTH: usize = 3;

/// The document urdf-rs parses: `<robot>` with its attributes and its `<link>`, `<joint>`
/// and `<material>` children, each with its elements down to [`URDF_RS_DEPTH`] levels
/// (attributes without a namespace prefix only, no text: URDF keeps its data in attributes).
/// urdf-rs's XML parser and its serde deserialiser recurse once per level, so they never see
/// more than five levels whatever the input; and they read the tree roxmltree built, so
/// both parsers agree on what the document says.
fn shallow_copy(robot: roxmltree::Node<'_, '_>) -> String {
    let mut out = String::new();
    out.push_str("<robot");
    write_attributes(&mut out, robot);
    out.push('>');
    for node in robot.children().filter(|n| n.is_element()) {
        if matches!(node.tag_name().name(), "link" | "joint" | "material") {
            write_element(&mut out, node, URDF_RS_DEPTH);
        }
    }
    out.push_str("</robot>");
    out
}

/// Writes `node` and its elements `levels` deep (recursion bounded by [`URDF_RS_DEPTH`]).
fn write_element(out: &mut String, node: roxmltree::Node<'_, '_>, levels: usize) {
    let name = node.tag_name().name();
    out.push('<');
    out.push_str(name);
    write_attributes(out, node);
    out.push('>');
    if levels > 0 {
        for child in node.children().filter(|n| n.is_element()) {
            write_element(out, child, levels - 1);
        }
    }
    out.push_str("</");
    out.push_str(name);
    out.push('>');
}

fn write_attributes(out: &mut String, node: roxmltree::Node<'_, '_>) {
    for a in node.attributes().filter(|a| a.namespace().is_none()) {
        out.push(' ');
        out.push_str(a.name());
        out.push_str("=\"");
        for c in a.value().chars() {
            match c {
                '&' => out.push_str("&amp;"),
                '<' => out.push_str("&lt;"),
                '>' => out.push_str("&gt;"),
                '"' => out.push_str("&quot;"),
                '\t' => out.push_str("&#9;"),
                '\n' => out.push_str("&#10;"),
                '\r' => out.push_str("&#13;"),
                c => out.push(c),
            }
        }
        out.push('"');
    }
}

// ---------------------------------------------------------------------------------------
// Pre-pass over the raw XML: names, joint types and every number we use.
// ---------------------------------------------------------------------------------------

/// What the pre-pass learns that urdf-rs does not tell.
struct RawFacts {
    /// Joints that have a `<limit>` element.
    limited: HashSet<String>,
    /// `<dynamics damping friction>` of the joints that have one (absent attributes: 0).
    dynamics: HashMap<String, JointDynamics>,
    /// Each link's `<visual>` elements, placed in the link frame (`body: None` until the
    /// link is placed).
    visuals: HashMap<String, Vec<Visual>>,
}

/// Parses the raw XML (roxmltree: no recursion), checks it, and returns what it learnt with
/// the [`shallow_copy`] for urdf-rs.
fn prepass(xml: &str, limits: &UrdfLimits) -> Result<(RawFacts, String)> {
    let nodes_limit = nodes_limit(limits);
    let options = roxmltree::ParsingOptions {
        allow_dtd: true,
        nodes_limit: nodes_limit as u32,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(xml, options).map_err(|e| match e {
        roxmltree::Error::NodesLimitReached => Error::UrdfTooLarge {
            what: "XML node count (entity references expanded)",
            limit: nodes_limit,
            got: nodes_limit + 1,
        },
        e => Error::UrdfParse {
            reason: format!("malformed XML: {e}"),
        },
    })?;
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(Error::UrdfParse {
            reason: format!(
                "the root element is <{}>, not <robot>",
                robot.tag_name().name()
            ),
        });
    }
    let mut links = HashSet::new();
    let mut joints = HashSet::new();
    let mut limited = HashSet::new();
    let mut dynamics = HashMap::new();
    let mut visuals: HashMap<String, Vec<Visual>> = HashMap::new();
    let materials = named_materials(robot)?;
    let mut n_links = 0usize;
    for node in robot.children().filter(|n| n.is_element()) {
        match node.tag_name().name() {
            "link" => {
                n_links += 1;
                let name = required_name(&node, "link", n_links)?;
                if !links.insert(name) {
                    return Err(Error::DuplicateName {
                        kind: "link",
                        name: name.to_string(),
                    });
                }
                let element = format!("link '{name}'");
                for inertial in children(&node, "inertial") {
                    for origin in children(&inertial, "origin") {
                        check_origin(&origin, &element, "inertial origin")?;
                    }
                    for mass in children(&inertial, "mass") {
                        check_numbers(&mass, "value", 1, &element, "mass value")?;
                    }
                    for inertia in children(&inertial, "inertia") {
                        for a in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"] {
                            check_numbers(&inertia, a, 1, &element, &format!("inertia {a}"))?;
                        }
                    }
                }
                for (k, visual) in children(&node, "visual").enumerate() {
                    if let Some(v) = parse_visual(&visual, name, k, &materials)? {
                        visuals.entry(name.to_string()).or_default().push(v);
                    }
                }
            }
            "joint" => {
                let name = required_name(&node, "joint", joints.len() + 1)?;
                if !joints.insert(name) {
                    return Err(Error::DuplicateName {
                        kind: "joint",
                        name: name.to_string(),
                    });
                }
                match node.attribute("type") {
                    Some("revolute" | "continuous" | "prismatic" | "fixed") => {}
                    Some(kind) => {
                        return Err(Error::UnsupportedJoint {
                            joint: name.to_string(),
                            kind: kind.to_string(),
                        });
                    }
                    None => {
                        return Err(Error::UrdfParse {
                            reason: format!("joint '{name}' has no type attribute"),
                        });
                    }
                }
                let element = format!("joint '{name}'");
                for origin in children(&node, "origin") {
                    check_origin(&origin, &element, "origin")?;
                }
                for axis in children(&node, "axis") {
                    check_numbers(&axis, "xyz", 3, &element, "axis xyz")?;
                }
                for limit in children(&node, "limit") {
                    limited.insert(name.to_string());
                    for a in ["lower", "upper", "effort", "velocity"] {
                        check_numbers(&limit, a, 1, &element, &format!("limit {a}"))?;
                    }
                }
                for mimic in children(&node, "mimic") {
                    for a in ["multiplier", "offset"] {
                        check_numbers(&mimic, a, 1, &element, &format!("mimic {a}"))?;
                    }
                }
                for dyn_node in children(&node, "dynamics") {
                    let mut d = JointDynamics::default();
                    for (a, slot) in [("damping", &mut d.damping), ("friction", &mut d.friction)] {
                        let what = format!("dynamics {a}");
                        check_numbers(&dyn_node, a, 1, &element, &what)?;
                        if let Some(text) = dyn_node.attribute(a) {
                            // checked above: exactly one finite number
                            let v: f64 = text.trim().parse().map_err(|_| Error::UrdfParse {
                                reason: format!("{what} of {element}"),
                            })?;
                            if v < 0.0 {
                                return Err(Error::InvalidParameter {
                                    what: format!("{what} of {element}"),
                                    reason: format!("is {v}, must be ≥ 0"),
                                });
                            }
                            *slot = v;
                        }
                    }
                    dynamics.insert(name.to_string(), d);
                }
            }
            _ => {}
        }
    }
    Ok((
        RawFacts {
            limited,
            dynamics,
            visuals,
        },
        shallow_copy(robot),
    ))
}

fn children<'a, 'input>(
    node: &roxmltree::Node<'a, 'input>,
    tag: &'static str,
) -> impl Iterator<Item = roxmltree::Node<'a, 'input>> {
    node.children()
        .filter(move |n| n.is_element() && n.tag_name().name() == tag)
}

fn required_name<'a>(
    node: &roxmltree::Node<'a, '_>,
    kind: &str,
    ordinal: usize,
) -> Result<&'a str> {
    node.attribute("name").ok_or_else(|| Error::UrdfParse {
        reason: format!("<{kind}> number {ordinal} has no name attribute"),
    })
}

fn check_origin(node: &roxmltree::Node<'_, '_>, element: &str, what: &str) -> Result<()> {
    check_numbers(node, "xyz", 3, element, &format!("{what} xyz"))?;
    check_numbers(node, "rpy", 3, element, &format!("{what} rpy"))?;
    check_numbers(node, "quat_xyzw", 4, element, &format!("{what} quat_xyzw"))
}

/// An attribute's text for an error message: as written up to [`QUOTED_CHARS`] characters,
/// cut with the total length beyond that (a 50 MB attribute does not become a 50 MB message).
fn shortened(text: &str) -> String {
    if text.chars().nth(QUOTED_CHARS).is_none() {
        return text.to_string();
    }
    let head: String = text.chars().take(QUOTED_CHARS).collect();
    format!("{head}… ({} bytes in all)", text.len())
}

/// How much of an attribute an error message quotes.
const QUOTED_CHARS: usize = 64;

/// Checks that the attribute, if present, is exactly `expected` finite numbers.
fn check_numbers(
    node: &roxmltree::Node<'_, '_>,
    attribute: &str,
    expected: usize,
    element: &str,
    what: &str,
) -> Result<()> {
    let Some(text) = node.attribute(attribute) else {
        return Ok(());
    };
    let invalid = || Error::InvalidNumber {
        element: element.to_string(),
        attribute: what.to_string(),
        value: shortened(text),
        expected,
    };
    let mut values = Vec::with_capacity(expected);
    for token in text.split_whitespace() {
        if values.len() == expected {
            return Err(invalid()); // too many: stop here, however long the list
        }
        values.push(token.parse::<f64>().map_err(|_| invalid())?);
    }
    if values.len() != expected {
        return Err(invalid());
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFiniteModel {
            what: what.to_string(),
            element: element.to_string(),
        });
    }
    Ok(())
}

/// The numbers of an attribute that [`check_numbers`] passed (`None` if absent).
fn numbers<const N: usize>(
    node: &roxmltree::Node<'_, '_>,
    attribute: &str,
    element: &str,
    what: &str,
) -> Result<Option<[f64; N]>> {
    check_numbers(node, attribute, N, element, what)?;
    let Some(text) = node.attribute(attribute) else {
        return Ok(None);
    };
    let mut out = [0.0; N];
    for (o, t) in out.iter_mut().zip(text.split_whitespace()) {
        *o = t.parse().unwrap_or(f64::NAN); // checked above
    }
    Ok(Some(out))
}

/// A required attribute of positive numbers (sizes, radii, scales).
fn positive<const N: usize>(
    node: &roxmltree::Node<'_, '_>,
    attribute: &str,
    element: &str,
    what: &str,
    default: Option<[f64; N]>,
) -> Result<[f64; N]> {
    let values = match (numbers::<N>(node, attribute, element, what)?, default) {
        (Some(v), _) => v,
        (None, Some(d)) => d,
        (None, None) => {
            return Err(Error::InvalidVisual {
                element: element.to_string(),
                reason: format!("{what} is missing"),
            });
        }
    };
    if let Some(v) = values.iter().find(|v| **v <= 0.0) {
        return Err(Error::InvalidVisual {
            element: element.to_string(),
            reason: format!("{what} must be > 0, got {v}"),
        });
    }
    Ok(values)
}

/// An `rgba` colour: four finite numbers in `[0, 1]`.
fn rgba(node: &roxmltree::Node<'_, '_>, element: &str) -> Result<Option<[f64; 4]>> {
    let Some(c) = numbers::<4>(node, "rgba", element, "material color rgba")? else {
        return Ok(None);
    };
    if let Some(v) = c.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(Error::InvalidVisual {
            element: element.to_string(),
            reason: format!("material color rgba must lie in [0, 1], got {v}"),
        });
    }
    Ok(Some(c))
}

/// The robot-level `<material name><color rgba/></material>` colours.
fn named_materials(robot: roxmltree::Node<'_, '_>) -> Result<HashMap<String, [f64; 4]>> {
    let mut out = HashMap::new();
    for m in children(&robot, "material") {
        let Some(name) = m.attribute("name") else {
            continue;
        };
        let element = format!("material '{name}'");
        if let Some(c) = children(&m, "color").next()
            && let Some(rgba) = rgba(&c, &element)?
        {
            out.insert(name.to_string(), rgba);
        }
    }
    Ok(out)
}

/// The `k`-th `<visual>` of link `link`, in the link frame (`None`: no `<geometry>`, or one
/// this loader does not draw, such as a vendor extension; they are skipped).
fn parse_visual(
    node: &roxmltree::Node<'_, '_>,
    link: &str,
    k: usize,
    materials: &HashMap<String, [f64; 4]>,
) -> Result<Option<Visual>> {
    let element = format!("link '{link}' visual {k}");
    let mut origin = Se3::identity();
    if let Some(o) = children(node, "origin").next() {
        check_origin(&o, &element, "origin")?;
        let xyz = numbers::<3>(&o, "xyz", &element, "origin xyz")?.unwrap_or([0.0; 3]);
        let rpy = numbers::<3>(&o, "rpy", &element, "origin rpy")?.unwrap_or([0.0; 3]);
        origin = Se3::new(
            Se3::rot_from_rpy(rpy[0], rpy[1], rpy[2]),
            Vector3::from(xyz),
        );
    }
    let mut color = None;
    if let Some(m) = children(node, "material").next() {
        color = match children(&m, "color").next() {
            Some(c) => rgba(&c, &element)?,
            None => None,
        };
        if color.is_none() {
            color = m.attribute("name").and_then(|n| materials.get(n).copied());
        }
    }
    let Some(geometry) = children(node, "geometry").next() else {
        return Ok(None);
    };
    let Some(shape) = geometry.children().find(|n| n.is_element()) else {
        return Ok(None);
    };
    let geometry = match shape.tag_name().name() {
        "box" => VisualGeometry::Box {
            size: positive::<3>(&shape, "size", &element, "box size", None)?,
        },
        "cylinder" => VisualGeometry::Cylinder {
            radius: positive::<1>(&shape, "radius", &element, "cylinder radius", None)?[0],
            length: positive::<1>(&shape, "length", &element, "cylinder length", None)?[0],
        },
        "sphere" => VisualGeometry::Sphere {
            radius: positive::<1>(&shape, "radius", &element, "sphere radius", None)?[0],
        },
        "mesh" => {
            let filename = shape
                .attribute("filename")
                .filter(|f| !f.trim().is_empty())
                .ok_or_else(|| Error::InvalidVisual {
                    element: element.clone(),
                    reason: "mesh filename is missing".into(),
                })?;
            VisualGeometry::Mesh {
                filename: filename.to_string(),
                path: None,
                scale: positive::<3>(&shape, "scale", &element, "mesh scale", Some([1.0; 3]))?,
            }
        }
        _ => return Ok(None),
    };
    Ok(Some(Visual {
        link: link.to_string(),
        body: None,
        body_from_visual: origin,
        geometry,
        color,
    }))
}

// ---------------------------------------------------------------------------------------
// From the urdf-rs tree to the model.
// ---------------------------------------------------------------------------------------

/// Where a link sits: on which body (`None`: the base) and where in that body's frame.
#[derive(Clone, Copy)]
struct Place {
    body: Option<usize>,
    body_from_link: Se3,
}

fn pose(p: &urdf_rs::Pose) -> Se3 {
    let [r, pi, y] = *p.rpy;
    Se3::new(Se3::rot_from_rpy(r, pi, y), Vector3::from(*p.xyz))
}

/// A link's inertia in its own frame, and as written in its inertial frame (for the checks,
/// free of the rotation's round-off).
struct LinkInertia {
    in_link: Inertia,
    as_written: Inertia,
}

fn link_inertia(link: &urdf_rs::Link) -> LinkInertia {
    let inertial = &link.inertial;
    let i = &inertial.inertia;
    let m = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let as_written = Inertia::new(inertial.mass.value, Vector3::from(*inertial.origin.xyz), m);
    let rot = pose(&inertial.origin).rot;
    let turned = rot * m * rot.transpose();
    LinkInertia {
        in_link: Inertia::new(
            as_written.mass,
            as_written.com,
            (turned + turned.transpose()) * 0.5,
        ),
        as_written,
    }
}

fn unit_axis(joint: &urdf_rs::Joint) -> Result<Vector3<f64>> {
    let axis = Vector3::from(*joint.axis.xyz);
    let n = axis.norm();
    if !n.is_finite() {
        return Err(Error::NonFiniteModel {
            what: "axis xyz".into(),
            element: format!("joint '{}'", joint.name),
        });
    }
    if n < 1e-12 {
        return Err(Error::ZeroAxis {
            joint: joint.name.clone(),
        });
    }
    Ok(axis / n)
}

fn build(robot: &urdf_rs::Robot, raw: &RawFacts, options: &UrdfOptions) -> Result<Model> {
    if robot.links.is_empty() {
        return Err(Error::UrdfParse {
            reason: "the robot has no <link>".into(),
        });
    }
    // names (the pre-pass refused duplicates; keep the first if urdf-rs disagrees)
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (k, l) in robot.links.iter().enumerate() {
        link_index.entry(l.name.as_str()).or_insert(k);
    }
    let mut joint_index: HashMap<&str, usize> = HashMap::new();
    for (k, j) in robot.joints.iter().enumerate() {
        joint_index.entry(j.name.as_str()).or_insert(k);
    }
    // every link's inertia (checked where it is used: the fixed base's is dropped unseen)
    let inertias: Vec<LinkInertia> = robot.links.iter().map(link_inertia).collect();

    // joint types and links
    let mut ends = Vec::with_capacity(robot.joints.len());
    for j in &robot.joints {
        use urdf_rs::JointType as T;
        match j.joint_type {
            T::Revolute | T::Continuous | T::Prismatic | T::Fixed => {}
            ref other => {
                return Err(Error::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        }
        let find = |role: &'static str, link: &str| {
            link_index
                .get(link)
                .copied()
                .ok_or_else(|| Error::MissingLink {
                    joint: j.name.clone(),
                    role,
                    link: link.to_string(),
                })
        };
        ends.push((
            find("parent", &j.parent.link)?,
            find("child", &j.child.link)?,
        ));
    }

    // tree: one parent joint per link, one root, no cycle
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    for (k, &(_, child)) in ends.iter().enumerate() {
        if parent_joint[child].is_some() {
            let joints: Vec<&str> = ends
                .iter()
                .zip(&robot.joints)
                .filter(|((_, c), _)| *c == child)
                .map(|(_, j)| j.name.as_str())
                .collect();
            return Err(Error::ClosedLoop {
                link: robot.links[child].name.clone(),
                joints: joints.join(", "),
            });
        }
        parent_joint[child] = Some(k);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&l| parent_joint[l].is_none())
        .collect();
    let root = match roots.as_slice() {
        [] => return Err(Error::NoRoot),
        [r] => *r,
        many => {
            let names: Vec<&str> = many.iter().map(|&l| robot.links[l].name.as_str()).collect();
            return Err(Error::MultipleRoots {
                links: names.join(", "),
            });
        }
    };

    // locks
    let mut locks: HashMap<usize, f64> = HashMap::new();
    for (name, q) in &options.lock_joints {
        let k = *joint_index
            .get(name.as_str())
            .ok_or_else(|| Error::UnknownJoint { name: name.clone() })?;
        if !q.is_finite() {
            return Err(Error::InvalidOption {
                option: "lock_joints",
                value: format!("{name} = {q}"),
                reason: "the position must be finite".into(),
            });
        }
        if locks.insert(k, *q).is_some() {
            return Err(Error::InvalidOption {
                option: "lock_joints",
                value: name.clone(),
                reason: "the joint is named twice".into(),
            });
        }
    }

    // degrees of freedom, before anything of that size is allocated
    let dof = robot
        .joints
        .iter()
        .enumerate()
        .filter(|(k, j)| {
            use urdf_rs::JointType as T;
            matches!(j.joint_type, T::Revolute | T::Continuous | T::Prismatic)
                && !locks.contains_key(k)
        })
        .count();
    if dof > options.limits.max_dof {
        return Err(Error::UrdfTooLarge {
            what: "degrees of freedom",
            limit: options.limits.max_dof,
            got: dof,
        });
    }

    // depth-first walk: children in file order
    let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (k, &(parent, _)) in ends.iter().enumerate() {
        child_joints[parent].push(k);
    }
    let mut places: Vec<Option<Place>> = vec![None; robot.links.len()];
    let mut frames: Vec<(usize, Place)> = Vec::with_capacity(robot.links.len());
    let mut bodies: Vec<Joint> = Vec::new();
    // which model coordinate each URDF joint became
    let mut coordinate: Vec<Option<usize>> = vec![None; robot.joints.len()];
    let mut warnings: Vec<String> = Vec::new();
    let root_place = Place {
        body: None,
        body_from_link: Se3::identity(),
    };
    places[root] = Some(root_place);
    frames.push((root, root_place));
    let mut stack: Vec<usize> = child_joints[root].iter().rev().copied().collect();
    while let Some(k) = stack.pop() {
        let j = &robot.joints[k];
        let (parent, child) = ends[k];
        let Some(at) = places[parent] else {
            // unreachable: a joint is pushed only once its parent link is placed
            return Err(Error::ClosedLoop {
                link: robot.links[parent].name.clone(),
                joints: j.name.clone(),
            });
        };
        let joint_frame = at.body_from_link.compose(&pose(&j.origin));
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
            urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
            _ => None,
        };
        let place = match (kind, locks.get(&k)) {
            (None, _) => Place {
                body: at.body,
                body_from_link: joint_frame,
            },
            (Some(kind), Some(&q)) => {
                let axis = unit_axis(j)?;
                let motion = match kind {
                    JointKind::Prismatic => Se3::new(Matrix3::identity(), axis * q),
                    _ => Se3::new(axis_angle(&axis, q), Vector3::zeros()),
                };
                Place {
                    body: at.body,
                    body_from_link: joint_frame.compose(&motion),
                }
            }
            (Some(kind), None) => {
                let axis = unit_axis(j)?;
                let limits = (kind != JointKind::Continuous && raw.limited.contains(&j.name))
                    .then_some(JointLimits {
                        lower: j.limit.lower,
                        upper: j.limit.upper,
                        effort: j.limit.effort,
                        velocity: j.limit.velocity,
                    });
                coordinate[k] = Some(bodies.len());
                bodies.push(Joint {
                    name: j.name.clone(),
                    body_name: robot.links[child].name.clone(),
                    parent: at.body,
                    parent_from_joint: joint_frame,
                    kind,
                    axis,
                    inertia: Inertia::zero(),
                    limits,
                });
                Place {
                    body: Some(bodies.len() - 1),
                    body_from_link: Se3::identity(),
                }
            }
        };
        if let Some(b) = place.body {
            let link = &robot.links[child].name;
            if let Some(reason) =
                check_inertia_with(&inertias[child].as_written, link, options.inertia)?
            {
                warnings.push(format!(
                    "link '{link}': {reason}; loaded as written (inertia check: warn)"
                ));
            }
            let own = &inertias[child].in_link;
            if coordinate[k] == Some(b) {
                bodies[b].inertia = *own;
            } else {
                bodies[b].inertia =
                    merge_fixed_inertia(&bodies[b].inertia, own, &place.body_from_link);
            }
        }
        places[child] = Some(place);
        frames.push((child, place));
        stack.extend(child_joints[child].iter().rev());
    }
    if let Some(lost) = places.iter().position(Option::is_none) {
        // every link has one parent, so a link the walk missed lies on a cycle
        return Err(cycle_through(robot, &ends, &parent_joint, lost));
    }

    // mimics
    let mut mimics = Vec::new();
    for (k, j) in robot.joints.iter().enumerate() {
        let Some(m) = &j.mimic else { continue };
        let Some(&followed) = joint_index.get(m.joint.as_str()) else {
            return Err(Error::UnknownJoint {
                name: m.joint.clone(),
            });
        };
        let Some(i) = coordinate[k] else { continue };
        if options.mimic == MimicPolicy::Error {
            return Err(Error::MimicRefused {
                joint: j.name.clone(),
                mimicked: m.joint.clone(),
            });
        }
        if coordinate[followed].is_some() {
            mimics.push((
                i,
                MimicCoupling {
                    joint: j.name.clone(),
                    mimicked: m.joint.clone(),
                    multiplier: m.multiplier.unwrap_or(1.0),
                    offset: m.offset.unwrap_or(0.0),
                },
            ));
        }
    }
    mimics.sort_by_key(|(i, _)| *i);

    let mut b = ModelBuilder::new(robot.name.clone())
        .gravity(options.gravity)
        .inertia_check(options.inertia);
    for w in warnings {
        b.add_warning(w);
    }
    for joint in bodies {
        b.add_joint(joint)?;
    }
    for (link, place) in frames {
        let name = &robot.links[link].name;
        for v in raw.visuals.get(name).into_iter().flatten() {
            b.add_visual(Visual {
                body: place.body,
                body_from_visual: place.body_from_link.compose(&v.body_from_visual),
                ..v.clone()
            })?;
        }
        b.add_frame(name.clone(), place.body, place.body_from_link)?;
    }
    for (_, m) in mimics {
        b.add_ignored_mimic(m);
    }
    let joint_dynamics: Vec<JointDynamics> = b
        .joint_names()
        .map(|name| raw.dynamics.get(name).copied().unwrap_or_default())
        .collect();
    b.build()?.with_joint_dynamics(joint_dynamics)
}

/// The [`Error::ClosedLoop`] for the cycle that `start` (a link the walk from the root did
/// not reach) hangs from.
fn cycle_through(
    robot: &urdf_rs::Robot,
    ends: &[(usize, usize)],
    parent_joint: &[Option<usize>],
    start: usize,
) -> Error {
    // walk up until a link repeats: that link lies on the cycle
    let mut seen = vec![false; robot.links.len()];
    let mut link = start;
    while !seen[link] {
        seen[link] = true;
        match parent_joint[link] {
            Some(k) => link = ends[k].0,
            None => break, // cannot happen for an unreached link
        }
    }
    let on_cycle = link;
    let mut joints = Vec::new();
    let mut l = on_cycle;
    while let Some(k) = parent_joint[l] {
        joints.push(robot.joints[k].name.as_str());
        l = ends[k].0;
        if l == on_cycle || joints.len() > robot.joints.len() {
            break;
        }
    }
    joints.reverse();
    Error::ClosedLoop {
        link: robot.links[on_cycle].name.clone(),
        joints: joints.join(", "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_joint(origin: &str) -> String {
        format!(
            r#"<robot name="r"><link name="a"/><link name="b"/>
            <joint name="j" type="fixed"><origin xyz="{origin}"/>
            <parent link="a"/><child link="b"/></joint></robot>"#
        )
    }

    /// Why the pre-pass exists: what urdf-rs 0.10 itself does with bad numbers.
    #[test]
    fn urdf_rs_accepts_nan_inf_and_skips_junk() {
        let r = urdf_rs::read_from_string(&one_joint("NaN inf -inf")).unwrap();
        let xyz = r.joints[0].origin.xyz;
        assert!(xyz[0].is_nan() && xyz[1] == f64::INFINITY && xyz[2] == f64::NEG_INFINITY);
        // a junk token inside a list is dropped silently
        let r = urdf_rs::read_from_string(&one_joint("1 abc 2 3")).unwrap();
        assert_eq!(*r.joints[0].origin.xyz, [1.0, 2.0, 3.0]);
        // ... and only a wrong count after dropping is an error
        assert!(urdf_rs::read_from_string(&one_joint("1 abc 2")).is_err());
        // duplicate names pass
        let dup = r#"<robot name="r"><link name="a"/><link name="a"/></robot>"#;
        assert_eq!(urdf_rs::read_from_string(dup).unwrap().links.len(), 2);
    }

    #[test]
    fn loader_refuses_what_urdf_rs_accepts() {
        let o = UrdfOptions::default();
        assert!(matches!(
            from_urdf_str(&one_joint("NaN 0 0"), &o),
            Err(Error::NonFiniteModel { .. })
        ));
        assert!(matches!(
            from_urdf_str(&one_joint("1 abc 2 3"), &o),
            Err(Error::InvalidNumber { expected: 3, .. })
        ));
        assert!(matches!(
            from_urdf_str(&one_joint("1 2"), &o),
            Err(Error::InvalidNumber { expected: 3, .. })
        ));
    }

    fn counts(depth: usize, elements: usize, attributes: usize) -> Counts {
        Counts {
            depth,
            elements,
            attributes,
        }
    }

    #[test]
    fn scan_counts_elements_depth_and_attributes() {
        assert_eq!(scan(""), counts(0, 0, 0));
        assert_eq!(scan("<a/>"), counts(1, 1, 0));
        assert_eq!(scan("<a><b x='1' y=\"2\"/><b/></a>"), counts(2, 3, 2));
        assert_eq!(scan("<a><b><c></c></b></a>"), counts(3, 3, 0));
        // not markup: comments, CDATA, processing instructions, quoted values, declarations
        assert_eq!(
            scan("<?xml version='1.0'?><!-- <x><x> --><a v='/>' w=\"<\"><![CDATA[<y><y>]]></a>"),
            counts(1, 1, 2)
        );
        assert_eq!(
            scan("<!DOCTYPE a [<!ENTITY e '<x><x>'> <!-- ] > --> ]><a>&e;</a>"),
            counts(1, 1, 0)
        );
        // unterminated constructs end the scan without panicking
        for bad in [
            "<",
            "<a",
            "<a x='",
            "<!--",
            "<![CDATA[",
            "<?",
            "<!DOCTYPE [",
            "</",
        ] {
            let _ = scan(bad);
        }
    }

    #[test]
    fn shallow_copy_keeps_what_urdf_rs_reads() {
        let xml = r#"<robot name="r&amp;d" version="1.0" xmlns:x="u" x:extra="1">
          <x:macro/><gazebo/><link name="a"><visual><geometry><mesh filename="m"><deep/></mesh>
          </geometry></visual></link><joint name="j" type="fixed"/></robot>"#;
        let doc = roxmltree::Document::parse(xml).unwrap();
        assert_eq!(
            shallow_copy(doc.root_element()),
            "<robot name=\"r&amp;d\" version=\"1.0\"><link name=\"a\"><visual><geometry>\
             <mesh filename=\"m\"></mesh></geometry></visual></link>\
             <joint name=\"j\" type=\"fixed\"></joint></robot>"
        );
    }

    #[test]
    fn long_attribute_values_are_shortened_in_errors() {
        assert_eq!(shortened("1 2 x"), "1 2 x");
        let long = "é".repeat(100);
        let s = shortened(&long);
        assert!(s.starts_with(&"é".repeat(QUOTED_CHARS)));
        assert!(s.ends_with("… (200 bytes in all)"), "{s}");
    }

    #[test]
    fn rpy_is_z_y_x() {
        let (r, p, y) = (0.3, -0.4, 1.1);
        let m = Se3::rot_from_rpy(r, p, y);
        let ex = axis_angle(&Vector3::z(), y)
            * axis_angle(&Vector3::y(), p)
            * axis_angle(&Vector3::x(), r);
        assert!((m - ex).norm() < 1e-15);
    }
}
