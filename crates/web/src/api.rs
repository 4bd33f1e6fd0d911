//! The JSON API (`/api/…`, documented with examples in `docs/api.md`): the engine's Move Method
//! and Move Result (thesis §3.1.1, §3.1.14) over HTTP, for lab programs in any language and for the
//! tools' pages.
//!
//! Handlers are thin: each reads its input, calls one [`LiveEngine`] method and maps the answer to
//! JSON or the refusal to an [`ApiError`]. Engine calls that take its lock and may plan run on
//! Tokio's blocking pool, so a long plan never stalls the event stream or other clients.

use std::time::Duration;

use axum::extract::rejection::JsonRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, put};
use axum::{Json, Router};
use gantry_engine::{LiveEngine, StatementId};
use gantry_geometry::Aabb;
use gantry_spline::{parse_points, CubicSpline};
use serde::Deserialize;
use serde_json::{json, Value};

use crate::events;
use crate::json::{self, Move};
use crate::{ApiError, Service};

/// The longest a client may ask `GET /api/moves/{id}?wait=` to wait (s).
pub const MAX_WAIT: f64 = 300.0;

/// Every API route, with the service as state.
pub fn router(service: Service) -> Router {
    Router::new()
        .route("/api", get(index))
        .route("/api/scene", get(scene))
        .route("/api/state", get(state))
        .route("/api/paths", get(paths))
        .route("/api/moves", get(list_moves).post(submit))
        .route("/api/moves/{id}", get(one_move))
        .route("/api/moves/{id}/pause", post(pause))
        .route("/api/moves/{id}/resume", post(resume))
        .route("/api/moves/{id}/abort", post(abort))
        .route("/api/objects/{id}", put(update_object))
        .route("/api/spline", post(spline))
        .route("/api/report", get(report))
        .route("/api/report/executed", get(executed_report))
        .route("/api/events", get(events::stream))
        .route("/api/{*rest}", axum::routing::any(unknown_route))
        .method_not_allowed_fallback(method_not_allowed)
        .with_state(service)
}

type ApiResult = Result<Response, ApiError>;

/// Runs a blocking engine call off the runtime's threads.
async fn blocking<R: Send + 'static>(
    service: &Service,
    f: impl FnOnce(&LiveEngine) -> R + Send + 'static,
) -> Result<R, ApiError> {
    let s = service.clone();
    tokio::task::spawn_blocking(move || f(s.live()))
        .await
        .map_err(|e| {
            ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                "internal",
                format!("the engine call did not finish: {e}"),
            )
        })
}

/// A JSON body, or the reason it is not one as an [`ApiError`] (400, 413 or 415).
fn body<T>(b: Result<Json<T>, JsonRejection>) -> Result<T, ApiError> {
    b.map(|Json(v)| v).map_err(|r| {
        let status = r.status();
        let kind = match status {
            StatusCode::PAYLOAD_TOO_LARGE => "too_large",
            StatusCode::UNSUPPORTED_MEDIA_TYPE => "media_type",
            _ => "bad_json",
        };
        let mut message = r.body_text();
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            message = format!(
                "the request body is larger than {} bytes",
                crate::BODY_LIMIT
            );
        } else if status == StatusCode::UNSUPPORTED_MEDIA_TYPE {
            message = "send the body as JSON with `Content-Type: application/json`".into();
        }
        ApiError::new(status, kind, message)
    })
}

async fn index() -> Json<Value> {
    Json(json!({
        "service": "gantry",
        "version": env!("CARGO_PKG_VERSION"),
        "docs": "docs/api.md",
        "routes": [
            "GET /api/scene", "GET /api/state", "GET /api/paths",
            "GET /api/moves", "POST /api/moves", "GET /api/moves/{id}[?wait=SECONDS]",
            "POST /api/moves/{id}/pause", "POST /api/moves/{id}/resume", "POST /api/moves/{id}/abort",
            "PUT /api/objects/{id}", "POST /api/spline",
            "GET /api/report", "GET /api/report/executed", "GET /api/events"
        ],
        "tools": ["/viewer", "/move", "/spline"],
    }))
}

async fn scene(State(service): State<Service>) -> Json<Value> {
    Json(json::scene(service.live().engine().scene()))
}

async fn state(State(service): State<Service>) -> ApiResult {
    let view = blocking(&service, |live| live.view()).await?;
    Ok(Json(view).into_response())
}

async fn paths(State(service): State<Service>) -> ApiResult {
    let paths = blocking(&service, |live| live.planned_paths(events::PATH_POINTS)).await?;
    Ok(Json(paths).into_response())
}

async fn list_moves(State(service): State<Service>) -> ApiResult {
    let moves = blocking(&service, json::moves).await?;
    Ok(Json(json!({ "moves": moves })).into_response())
}

/// `POST /api/moves` body.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Submit {
    /// One request (a `;` group), as for `gantry plan`.
    request: String,
}

async fn submit(
    State(service): State<Service>,
    b: Result<Json<Submit>, JsonRejection>,
) -> ApiResult {
    let Submit { request } = body(b)?;
    let moves = blocking(&service, move |live| {
        live.submit(&request).map(|handles| {
            handles
                .iter()
                .map(|h| Move::of(live, h.id(), h.request().to_owned(), h.status()))
                .collect::<Vec<_>>()
        })
    })
    .await??;
    Ok((StatusCode::CREATED, Json(json!({ "moves": moves }))).into_response())
}

/// A move id from the path: a whole number.
fn move_id(raw: &str) -> Result<StatementId, ApiError> {
    raw.parse::<u64>().map(StatementId).map_err(|_| {
        ApiError::bad_request(
            "bad_id",
            format!(
                "`{raw}` is not a move id; ids are whole numbers as `POST /api/moves` returns them"
            ),
        )
    })
}

