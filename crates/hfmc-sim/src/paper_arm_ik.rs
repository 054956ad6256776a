//! The paper arm's closed-form inverse kinematics: moved to [`crate::paper::closed_form`]
//! (this path is kept for existing callers).

pub use crate::paper::closed_form::{PaperArmReference, paper_arm_ik};
