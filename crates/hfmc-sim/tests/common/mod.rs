pub mod cartesian;
pub mod robots;
pub mod surfaces;
pub mod tasks;
