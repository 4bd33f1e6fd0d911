//! The crate's one integration-test binary (one link on a 2-core machine); each module covers one area.

mod axes;
mod cli;
mod controller;
mod csi;
mod route;
