//! The JSON Schemas of the log's channels (draft 2020-12), one constant per schema.
//!
//! The `hfmc.*` schemas of the per-sample channels are objects with exactly the listed
//! properties, all required; `object_schema!` writes that text from the property list, and
//! the plant's variants of `hfmc.Torque` and `hfmc.Contact` (`torque_schema!`,
//! `contact_schema!`) are the plain ones with their extra fields appended.

/// The text of a draft 2020-12 JSON Schema of an object with exactly the properties
/// `"name": body` (each body a JSON Schema text), all required, no other.
macro_rules! object_schema {
    ($title:literal, $description:literal; $first:literal: $first_body:expr $(, $name:literal: $body:expr)* $(,)?) => {
        concat!(
            "{\n",
            "  \"$schema\": \"https://json-schema.org/draft/2020-12/schema\",\n",
            "  \"title\": \"", $title, "\",\n",
            "  \"description\": \"", $description, "\",\n",
            "  \"type\": \"object\",\n",
            "  \"properties\": {\n",
            "    \"", $first, "\": ", $first_body,
            $(",\n    \"", $name, "\": ", $body,)*
            "\n  },\n",
            "  \"required\": [\"", $first, "\"", $(", \"", $name, "\"",)* "],\n",
            "  \"additionalProperties\": false\n",
            "}\n"
        )
    };
}

/// A number property with its description.
macro_rules! number {
    ($description:literal) => {
        concat!(
            r#"{ "type": "number", "description": ""#,
            $description,
            r#"" }"#
        )
    };
}

/// An array of numbers (of length `$len` if given) with its description.
macro_rules! numbers {
    ($description:literal) => {
        concat!(
            r#"{ "type": "array", "items": { "type": "number" }, "description": ""#,
            $description,
            r#"" }"#
        )
    };
    ($len:literal, $description:literal) => {
        concat!(
            r#"{ "type": "array", "items": { "type": "number" }, "minItems": "#,
            $len,
            r#", "maxItems": "#,
            $len,
            r#", "description": ""#,
            $description,
            r#"" }"#
        )
    };
}

/// `t`, the first property of every per-sample message.
macro_rules! time {
    () => {
        number!("Simulated time (s)")
    };
}

/// `hfmc.Torque`: `t`, `total`, `motion`, `force`, then the properties `$extra`.
macro_rules! torque_schema {
    ($description:literal, total: $total:literal $(; $($extra:tt)*)?) => {
        object_schema!("hfmc.Torque", $description;
            "t": time!(),
            "total": numbers!($total),
            "motion": numbers!("Motion part tau_motion [n]"),
            "force": numbers!("Force part tau_force [n]"),
            $($($extra)*)?
        )
    };
}

/// `hfmc.Contact`: `t`, `lambda`, `lambda_ref`, `force`, `torque`, `gap`, `axis_angle`,
/// `cone_margin`, then the properties `$extra`.
macro_rules! contact_schema {
    (
        $description:literal,
        lambda: $lambda:literal,
        gap: $gap:literal,
        cone_margin: $cone_margin:expr
        $(; $($extra:tt)*)?
    ) => {
        object_schema!("hfmc.Contact", $description;
            "t": time!(),
            "lambda": numbers!($lambda),
            "lambda_ref": numbers!("Desired constraint forces lambda_d [m]"),
            "force": numbers!(3, "Contact force rho in the end-effector frame (N)"),
            "torque": numbers!(3, "Contact torque l in the end-effector frame (N m)"),
            "gap": number!($gap),
            "axis_angle": number!("Angle between the end-effector z axis and the surface normal (rad)"),
            "cone_margin": $cone_margin,
            $($($extra)*)?
        )
    };
}

/// JSON Schema of `hfmc.State`.
pub const SCHEMA_STATE: &str = object_schema!(
    "hfmc.State", "Joint state at one output sample (n joint coordinates).";
    "t": time!(),
    "q": numbers!("Joint positions q [n] (rad for revolute, m for prismatic joints)"),
    "qd": numbers!("Joint velocities dq/dt [n]"),
);

/// JSON Schema of `hfmc.Reference`.
pub const SCHEMA_REFERENCE: &str = object_schema!(
    "hfmc.Reference", "The reference motion at one output sample.";
    "t": time!(),
    "q": numbers!("Reference joint positions [n]"),
    "qd": numbers!("Reference joint velocities [n]"),
    "qdd": numbers!("Reference joint accelerations [n]"),
    "position": numbers!(3, "Reference end-effector position in the world frame (m)"),
    "rotation": numbers!(9, "Reference end-effector orientation, world from end-effector, 3x3 rotation matrix row-major"),
    "twist": numbers!(6, "Reference end-effector twist (v, omega) in end-effector coordinates (m/s, rad/s)"),
);

/// JSON Schema of `hfmc.Torque`.
pub const SCHEMA_TORQUE: &str = torque_schema!(
    "Joint torques of the hybrid controller at one output sample: total = motion + force.",
    total: "Applied joint torques tau [n] (N m or N)"
);

/// JSON Schema of `hfmc.Contact`.
pub const SCHEMA_CONTACT: &str = contact_schema!(
    "The contact at one output sample (m constraint rows).",
    lambda: "Constraint forces lambda [m]",
    gap: "Drift-off |a - a0| - r (m)",
    cone_margin: number!("Margin of lambda in the contact's wrench cone (>= 0 inside)")
);

