//! The one error type of `hfmc-core`.

use thiserror::Error;

/// Everything that can go wrong in `hfmc-core`: each variant names what was wrong and where.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// The URDF could not be read or parsed at all.
    #[error("URDF could not be parsed: {reason}")]
    UrdfParse {
        /// What the parser said.
        reason: String,
    },
    /// A URDF file could not be opened.
    #[error("cannot read URDF file {path}: {reason}")]
    Io {
        /// The path given.
        path: String,
        /// What the OS said.
        reason: String,
    },
    /// A joint type hfmc does not model (floating, planar).
    #[error(
        "joint '{joint}' has type {kind}, which hfmc does not support (only revolute, continuous, prismatic and fixed)"
    )]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// Its type.
        kind: String,
    },
    /// A link is reached twice (a closed kinematic loop) or is its own ancestor.
    #[error("closed kinematic loop: link '{link}' is the child of several joints ({joints})")]
    ClosedLoop {
        /// The link with several parents.
        link: String,
        /// The joints that name it as child.
        joints: String,
    },
    /// More than one link has no parent joint.
    #[error("the robot has several root links: {links}")]
    MultipleRoots {
        /// The roots, comma separated.
        links: String,
    },
    /// No root link at all (every link is some joint's child).
    #[error("the robot has no root link (every link is a child: a cycle)")]
    NoRoot,
    /// A joint names a link that does not exist.
    #[error("joint '{joint}' names {role} link '{link}', which does not exist")]
    MissingLink {
        /// Joint name.
        joint: String,
        /// "parent" or "child".
        role: &'static str,
        /// The missing link.
        link: String,
    },
    /// Two links, two joints, or two frames with the same name.
    #[error("duplicate {kind} name '{name}'")]
    DuplicateName {
        /// "link", "joint" or "frame".
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A joint axis of zero length.
    #[error("joint '{joint}' has a zero axis")]
    ZeroAxis {
        /// Joint name.
        joint: String,
    },
    /// A NaN or infinite number in the robot description.
    #[error("non-finite number in {what} of {element}")]
    NonFiniteModel {
        /// Which field ("origin xyz", "inertia ixx", ...).
        what: String,
        /// Which link or joint.
        element: String,
    },
    /// A numeric attribute of the robot description that is not a list of exactly `expected`
    /// numbers (a junk token, or too few or too many values).
    #[error("{attribute} of {element} is \"{value}\", which is not {expected} number(s)")]
    InvalidNumber {
        /// Which link or joint ("joint 'elbow'").
        element: String,
        /// Which element and attribute ("origin xyz", "inertia ixx", ...).
        attribute: String,
        /// The attribute's text as written (cut after 64 characters, with its length).
        value: String,
        /// How many numbers it must hold.
        expected: usize,
    },
    /// A URDF `<visual>` that cannot be drawn: a missing or non-positive size, radius,
    /// length or scale, a colour outside `[0, 1]`, a mesh without a filename.
    #[error("{element}: {reason}")]
    InvalidVisual {
        /// Which visual ("link 'forearm' visual 0", "material 'grey'").
        element: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A negative mass.
    #[error("link '{link}' has negative mass {mass}")]
    NegativeMass {
        /// Link name.
        link: String,
        /// The mass.
        mass: f64,
    },
    /// An inertia that is not physical.
    #[error("link '{link}' has an invalid inertia: {reason}")]
    InvalidInertia {
        /// Link name.
        link: String,
        /// Why.
        reason: String,
    },
    /// A moving body whose subtree carries no mass or inertia along its joint: M is singular.
    #[error(
        "joint '{joint}' moves a subtree without mass or inertia along its axis: the mass matrix would be singular"
    )]
    MasslessSubtree {
        /// Joint name.
        joint: String,
    },
    /// A mimic joint while mimic joints are refused.
    #[error(
        "joint '{joint}' mimics joint '{mimicked}', and mimic joints were refused (mimic=\"error\")"
    )]
    MimicRefused {
        /// The mimic joint.
        joint: String,
        /// The joint it follows.
        mimicked: String,
    },
    /// A name that is not a joint of the robot.
    #[error("no joint named '{name}'")]
    UnknownJoint {
        /// The name asked for.
        name: String,
    },
    /// A name that is not a frame of the robot.
    #[error("no frame named '{name}'")]
    UnknownFrame {
        /// The name asked for.
        name: String,
    },
    /// A robot with no moving joint.
    #[error("the robot has no moving joint")]
    NoDof,
    /// A bad option value.
    #[error("invalid option {option} = '{value}': {reason}")]
    InvalidOption {
        /// Option name.
        option: &'static str,
        /// Its value.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// An input of the wrong size.
    #[error("{what} has size {got}, expected {expected}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected size.
        expected: usize,
        /// Size given.
        got: usize,
    },
    /// A NaN or infinity in an input.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFiniteInput {
        /// Which argument.
        what: &'static str,
        /// Index of the first bad entry.
        index: usize,
        /// The bad value.
        value: f64,
    },
    /// A matrix that should be positive definite is not (numerically).
    #[error("{what} is not positive definite (pivot {pivot} = {value})")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
        /// Where the factorisation broke down.
        pivot: usize,
        /// The pivot value.
        value: f64,
    },
    /// A square matrix that must be invertible is (numerically) singular.
    #[error("{what} is singular (pivot {pivot}: {value:e})")]
    Singular {
        /// Which matrix.
        what: &'static str,
        /// Where the factorisation broke down.
        pivot: usize,
        /// The largest remaining pivot candidate.
        value: f64,
    },
    /// A constraint (possibly user-defined) failed to evaluate.
    #[error("constraint '{constraint}' failed: {reason}")]
    Constraint {
        /// Constraint name.
        constraint: String,
        /// What went wrong.
        reason: String,
    },
    /// A controller law (possibly user-defined) failed.
    #[error("{law} failed: {reason}")]
    Law {
        /// Which law.
        law: String,
        /// What went wrong.
        reason: String,
    },
    /// The desired contact force left the contact's wrench cone (policy: refuse).
    #[error("at t = {t}: the desired contact force leaves the wrench cone (margin {margin:e})")]
    OutsideWrenchCone {
        /// Time.
        t: f64,
        /// The (negative) cone margin.
        margin: f64,
    },
    /// An invalid parameter of a constraint, controller or reference.
    #[error("invalid {what}: {reason}")]
    InvalidParameter {
        /// Which parameter.
        what: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A wrench-cone block names a row outside `0..dim`.
    #[error("wrench cone block {block} names row {row}, but the cone has only {dim} rows")]
    ConeRowOutOfRange {
        /// Index of the offending block.
        block: usize,
        /// The row it names.
        row: usize,
        /// Number of rows of the cone.
        dim: usize,
    },
    /// A wrench-cone row is claimed by two blocks (or twice by one block).
    #[error(
        "wrench cone row {row} is used by block {first_block} and again by block {second_block}"
    )]
    ConeRowReused {
        /// The row.
        row: usize,
        /// The first block that uses it.
        first_block: usize,
        /// The block that uses it again.
        second_block: usize,
    },
    /// A wrench-cone row that no block describes (declare bilateral rows as `Free`).
    #[error("wrench cone row {row} is not described by any block (declare bilateral rows as Free)")]
    ConeRowUncovered {
        /// The row.
        row: usize,
    },
    /// A second-order wrench-cone block whose slope is not finite and positive.
    #[error("wrench cone block {block} has slope {slope}, which must be finite and > 0")]
    InvalidConeSlope {
        /// Index of the offending block.
        block: usize,
        /// The slope given.
        slope: f64,
    },
    /// A second-order wrench-cone block without tangential rows.
    #[error("second-order wrench cone block {block} has no tangential rows (use NonNegative)")]
    EmptyConeBlock {
        /// Index of the offending block.
        block: usize,
    },
    /// The conic solver could not set the projection problem up.
    #[error("the wrench-cone solver could not be set up: {reason}")]
    ConeSolverSetup {
        /// What the solver said.
        reason: String,
    },
    /// The conic solver did not return a usable projection (no number is returned as a force).
    #[error(
        "the wrench-cone projection failed: solver status {status} after {iterations} iteration(s)"
    )]
    ConeSolverFailed {
        /// The solver's status (`MaxIterations`, `MaxTime`, `PrimalInfeasible`, ...).
        status: String,
        /// Iterations done.
        iterations: u32,
    },
    /// A URDF beyond one of the loader's size limits ([`crate::urdf::UrdfLimits`]: document
    /// size, nesting depth, element count, attributes on one element, XML nodes, degrees
    /// of freedom). Checked before any recursive code or any allocation that grows with it.
    #[error(
        "the URDF is too large: {what} is {got}, the limit is {limit} (see UrdfLimits to raise it)"
    )]
    UrdfTooLarge {
        /// Which size ("document size in bytes", "nesting depth", ...).
        what: &'static str,
        /// The limit in force.
        limit: usize,
        /// What the document has (for the XML node count, where the parser stops at the
        /// first node past the limit: `limit + 1`).
        got: usize,
    },

    // --- numbers that must not come back silently (issue 7) ---
    /// A public function produced a NaN or an infinity although every input was finite: some
    /// input is too large for `f64` arithmetic (e.g. `v = 1e200` squared in the Coriolis
    /// terms, `τ = 1e308` plus gravity). `input` names the likely culprit: the finite input
    /// of largest magnitude, weighing each by the power it enters the output with (`v`
    /// squared, the others linearly; see [`check_output`]).
    #[error(
        "{function}: {output}[{index}] is {value} although every input is finite: \
         {input}[{input_index}] = {input_value:e} is too large for f64 arithmetic"
    )]
    NonFiniteResult {
        /// The public function.
        function: &'static str,
        /// Which of its outputs.
        output: &'static str,
        /// Index of the first non-finite entry of that output (column-major for a matrix).
        index: usize,
        /// That entry (NaN or ±∞).
        value: f64,
        /// The input that most likely overflowed.
        input: &'static str,
        /// Index of its entry of largest magnitude.
        input_index: usize,
        /// That entry.
        input_value: f64,
    },
    /// A configuration beyond a conditioning limit of the constrained dynamics (a singular
    /// or nearly singular configuration): the result would be dominated by the
    /// near-singularity (e.g. a contact force of −1.85e8 N), so none is returned. See
    /// [`ConditioningLimits`](crate::constrained::ConditioningLimits) for the estimates and
    /// their defaults.
    #[error(
        "singular configuration: the condition estimate of {what} is {condition:e}, beyond \
         its limit {limit:e}"
    )]
    SingularConfiguration {
        /// Which quantity (`"M"`, `"E_q M⁻¹ E_qᵀ"`, `"E_q relative to ‖E_g‖‖J‖"`).
        what: &'static str,
        /// The condition estimate (`∞` for an exact loss of rank).
        condition: f64,
        /// The limit it exceeds.
        limit: f64,
    },
    /// A quantity of a workspace read while it is not up to date: the update that computes it
    /// failed, or was not made since the state changed.
    #[error("{what} is not up to date: it needs {needs} (the last one failed or was not made)")]
    StaleData {
        /// The quantity read.
        what: &'static str,
        /// The update that computes it.
        needs: &'static str,
    },
}

