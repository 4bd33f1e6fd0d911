//! Integration tests of gantry-detect in one binary (keeps link times down): named scenarios, property
//! tests against dense sampling and closed forms, agreement with parry3d's time of impact, and
//! carried objects, and the numerical policy (touching, contacts a few ulps deep, grazing roots).

mod carry;
mod common;
mod named;
mod numerics;
mod openings;
mod parry;
mod props;
