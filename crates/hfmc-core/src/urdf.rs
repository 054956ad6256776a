//! URDF loading (in progress).
