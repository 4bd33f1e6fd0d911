//! Integration tests of gantry-detect in one binary (keeps link times down): named scenarios, property
//! tests against dense sampling and closed forms, and agreement with parry3d's time of impact.

mod common;
mod named;
mod parry;
mod props;
