//! Lazy waypoint map.
