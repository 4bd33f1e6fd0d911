//! Thesis test plan §9.2.1 (UC-T01..UC-T05): metric conversions, each to 1e-9 relative.

use gantry_units::{Length, LengthUnit, LengthUnit::*};

/// Asserts `value from` = `expected to`, to 1e-9 relative.
fn check(value: f64, from: LengthUnit, expected: f64, to: LengthUnit) {
    let got = Length::new(value, from).in_unit(to);
    let rel = ((got - expected) / expected).abs();
    assert!(
        rel <= 1e-9,
        "{value}{from} = {got}{to}, expected {expected}{to} (relative error {rel:e})"
    );
}

#[test]
fn uc_t01_basic_conversions() {
    check(1.0, Km, 1000.0, M);
    check(1.0, M, 10.0, Dm);
    check(1.0, Dm, 10.0, Cm);
    check(1.0, Cm, 10.0, Mm);
    // The thesis prints "1m = 1000µm"; that is an erratum: 1 m = 1,000,000 µm (and 1 mm = 1000 µm).
    check(1.0, M, 1_000_000.0, Um);
    check(1.0, Mm, 1000.0, Um);
}

#[test]
fn uc_t02_km_conversions() {
    check(2.0, Km, 2000.0, M);
    check(0.5, Km, 500.0, M);
    check(10.0, Km, 100_000.0, Dm);
    check(0.3, Km, 30_000.0, Cm);
    check(1.4, Km, 1_400_000.0, Mm);
    check(0.1, Km, 100_000_000.0, Um);
}

#[test]
fn uc_t03_m_conversions() {
    check(2.0, M, 0.002, Km);
    check(10.0, M, 100.0, Dm);
    check(0.3, M, 30.0, Cm);
    check(1.4, M, 1400.0, Mm);
    check(0.1, M, 100_000.0, Um);
}

#[test]
fn uc_t04_dm_conversions() {
    check(2.0, Dm, 0.0002, Km);
    check(10.0, Dm, 1.0, M);
    check(0.3, Dm, 3.0, Cm);
    check(1.4, Dm, 140.0, Mm);
    check(0.1, Dm, 10_000.0, Um);
}

#[test]
fn uc_t05_cm_conversions() {
    check(2.0, Cm, 0.00002, Km);
    check(10.0, Cm, 0.1, M);
    check(0.3, Cm, 0.03, Dm);
    check(1.4, Cm, 14.0, Mm);
    check(0.1, Cm, 1000.0, Um);
}

#[test]
fn round_trip_through_every_unit_pair() {
    for a in LengthUnit::ALL {
        for b in LengthUnit::ALL {
            let v = 123.456;
            let there = Length::new(v, a).in_unit(b);
            let back = Length::new(there, b).in_unit(a);
            assert!(((back - v) / v).abs() < 1e-12, "{a} -> {b} -> {a}: {back}");
        }
    }
}
