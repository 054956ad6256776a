pub mod robots;
pub mod surfaces;
