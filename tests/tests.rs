//! All integration tests, in one binary.
mod cache;
mod common;
mod config_errors;
mod explain;
mod panels;
