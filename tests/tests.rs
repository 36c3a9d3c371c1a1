//! All integration tests, in one binary.
mod cache;
mod config_errors;
