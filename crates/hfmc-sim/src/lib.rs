//! hfmc-sim
