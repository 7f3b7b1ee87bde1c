//! The MDE module: depth arrays, estimators, depth matrix and depth map.

pub mod npz;