/// `?wait=SECONDS` of `GET /api/moves/{id}`.
#[derive(Deserialize)]
struct Wait {
    wait: Option<String>,
}

async fn one_move(
    State(service): State<Service>,
    Path(raw): Path<String>,
    Query(q): Query<Wait>,
) -> ApiResult {
    let id = move_id(&raw)?;
    let wait = match q.wait.as_deref() {
        None => 0.0,
        Some(w) => match w.parse::<f64>() {
            Ok(s) if s.is_finite() && s >= 0.0 => s.min(MAX_WAIT),
            _ => {
                return Err(ApiError::bad_request(
                    "bad_wait",
                    format!("`wait={w}` must be a number of seconds from 0 to {MAX_WAIT}"),
                ))
            }
        },
    };
    let handle = blocking(&service, move |live| live.handle(id))
        .await?
        .ok_or_else(|| ApiError::not_found(format!("there is no {id}")))?;
    if wait > 0.0 {
        // The handle is the engine's Move Result; awaiting it blocks nothing.
        let _ = tokio::time::timeout(Duration::from_secs_f64(wait), handle.clone()).await;
    }
    let m = blocking(&service, move |live| {
        Move::of(live, id, handle.request().to_owned(), handle.status())
    })
    .await?;
    Ok(Json(m).into_response())
}

async fn control(
    service: Service,
    raw: String,
    act: fn(&LiveEngine, StatementId) -> Result<(), gantry_engine::EngineError>,
) -> ApiResult {
    let id = move_id(&raw)?;
    let m = blocking(&service, move |live| {
        let handle = live
            .handle(id)
            .ok_or_else(|| ApiError::not_found(format!("there is no {id}")))?;
        act(live, id)?;
        Ok::<_, ApiError>(Move::of(
            live,
            id,
            handle.request().to_owned(),
            handle.status(),
        ))
    })
    .await??;
    Ok(Json(m).into_response())
}

async fn pause(State(service): State<Service>, Path(raw): Path<String>) -> ApiResult {
    control(service, raw, LiveEngine::pause).await
}

async fn resume(State(service): State<Service>, Path(raw): Path<String>) -> ApiResult {
    control(service, raw, LiveEngine::resume).await
}

async fn abort(State(service): State<Service>, Path(raw): Path<String>) -> ApiResult {
    control(service, raw, LiveEngine::abort).await
}

/// `PUT /api/objects/{id}` body: the object's new box.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectBox {
    min: [f64; 3],
    max: [f64; 3],
}

async fn update_object(
    State(service): State<Service>,
    Path(name): Path<String>,
    b: Result<Json<ObjectBox>, JsonRejection>,
) -> ApiResult {
    let ObjectBox { min, max } = body(b)?;
    let scene = service.live().engine().scene();
    if scene.object_id(&name).is_none() {
        return Err(ApiError::not_found(format!(
            "there is no object `{name}`; `GET /api/scene` lists them"
        )));
    }
    let aabb = Aabb { min, max };
    if !aabb.is_valid() {
        return Err(ApiError::bad_request(
            "bad_box",
            "the box must be finite with min <= max on every axis",
        ));
    }
    let conflicts = blocking(&service, move |live| live.update_object(&name, aabb))
        .await?
        .map_err(|e| match ApiError::from(e) {
            // The object exists and the box is valid: what is left is the deck's state (a
            // carried object cannot be changed from outside).
            e if e.kind == "unsupported" => ApiError {
                status: StatusCode::CONFLICT,
                kind: "conflict",
                ..e
            },
            e => e,
        })?;
    let conflicts: Vec<Value> = conflicts
        .into_iter()
        .map(|c| json!({"body": c.body, "at": c.at, "reason": c.to_string()}))
        .collect();
    let answer = json!({ "conflicts": conflicts });
    service.hub().touch();
    service.hub().send("object", &answer);
    Ok(Json(answer).into_response())
}

/// `POST /api/spline` body: the points as the command line reads them (`"0,0 1,1 5,1"`) or as
/// pairs (`[[0,0],[1,1]]`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SplineInput {
    points: Points,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Points {
    Text(String),
    Pairs(Vec<[f64; 2]>),
}

async fn spline(b: Result<Json<SplineInput>, JsonRejection>) -> ApiResult {
    let input = body(b)?;
    let points: Vec<(f64, f64)> = match input.points {
        Points::Text(t) => parse_points(&t).map_err(|e| ApiError::from_spline(&e))?,
        Points::Pairs(p) => p.into_iter().map(|[x, y]| (x, y)).collect(),
    };
    let s = CubicSpline::natural(&points).map_err(|e| ApiError::from_spline(&e))?;
    Ok(Json(json::spline(&points, &s)).into_response())
}

async fn report(State(service): State<Service>) -> ApiResult {
    let r = blocking(&service, |live| live.report()).await?;
    Ok(Json(r).into_response())
}

async fn executed_report(State(service): State<Service>) -> ApiResult {
    let r = blocking(&service, |live| live.executed_report()).await??;
    Ok(Json(r).into_response())
}

async fn unknown_route(uri: axum::http::Uri) -> ApiError {
    ApiError::not_found(format!(
        "no API route `{}`; `GET /api` lists them",
        uri.path()
    ))
}

async fn method_not_allowed(method: axum::http::Method, uri: axum::http::Uri) -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method",
        format!(
            "`{method} {}` is not a route; `GET /api` lists the routes with their methods",
            uri.path()
        ),
    )
}