/// `Result` with [`Error`](enum@Error).
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that `x` has `expected` entries, all finite.
#[inline]
pub fn check_vector(what: &'static str, x: &[f64], expected: usize) -> Result<()> {
    if x.len() != expected {
        return Err(Error::DimensionMismatch {
            what,
            expected,
            got: x.len(),
        });
    }
    check_finite(what, x)
}

/// Checks that every entry of `x` is finite.
#[inline]
pub fn check_finite(what: &'static str, x: &[f64]) -> Result<()> {
    if all_finite(x) {
        return Ok(());
    }
    let index = first_non_finite(x);
    Err(Error::NonFiniteInput {
        what,
        index,
        value: x[index],
    })
}

/// Whether every entry of `x` is finite, in one branch-free pass: `0 · x` is `±0` for a
/// finite `x` and NaN for an infinity or a NaN, so the sum of `0 · x` is zero exactly when
/// every entry is finite (it cannot overflow, unlike the sum of `x`). Where the entry is, [`first_non_finite`] finds
/// out, on the failure path only.
#[inline]
pub fn all_finite(x: &[f64]) -> bool {
    zero_sum(x) == 0.0
}

/// The index of the first non-finite entry of `x` (`x.len()` if there is none).
#[cold]
#[inline(never)]
pub fn first_non_finite(x: &[f64]) -> usize {
    x.iter().position(|v| !v.is_finite()).unwrap_or(x.len())
}

