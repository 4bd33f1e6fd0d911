//! Why the service could not start ([`WebError`]) and why one API request was refused
//! ([`ApiError`]).
//!
//! Every refusal reaches the client as JSON with an HTTP status that says whose fault it is: 4xx
//! for the request (with a message saying what to change), 5xx only for the engine's own defects.
//! A request-language error keeps its structure (message, byte span, column, caret line), so a
//! client can underline the offending token itself, as the Move Tool does.

use std::net::SocketAddr;

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use gantry_dsl::RequestError;
use gantry_engine::EngineError;
use gantry_spline::SplineError;
use serde::Serialize;

/// Why the service could not start or stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WebError {
    /// The address is not loopback and remote access was not asked for.
    #[error("refusing to listen on {addr}: it is not a loopback address, and whoever reaches the service can move the arms; pass --allow-remote to serve other machines anyway, or use 127.0.0.1")]
    NotLoopback {
        /// The address asked for.
        addr: SocketAddr,
    },
    /// The address could not be bound.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The speed-up factor of the clock is invalid.
    #[error("invalid speed: {0}")]
    Speed(String),
    /// The engine refused the scene or its controllers.
    #[error("the engine cannot run this scene: {0}")]
    Engine(EngineError),
    /// The async runtime or the server failed.
    #[error("server: {0}")]
    Runtime(std::io::Error),
}

/// One refused API request: its HTTP status and the JSON body `{"error": {...}}`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ApiError {
    /// The HTTP status.
    #[serde(serialize_with = "status_code")]
    pub status: StatusCode,
    /// A short machine-readable kind: `request`, `unreachable`, `unsupported`, `conflict`,
    /// `not_found`, `bad_json`, `too_large`, `spline`, `internal`, …
    pub kind: &'static str,
    /// What is wrong and how to fix it, in one line.
    pub message: String,
    /// For request-language errors: where, in the request text.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub caret: Option<Box<Caret>>,
    /// For spline errors: which [`SplineError`] it was (`too_few_points`, `duplicate_x`, …).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<&'static str>,
}

/// Where a request-language error is: the token under the caret.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Caret {
    /// The request text as sent.
    pub request: String,
    /// Byte range of the offending token.
    pub start: usize,
    /// End of the byte range (exclusive).
    pub end: usize,
    /// The line of the request the token is on (1-based).
    pub line: usize,
    /// Column of the token in characters (0-based), for drawing the caret.
    pub column: usize,
    /// Width of the token in characters (at least 1).
    pub width: usize,
    /// The whole message as the command line prints it: message, line, caret.
    pub text: String,
}

fn status_code<S: serde::Serializer>(s: &StatusCode, ser: S) -> Result<S::Ok, S::Error> {
    ser.serialize_u16(s.as_u16())
}

impl ApiError {
    /// An error with a status, a kind and a message.
    pub fn new(status: StatusCode, kind: &'static str, message: impl Into<String>) -> ApiError {
        ApiError {
            status,
            kind,
            message: message.into(),
            caret: None,
            reason: None,
        }
    }

    /// 404: no such move, object or route.
    pub fn not_found(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::NOT_FOUND, "not_found", message)
    }

    /// 400: the body or a parameter is malformed.
    pub fn bad_request(kind: &'static str, message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::BAD_REQUEST, kind, message)
    }

    /// A request-language error: 400 with the caret.
    pub fn from_request(e: &RequestError) -> ApiError {
        let text = e.text();
        let start = floor_boundary(text, e.span.start());
        let end = floor_boundary(text, e.span.end().max(start));
        let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
        ApiError {
            caret: Some(Box::new(Caret {
                request: text.to_owned(),
                start,
                end,
                line: text[..start].matches('\n').count() + 1,
                column: text[line_start..start].chars().count(),
                width: text[start..end.min(line_end)].chars().count().max(1),
                text: e.to_string(),
            })),
            ..ApiError::bad_request("request", e.kind.to_string())
        }
    }

    /// A spline error: 400 with the variant's name.
    pub fn from_spline(e: &SplineError) -> ApiError {
        let reason = match e {
            SplineError::TooFewPoints { .. } => "too_few_points",
            SplineError::NonFinitePoint { .. } => "non_finite_point",
            SplineError::DuplicateX { .. } => "duplicate_x",
            SplineError::InvalidPoint { .. } => "invalid_point",
            _ => "invalid",
        };
        ApiError {
            reason: Some(reason),
            ..ApiError::bad_request("spline", e.to_string())
        }
    }
}

impl From<EngineError> for ApiError {
    /// Whose fault an engine refusal is: the request's (400), the deck's as it is now (422: the
    /// request is well formed but cannot be carried out), the move's state (409), or the engine's
    /// (500).
    fn from(e: EngineError) -> ApiError {
        match &e {
            EngineError::Request(r) => ApiError::from_request(r),
            EngineError::Unreachable { .. } => ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "unreachable",
                e.to_string(),
            ),
            // The kind keeps its first name, which clients know.
            EngineError::Refused { .. } => ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "unsupported",
                e.to_string(),
            ),
            EngineError::Control { .. } | EngineError::StalePlan { .. } => {
                ApiError::new(StatusCode::CONFLICT, "conflict", e.to_string())
            }
            EngineError::TooSlow { .. } => {
                ApiError::new(StatusCode::SERVICE_UNAVAILABLE, "too_slow", e.to_string())
            }
            _ => ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status;
        (status, axum::Json(serde_json::json!({ "error": self }))).into_response()
    }
}

fn floor_boundary(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn not_loopback_names_the_flag() {
        let e = WebError::NotLoopback {
            addr: "0.0.0.0:8080".parse().expect("address"),
        };
        assert!(e.to_string().contains("--allow-remote"), "{e}");
    }
}
