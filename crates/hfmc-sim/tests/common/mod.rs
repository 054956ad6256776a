pub mod robots;
pub mod surfaces;
pub mod tasks;
