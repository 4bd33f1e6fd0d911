//! gantry-dsl: the move-request language of thesis §3.1.3 (grammar `E → E;E | C R`).
//!
//! Two stages, so that syntax and meaning fail separately and every error points at its token:
//!
//! 1. [`parse`] turns text into an [`ast::Group`] with byte spans, knowing nothing about devices.
//! 2. [`resolve`] checks that group against a [`Catalogue`] (which bodies exist, which axes they can
//!    move, where they are, how far they reach) and yields [`MoveRequest`]s with absolute targets in
//!    the internal unit (relative forms `x+=`/`x-=` applied to the current position, thesis P-T02/P-T03).
//!
//! Every failure is a [`RequestError`] whose `Display` shows the input with a caret under the
//! offending token. No input makes either stage panic.
//!
//! ```
//! use gantry_dsl::{parse, resolve, Action, Catalogue, BodyHandle, ObjectHandle, RequestConfig};
//! use gantry_units::Axis;
//!
//! /// One arm that moves on x and y between 0 and 1000 mm, at the origin.
//! struct OneArm;
//! impl Catalogue for OneArm {
//!     fn body(&self, name: &str) -> Option<BodyHandle> { (name == "arm").then_some(BodyHandle(0)) }
//!     fn body_names(&self) -> Vec<String> { vec!["arm".into()] }
//!     fn object(&self, _: &str) -> Option<ObjectHandle> { None }
//!     fn object_names(&self) -> Vec<String> { vec![] }
//!     fn movable_axes(&self, _: BodyHandle) -> [bool; 3] { [true, true, false] }
//!     fn position(&self, _: BodyHandle) -> [f64; 3] { [0.0; 3] }
//!     fn reach(&self, _: BodyHandle, _: Axis) -> [f64; 2] { [0.0, 1000.0] }
//! }
//!
//! let text = "move arm x=30cm y+=2cm";
//! let group = parse(text).unwrap();
//! let requests = resolve(&group, text, &OneArm, &RequestConfig::default()).unwrap();
//! match &requests[0].action {
//!     Action::Move { targets, .. } => assert_eq!(*targets, [Some(300.0), Some(20.0), None]),
//!     other => panic!("{other:?}"),
//! }
//!
//! // A volume where a length belongs: the error points at `5ml` with a caret.
//! let bad = "move arm x=5ml";
//! let err = resolve(&parse(bad).unwrap(), bad, &OneArm, &RequestConfig::default()).unwrap_err();
//! assert!(err.to_string().contains("x=5ml"));
//! ```

pub mod ast;
mod catalogue;
mod error;
mod lexer;
mod parser;
mod resolver;

pub use catalogue::{BodyHandle, Catalogue, ObjectHandle, WellGrid};
pub use error::{ErrorKind, RequestError};
pub use parser::parse;
pub use resolver::{
    resolve, Action, MoveRequest, MoveRequests, RequestConfig, AT_CENTRE, INLINE_REQUESTS,
};

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
