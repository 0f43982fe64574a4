//! Code shared by the integration tests (and, through `#[path]`, by the examples).

pub mod inverse;
