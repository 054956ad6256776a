//! The JSON Schemas of the log's channels (draft 2020-12), one constant per schema.

/// JSON Schema of `hfmc.State`.
pub const SCHEMA_STATE: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.State",
  "description": "Joint state at one output sample (n joint coordinates).",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "q": { "type": "array", "items": { "type": "number" }, "description": "Joint positions q [n] (rad for revolute, m for prismatic joints)" },
    "qd": { "type": "array", "items": { "type": "number" }, "description": "Joint velocities dq/dt [n]" }
  },
  "required": ["t", "q", "qd"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Reference`.
pub const SCHEMA_REFERENCE: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Reference",
  "description": "The reference motion at one output sample.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "q": { "type": "array", "items": { "type": "number" }, "description": "Reference joint positions [n]" },
    "qd": { "type": "array", "items": { "type": "number" }, "description": "Reference joint velocities [n]" },
    "qdd": { "type": "array", "items": { "type": "number" }, "description": "Reference joint accelerations [n]" },
    "position": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "Reference end-effector position in the world frame (m)" },
    "rotation": { "type": "array", "items": { "type": "number" }, "minItems": 9, "maxItems": 9, "description": "Reference end-effector orientation, world from end-effector, 3x3 rotation matrix row-major" },
    "twist": { "type": "array", "items": { "type": "number" }, "minItems": 6, "maxItems": 6, "description": "Reference end-effector twist (v, omega) in end-effector coordinates (m/s, rad/s)" }
  },
  "required": ["t", "q", "qd", "qdd", "position", "rotation", "twist"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Torque`.
pub const SCHEMA_TORQUE: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Torque",
  "description": "Joint torques of the hybrid controller at one output sample: total = motion + force.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "total": { "type": "array", "items": { "type": "number" }, "description": "Applied joint torques tau [n] (N m or N)" },
    "motion": { "type": "array", "items": { "type": "number" }, "description": "Motion part tau_motion [n]" },
    "force": { "type": "array", "items": { "type": "number" }, "description": "Force part tau_force [n]" }
  },
  "required": ["t", "total", "motion", "force"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Contact`.
pub const SCHEMA_CONTACT: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Contact",
  "description": "The contact at one output sample (m constraint rows).",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "lambda": { "type": "array", "items": { "type": "number" }, "description": "Constraint forces lambda [m]" },
    "lambda_ref": { "type": "array", "items": { "type": "number" }, "description": "Desired constraint forces lambda_d [m]" },
    "force": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "Contact force rho in the end-effector frame (N)" },
    "torque": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "Contact torque l in the end-effector frame (N m)" },
    "gap": { "type": "number", "description": "Drift-off |a - a0| - r (m)" },
    "axis_angle": { "type": "number", "description": "Angle between the end-effector z axis and the surface normal (rad)" },
    "cone_margin": { "type": "number", "description": "Margin of lambda in the contact's wrench cone (>= 0 inside)" }
  },
  "required": ["t", "lambda", "lambda_ref", "force", "torque", "gap", "axis_angle", "cone_margin"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Tracking`.
pub const SCHEMA_TRACKING: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Tracking",
  "description": "Tracking of the motion at one output sample (f = n - m motion coordinates).",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "e_u": { "type": "array", "items": { "type": "number" }, "description": "Motion tracking error e_u [f]" },
    "ed_u": { "type": "array", "items": { "type": "number" }, "description": "Its time derivative [f]" },
    "position": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "End-effector position a in the world frame (m)" },
    "omega": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3, "description": "End-effector angular velocity in end-effector coordinates (rad/s)" }
  },
  "required": ["t", "e_u", "ed_u", "position", "omega"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `hfmc.Solver`.
pub const SCHEMA_SOLVER: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "hfmc.Solver",
  "description": "The integrator's state at one output sample; counters run from the start of the run.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "Simulated time (s)" },
    "step": { "type": "number", "minimum": 0, "description": "Size of the last accepted step (s), 0 before the first" },
    "order": { "type": "integer", "minimum": 0, "description": "Order of the last accepted step, 0 before the first" },
    "rhs_evals": { "type": "integer", "minimum": 0, "description": "Right-hand-side evaluations so far" },
    "rejected": { "type": "integer", "minimum": 0, "description": "Rejected step attempts so far" }
  },
  "required": ["t", "step", "order", "rhs_evals", "rejected"],
  "additionalProperties": false
}
"#;

/// JSON Schema of `foxglove.FrameTransforms`, following Foxglove's published schema: each
/// transform gives the child frame's pose in its parent frame (a point `p` of the child
/// maps to `translation + rotation · p` in the parent).
pub const SCHEMA_FRAME_TRANSFORMS: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "foxglove.FrameTransforms",
  "description": "An array of FrameTransform messages",
  "type": "object",
  "properties": {
    "transforms": {
      "type": "array",
      "description": "Array of transforms",
      "items": {
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space: the pose of the child frame in the parent frame",
        "type": "object",
        "properties": {
          "timestamp": {
            "title": "time",
            "description": "Timestamp of transform",
            "type": "object",
            "properties": {
              "sec": { "type": "integer", "minimum": 0 },
              "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
            },
            "required": ["sec", "nsec"]
          },
          "parent_frame_id": { "type": "string", "description": "Name of the parent frame" },
          "child_frame_id": { "type": "string", "description": "Name of the child frame" },
          "translation": {
            "title": "foxglove.Vector3",
            "description": "Position of the child frame's origin in the parent frame (m)",
            "type": "object",
            "properties": {
              "x": { "type": "number", "description": "x coordinate length" },
              "y": { "type": "number", "description": "y coordinate length" },
              "z": { "type": "number", "description": "z coordinate length" }
            },
            "required": ["x", "y", "z"]
          },
          "rotation": {
            "title": "foxglove.Quaternion",
            "description": "Orientation of the child frame in the parent frame (unit quaternion)",
            "type": "object",
            "properties": {
              "x": { "type": "number", "description": "x value" },
              "y": { "type": "number", "description": "y value" },
              "z": { "type": "number", "description": "z value" },
              "w": { "type": "number", "description": "w value" }
            },
            "required": ["x", "y", "z", "w"]
          }
        },
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]
      }
    }
  },
  "required": ["transforms"]
}
"#;

/// JSON Schema of `foxglove.SceneUpdate` (`/scene`, `/robot`): Foxglove's published
/// schema, as the protobuf definition in PyPI's `foxglove-sdk` maps to JSON (time as
/// `{sec, nsec}`, bytes as base64, enums as integers); `python/tests/foxglove_schemas.py`
/// derives it and `python/tests/test_scene_log.py` checks that this text still equals it.
pub const SCHEMA_SCENE_UPDATE: &str = include_str!("foxglove/SceneUpdate.json");

/// JSON Schema of `foxglove.JointStates` (`/joint_states`), derived like
/// [`SCHEMA_SCENE_UPDATE`].
pub const SCHEMA_JOINT_STATES: &str = include_str!("foxglove/JointStates.json");
