//! The controller-facing segment format of thesis §2.4.7 "Interpolation Formula".
//!
//! Motion controllers do not get sampled positions; they get one small record per polynomial piece
//! and evaluate it themselves (thesis Algorithm 1). This type is the plain-data contract between
//! the smoothing crate (which produces it) and the dispatch crate (which queues it on controllers).

use serde::{Deserialize, Serialize};

/// One queued motion-controller segment on one axis.
///
/// The axis position relative to where the segment starts is
/// `p(x) = b·x + c·x² + d·x³` for `x ∈ [0, domain_end]` (the thesis' offset `a` is omitted because
/// segments are relative), and `x` advances by `step_width` per second, so the segment lasts
/// `domain_end / step_width` seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InterpolationSegment {
    /// Linear coefficient.
    pub b: f64,
    /// Quadratic coefficient.
    pub c: f64,
    /// Cubic coefficient.
    pub d: f64,
    /// Largest parameter value the controller evaluates (`D_e`); the domain starts at 0.
    pub domain_end: f64,
    /// Parameter advance per second (`S_w`).
    pub step_width: f64,
}

impl InterpolationSegment {
    /// Duration of the segment in seconds: `domain_end / step_width`.
    pub fn duration(&self) -> f64 {
        self.domain_end / self.step_width
    }

    /// Position offset from the segment start at parameter `x`.
    pub fn offset_at(&self, x: f64) -> f64 {
        ((self.d * x + self.c) * x + self.b) * x
    }
}
