//! hfmc
