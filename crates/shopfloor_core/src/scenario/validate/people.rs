//! The people's numbers: count, model, speeds and sizes, the model's parameters, their
//! appearance, their authored routes and flows, and the reward terms about them.

use crate::scenario::Scenario;

use super::{Checker, people_flows, people_routes};

pub(super) fn validate_people(c: &mut Checker, s: &Scenario) {
    let p = &s.people;
    if p.count > 10_000 {
        c.push(
            "people.count",
            format!("{} is out of range: allowed [0, 10000]", p.count),
        );
    }
    if p.model.trim().is_empty() {
        c.push("people.model", "model name is empty");
    }
    c.ordered("people.speed", p.speed, 0.0, 20.0);
    c.ordered("people.pause_s", p.pause_s, 0.0, 1e6);
    c.positive("people.radius", p.radius, 10.0);
    c.positive("people.height", p.height, 10.0);
    c.range("people.start_clearance", p.start_clearance, 0.0, 1e4);
    for (k, v) in &p.params {
        c.finite(format_args!("people.params.{k}"), *v);
    }
    validate_appearance(c, p);
    people_routes::route_numbers(c, s);
    people_flows::flow_numbers(c, s);
    c.finite("reward.person_intrusion", s.reward.person_intrusion);
    c.range(
        "reward.personal_space_m",
        s.reward.personal_space_m,
        0.0,
        100.0,
    );
}

/// `people.appearance`: sizes that fit the physics body, hue, saturation and value ranges, and
/// colours, whatever the body (a file switching to `Human` later should not meet new errors).
fn validate_appearance(c: &mut Checker, p: &crate::scenario::PeopleConfig) {
    let a = &p.appearance;
    c.ordered("people.appearance.height_m", a.height_m, 0.5, 2.5);
    let widest = (2.0 * p.radius - 0.02).max(0.0);
    if c.ordered("people.appearance.shoulder_m", a.shoulder_m, 0.1, 2.0)
        && p.radius.is_finite()
        && a.is_human()
        && a.shoulder_m.1 > widest
    {
        c.push(
            "people.appearance.shoulder_m.1",
            format!(
                "{} is out of range: allowed [0.1, {widest:.2}] (the body's diameter 2 people.radius = {} m less 2 cm, so the camera shows nothing the physics body does not hold)",
                a.shoulder_m.1,
                2.0 * p.radius
            ),
        );
    }
    let cl = &a.clothing;
    if cl.hue_deg.is_empty() && cl.pinned.is_none() {
        c.push(
            "people.appearance.clothing.hue_deg",
            "no hue range: give at least one, e.g. [(0.0, 360.0)], or pin the colours",
        );
    }
    for (i, h) in cl.hue_deg.iter().enumerate() {
        c.ordered(
            format_args!("people.appearance.clothing.hue_deg[{i}]"),
            *h,
            0.0,
            360.0,
        );
    }
    c.ordered(
        "people.appearance.clothing.saturation",
        cl.saturation,
        0.0,
        1.0,
    );
    c.ordered("people.appearance.clothing.value", cl.value, 0.0, 1.0);
    let mut colour = |field: String, rgb: crate::scenario::Rgb| {
        for (k, v) in rgb.to_array().iter().enumerate() {
            c.range(format_args!("{field}.{k}"), *v as f64, 0.0, 1.0);
        }
    };
    if let Some((top, legs)) = cl.pinned {
        colour("people.appearance.clothing.pinned.0".into(), top);
        colour("people.appearance.clothing.pinned.1".into(), legs);
    }
    for (i, s) in a.skin.iter().enumerate() {
        colour(format!("people.appearance.skin[{i}]"), *s);
    }
    if a.skin.is_empty() {
        c.push(
            "people.appearance.skin",
            "no skin tone: give at least one colour",
        );
    }
}