// --- numbers that must not come back silently (issue 7) ---

/// One input of a function whose output is checked by [`check_output`]: its name, its
/// entries, and the power `degree` (1 or 2) it enters the output with.
pub type CheckedInput<'a> = (&'static str, &'a [f64], u32);

/// Checks that every entry of the output `x` of `function` is finite; if one is not, returns
/// [`Error::NonFiniteResult`] naming the likely input: the one with the largest
/// `max_i |input_i|^degree` (an overflow comes from the largest number raised to the power it
/// enters with; `v` enters the Coriolis and centrifugal terms squared). O(len(x)) when the
/// output is finite; the inputs are only scanned on failure. Allocation-free.
#[inline]
pub fn check_output(
    function: &'static str,
    output: &'static str,
    x: &[f64],
    inputs: &[CheckedInput<'_>],
) -> Result<()> {
    if all_finite(x) {
        Ok(())
    } else {
        let index = first_non_finite(x);
        Err(non_finite_result(function, output, index, x[index], inputs))
    }
}

/// [`check_output`] for several outputs of `function` at once: one pass over all of them
/// (the sum of `0 · x`, see [`all_finite`]) and one test; only when it fails are the
/// outputs scanned, in order, for the first non-finite entry, which the error names
/// (output and index) as [`check_output`] would.
#[inline]
pub fn check_outputs(
    function: &'static str,
    outputs: &[(&'static str, &[f64])],
    inputs: &[CheckedInput<'_>],
) -> Result<()> {
    let mut acc = 0.0;
    for (_, x) in outputs {
        acc += zero_sum(x);
    }
    if acc == 0.0 {
        return Ok(());
    }
    locate_non_finite(function, outputs, inputs)
}

/// `Σ 0 · x_i`: zero exactly when every entry is finite, NaN otherwise.
#[inline]
fn zero_sum(x: &[f64]) -> f64 {
    let (mut a, mut b) = (0.0, 0.0);
    let pairs = x.chunks_exact(2);
    if let [v] = pairs.remainder() {
        a += v * 0.0;
    }
    for p in pairs {
        a += p[0] * 0.0;
        b += p[1] * 0.0;
    }
    a + b
}

#[cold]
#[inline(never)]
fn locate_non_finite(
    function: &'static str,
    outputs: &[(&'static str, &[f64])],
    inputs: &[CheckedInput<'_>],
) -> Result<()> {
    for &(output, x) in outputs {
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(non_finite_result(function, output, index, x[index], inputs));
        }
    }
    Ok(())
}

/// The [`Error::NonFiniteResult`] for entry `index` (`value`) of `output`.
#[cold]
pub fn non_finite_result(
    function: &'static str,
    output: &'static str,
    index: usize,
    value: f64,
    inputs: &[CheckedInput<'_>],
) -> Error {
    let (mut input, mut input_index, mut input_value) = ("(none)", 0, 0.0);
    let mut best = f64::NEG_INFINITY;
    for &(name, xs, degree) in inputs {
        for (i, v) in xs.iter().enumerate() {
            // compare in logarithms: |v|^2 itself may overflow
            let weight = f64::from(degree.max(1)) * v.abs().ln();
            if weight > best {
                best = weight;
                (input, input_index, input_value) = (name, i, *v);
            }
        }
    }
    Error::NonFiniteResult {
        function,
        output,
        index,
        value,
        input,
        input_index,
        input_value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-pass test agrees with the entry-by-entry one at every length and position,
    /// for every kind of non-finite entry, and large finite entries (whose plain sum would
    /// overflow) pass.
    #[test]
    fn all_finite_finds_every_non_finite_entry() {
        for len in 0..12 {
            let big = vec![f64::MAX; len];
            assert!(all_finite(&big), "len {len}");
            assert!(check_finite("x", &big).is_ok());
            let outputs = [("a", &big[..]), ("b", &big[..])];
            assert!(check_outputs("f", &outputs, &[]).is_ok());
            for pos in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut x: Vec<f64> = (0..len).map(|i| i as f64 - 3.5).collect();
                    x[pos] = bad;
                    assert!(!all_finite(&x), "len {len}, pos {pos}, {bad}");
                    assert_eq!(first_non_finite(&x), pos);
                    match check_output("f", "out", &x, &[("q", &[2.0, -5.0], 1)]) {
                        Err(Error::NonFiniteResult {
                            index, input_index, ..
                        }) => assert_eq!((index, input_index), (pos, 1)),
                        other => panic!("{other:?}"),
                    }
                    let ok = [1.0, 2.0];
                    let outputs = [("first", &ok[..]), ("second", &x[..]), ("third", &x[..])];
                    match check_outputs("f", &outputs, &[("q", &[2.0, -5.0], 1)]) {
                        Err(Error::NonFiniteResult {
                            output,
                            index,
                            input_index,
                            ..
                        }) => assert_eq!((output, index, input_index), ("second", pos, 1)),
                        other => panic!("{other:?}"),
                    }
                    match check_finite("x", &x) {
                        Err(Error::NonFiniteInput { index, .. }) => assert_eq!(index, pos),
                        other => panic!("{other:?}"),
                    }
                }
            }
        }
    }
}
