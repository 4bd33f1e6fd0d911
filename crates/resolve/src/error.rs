//! Errors for input a resolver cannot work with (unknown ids, wrong sizes, non-finite numbers).
//! A collision that cannot be evaded is not an error: it is an empty candidate list with refusals.

/// What is wrong with a resolution request.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ResolveError {
    /// A body index is outside the scene.
    #[error("body #{index} does not exist; the scene has {bodies} bodies")]
    UnknownBody {
        /// The index given.
        index: u32,
        /// Number of bodies in the scene.
        bodies: usize,
    },
    /// An object index is outside the scene.
    #[error("object #{index} does not exist; the scene has {objects} objects")]
    UnknownObject {
        /// The index given.
        index: u32,
        /// Number of objects in the scene.
        objects: usize,
    },
    /// The state does not have one entry per body.
    #[error("the state has {got} entries for a scene with {expected} bodies; give one per body (index = BodyId)")]
    StateSize {
        /// Number of bodies.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// The status list does not have one entry per body.
    #[error(
        "the deck has {got} body statuses for a scene with {expected} bodies; give one per body"
    )]
    StatusSize {
        /// Number of bodies.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// The rows were built for a different scene.
    #[error("the rows were built for {got} bodies but the scene has {expected}; derive them from this scene")]
    RowsSize {
        /// Number of bodies in the scene.
        expected: usize,
        /// Number the rows were built for.
        got: usize,
    },
    /// A time, position or margin is NaN or infinite (or a margin is negative).
    #[error("{what} must be a finite number, got {value}")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The obstacle is the moving body itself, one of its parents or one of its children.
    #[error("{body} cannot be blocked by {obstacle}: they ride on each other and never collide")]
    RelatedObstacle {
        /// The moving body.
        body: String,
        /// The obstacle.
        obstacle: String,
    },
}
