//! The integration tests, one binary (ripgrep style).

mod common;
mod determinism;
mod functions;
mod refine;
mod validation;
