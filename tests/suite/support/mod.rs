//! Shared by the runner's integration tests.
#![allow(dead_code)]

pub mod dataset;
pub mod vlm_server;