/// JSON Schema of `hfmc.Tracking`.
pub const SCHEMA_TRACKING: &str = object_schema!(
    "hfmc.Tracking", "Tracking of the motion at one output sample (f = n - m motion coordinates).";
    "t": time!(),
    "e_u": numbers!("Motion tracking error e_u [f]"),
    "ed_u": numbers!("Its time derivative [f]"),
    "position": numbers!(3, "End-effector position a in the world frame (m)"),
    "omega": numbers!(3, "End-effector angular velocity in end-effector coordinates (rad/s)"),
);

/// JSON Schema of `hfmc.Solver`.
pub const SCHEMA_SOLVER: &str = object_schema!(
    "hfmc.Solver", "The integrator's state at one output sample; counters run from the start of the run.";
    "t": time!(),
    "step": r#"{ "type": "number", "minimum": 0, "description": "Size of the last accepted step (s), 0 before the first" }"#,
    "order": r#"{ "type": "integer", "minimum": 0, "description": "Order of the last accepted step, 0 before the first" }"#,
    "rhs_evals": r#"{ "type": "integer", "minimum": 0, "description": "Right-hand-side evaluations so far" }"#,
    "rejected": r#"{ "type": "integer", "minimum": 0, "description": "Rejected step attempts so far" }"#,
);

/// JSON Schema of `foxglove.FrameTransforms` (`/tf`): Foxglove's published schema, derived
/// like [`SCHEMA_SCENE_UPDATE`]. Each transform gives the child frame's pose in its parent
/// frame (a point `p` of the child maps to `translation + rotation · p` in the parent).
pub const SCHEMA_FRAME_TRANSFORMS: &str = include_str!("foxglove/FrameTransforms.json");

/// JSON Schema of `foxglove.SceneUpdate` (`/scene`, `/robot`): Foxglove's published
/// schema, as the protobuf definition in PyPI's `foxglove-sdk` maps to JSON (time as
/// `{sec, nsec}`, bytes as base64, enums as integers); `python/tests/foxglove_schemas.py`
/// derives it and `python/tests/test_scene_log.py` checks that this text still equals it.
pub const SCHEMA_SCENE_UPDATE: &str = include_str!("foxglove/SceneUpdate.json");

/// JSON Schema of `foxglove.JointStates` (`/joint_states`), derived like
/// [`SCHEMA_SCENE_UPDATE`].
pub const SCHEMA_JOINT_STATES: &str = include_str!("foxglove/JointStates.json");

/// JSON Schema of `hfmc.Torque` in a log with a plant ([`super::LogOptions::plant`]): the
/// fields of [`SCHEMA_TORQUE`] and `applied`, the motor torques acting on the plant.
pub const SCHEMA_TORQUE_PLANT: &str = torque_schema!(
    "Joint torques of the hybrid controller at one output sample: total = motion + force; applied = what acts on the plant.",
    total: "Controller joint torques tau [n] (N m or N)";
    "applied": numbers!("Motor torques acting on the plant [n]: tau delayed and held under sampled control, saturated with torque limits"),
);

/// JSON Schema of `hfmc.Contact` in a log with a plant ([`super::LogOptions::plant`]): the
/// fields of [`SCHEMA_CONTACT`] (`cone_margin` null in flight, where there is no cone),
/// then `state`, `force_mode`, `measured_wrench` and `friction`.
pub const SCHEMA_CONTACT_PLANT: &str = contact_schema!(
    "The contact at one output sample (m constraint rows), with the plant's contact state, force mode, sensor reading and friction.",
    lambda: "Constraint forces lambda [m] (0 in flight)",
    gap: "Drift-off |a - a0| - r (m); in flight the gap to the surface",
    cone_margin: r#"{ "type": ["number", "null"], "description": "Margin of lambda in the contact's wrench cone (>= 0 inside); null in flight" }"#;
    "state": r#"{ "type": "integer", "enum": [0, 1], "description": "1 in contact, 0 in flight" }"#,
    "force_mode": r#"{ "type": "integer", "enum": [0, 1], "description": "The force law's mode: 0 the hybrid law (contact), 1 the approach mode of the PI law with contact loss" }"#,
    "measured_wrench": numbers!(6, "What the F/T sensor reported (force N, torque N m), end-effector frame"),
    "friction": numbers!(3, "Tangential (friction) force of the contact on the tool, end-effector frame (N)"),
);

/// JSON Schema of `hfmc.Event` (`/hfmc/events`): one message per lift-off, touch-down or
/// change of the force law's mode, at its own time.
pub const SCHEMA_EVENT: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Event",
  "description": "A contact event (lift-off, touch-down) or a change of the force law's mode.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Time of the event (s): located on the integrator's dense output for lift-off and touch-down; the first output sample in the new mode for a mode change" },
    "kind": { "type": "string", "enum": ["lift_off", "touch_down", "mode"], "description": "What happened" },
    "normal_rate_before": { "type": "number", "description": "Normal rate (E_q qd)_1 just before (m/s; at a touch-down the impact speed)" },
    "normal_rate_after": { "type": "number", "description": "Normal rate just after (after the impact map at a touch-down)" },
    "from": { "type": "string", "enum": ["contact", "approach"], "description": "Force mode before: contact (the hybrid law) or approach" },
    "to": { "type": "string", "enum": ["contact", "approach"], "description": "Force mode after" }
  },
  "required": ["t", "kind"],
  "allOf": [
    {
      "if": { "properties": { "kind": { "const": "mode" } } },
      "then": { "required": ["from", "to"], "not": { "anyOf": [{ "required": ["normal_rate_before"] }, { "required": ["normal_rate_after"] }] } },
      "else": { "required": ["normal_rate_before", "normal_rate_after"], "not": { "anyOf": [{ "required": ["from"] }, { "required": ["to"] }] } }
    }
  ],
  "additionalProperties": false
}
"#;
