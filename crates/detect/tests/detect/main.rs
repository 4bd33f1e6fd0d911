//! Integration tests of gantry-detect in one binary (keeps link times down): named scenarios, property
//! tests against dense sampling and closed forms, agreement with parry3d's time of impact, and
//! carried objects.

mod carry;
mod common;
mod named;
mod parry;
mod props;
