//! Bounded work: budgets end every search with a clear error, loops end, and bad inputs are
//! rejected with errors rather than panics.
