//! ROS map_server maps as a scenario's static world: maps written by the tests (PGM and PNG),
//! boxes that cover exactly the occupied cells, map_server's thresholds and `negate`, the origin
//! and row order, a robot driving into a map wall, validation and file errors that name the
//! field, content hashes that follow the map's content, overrides, and the shipped example
//! (`scenarios/factory_map.ron`), which must match its generator below.
//!
//! Rewrite the example map after changing the generator with
//! `SHOPFLOOR_WRITE_MAPS=1 cargo test --workspace --test ros_map shipped_example_map`.

use std::path::{Path, PathBuf};
use std::process::Command;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shopfloor::core::floor_map::FloorMap;
use shopfloor::core::prelude::*;
use shopfloor::core::ros_map::{CellRect, CellState, UnknownCells, load_map, merge_cells};
use shopfloor::core::scenario::overrides::apply_ron_overrides;
use shopfloor::core::scenario::{Issue, ScenarioError};

/// A binary PGM of `width x height` pixels, `value(column, row_from_top)`.
fn pgm(width: usize, height: usize, value: impl Fn(usize, usize) -> u8) -> Vec<u8> {
    let mut out =
        format!("P5\n# written by tests/ros_map.rs\n{width} {height}\n255\n").into_bytes();
    for row in 0..height {
        for col in 0..width {
            out.push(value(col, row));
        }
    }
    out
}

/// A PNG of the same picture, with `channels` 1 (grey), 3 (RGB) or 4 (RGBA, opaque).
fn png(
    width: usize,
    height: usize,
    channels: usize,
    value: impl Fn(usize, usize) -> u8,
) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
    enc.set_color(match channels {
        1 => png::ColorType::Grayscale,
        3 => png::ColorType::Rgb,
        _ => png::ColorType::Rgba,
    });
    enc.set_depth(png::BitDepth::Eight);
    let mut data = Vec::new();
    for row in 0..height {
        for col in 0..width {
            let v = value(col, row);
            data.extend(std::iter::repeat_n(v, channels.min(3)));
            if channels == 4 {
                data.push(255);
            }
        }
    }
    let mut w = enc.write_header().unwrap();
    w.write_image_data(&data).unwrap();
    w.finish().unwrap();
    out
}

struct Yaml<'a> {
    image: &'a str,
    resolution: f64,
    origin: (f64, f64),
    negate: bool,
    occupied: f64,
    free: f64,
    mode: &'a str,
}

impl Default for Yaml<'_> {
    fn default() -> Self {
        Yaml {
            image: "map.pgm",
            resolution: 0.1,
            origin: (0.0, 0.0),
            negate: false,
            occupied: 0.65,
            free: 0.196,
            mode: "trinary",
        }
    }
}

impl Yaml<'_> {
    fn text(&self) -> String {
        format!(
            "image: {}\nresolution: {}\norigin: [{}, {}, 0.0]\nnegate: {}\n\
             occupied_thresh: {}\nfree_thresh: {}\nmode: {}\n",
            self.image,
            self.resolution,
            self.origin.0,
            self.origin.1,
            u8::from(self.negate),
            self.occupied,
            self.free,
            self.mode
        )
    }
}

/// Writes `name.yaml` and its image into `dir`; returns the YAML path.
fn write_map(dir: &Path, name: &str, yaml: &Yaml, image: &[u8]) -> PathBuf {
    std::fs::write(dir.join(yaml.image), image).unwrap();
    let p = dir.join(format!("{name}.yaml"));
    std::fs::write(&p, yaml.text()).unwrap();
    p
}

/// A scenario on a `size` floor with the map `yaml` (as written in the file), one gate near
/// the left edge facing -x (the robot, at (2, 3) heading +x, drives away from it); written to
/// `file` and loaded.
fn scenario_text(size: (f64, f64), yaml: &str, extra: &str) -> String {
    format!(
        r#"(
            floor: (size: ({}, {})),
            map: Some((yaml: "{yaml}", height: 2.0, colour: (0.9, 0.2, 0.2))),
            gates: [(name: "entry", posts: ((1.8, 4.0), (1.8, 5.5)), colour: (0.0, 1.0, 0.0))],
            robot: (start: Pose(position: (2.0, 3.0), heading_deg: 0.0)),
            {extra}
        )"#,
        size.0, size.1
    )
}

fn load(dir: &Path, file: &str, text: &str) -> Result<Scenario, ScenarioError> {
    let p = dir.join(file);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(&p, text).unwrap();
    Scenario::from_path(&p)
}

fn issues(r: Result<Scenario, ScenarioError>) -> Vec<Issue> {
    match r {
        Err(ScenarioError::Invalid { issues, .. }) => issues,
        Err(e) => panic!("expected an invalid scenario, got {e}"),
        Ok(_) => panic!("expected an invalid scenario, it loaded"),
    }
}

/// A 10 m x 6 m map at 0.1 m: free, with a wall across at x in [6.0, 6.2).
fn wall_map(col: usize, _row: usize) -> u8 {
    if (60..62).contains(&col) { 0 } else { 254 }
}

#[test]
fn boxes_cover_exactly_the_occupied_cells() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for density in [0.05, 0.3, 0.6, 0.95] {
        for _ in 0..20 {
            let (w, h) = (rng.random_range(1..40), rng.random_range(1..40));
            let grid: Vec<bool> = (0..w * h).map(|_| rng.random_bool(density)).collect();
            let rects = merge_cells(&grid, w, h);
            let mut cover = vec![0u32; w * h];
            for r in &rects {
                assert!(r.width > 0 && r.height > 0 && r.x + r.width <= w && r.y + r.height <= h);
                for y in r.y..r.y + r.height {
                    for x in r.x..r.x + r.width {
                        cover[y * w + x] += 1;
                    }
                }
            }
            for k in 0..w * h {
                assert_eq!(cover[k], u32::from(grid[k]), "cell {k} of a {w} x {h} grid");
            }
            assert!(rects.len() <= grid.iter().filter(|&&o| o).count());
        }
    }
}

#[test]
fn known_rectangles_come_back_exactly_with_the_origin_applied() {
    let dir = tempfile::tempdir().unwrap();
    // (column, row from the top, width, height) of three separate black rectangles.
    let drawn = [(2, 3, 10, 2), (20, 10, 3, 12), (30, 25, 5, 5)];
    let image = pgm(40, 30, |c, r| {
        let inside = drawn
            .iter()
            .any(|&(x, y, w, h)| c >= x && c < x + w && r >= y && r < y + h);
        if inside { 0 } else { 254 }
    });
    let yaml = Yaml {
        resolution: 0.25,
        origin: (1.0, 2.0),
        ..Yaml::default()
    };
    let grid = load_map(
        &write_map(dir.path(), "m", &yaml, &image),
        UnknownCells::Occupied,
    )
    .unwrap();
    assert_eq!((grid.width, grid.height), (40, 30));
    let mut expected: Vec<CellRect> = drawn
        .iter()
        .map(|&(x, y, width, height)| CellRect {
            x,
            y: 30 - y - height,
            width,
            height,
        })
        .collect();
    let mut got = grid.rects.clone();
    let key = |r: &CellRect| (r.y, r.x);
    expected.sort_by_key(key);
    got.sort_by_key(key);
    assert_eq!(got, expected);
    // The top-left rectangle (rows 3..5 from the top) is the highest in y.
    let top = grid.rects.iter().find(|r| r.x == 2).unwrap();
    assert_eq!(
        grid.rect_bounds(top),
        ((1.5, 2.0 + 25.0 * 0.25), (4.0, 2.0 + 27.0 * 0.25))
    );
    assert_eq!(grid.extent(), ((1.0, 2.0), (11.0, 9.5)));
    // The floor map has one solid per box, at the same place.
    let s = load(
        dir.path(),
        "s.ron",
        &scenario_text((12.0, 10.0), "m.yaml", ""),
    )
    .unwrap();
    let map = FloorMap::from_scenario(&s);
    let boxes: Vec<_> = map
        .solids
        .iter()
        .filter(|s| matches!(s.kind, SolidKind::Map(_)))
        .collect();
    assert_eq!(boxes.len(), 3);
    let (lo, hi) = boxes[0].footprint.aabb();
    let want = grid.rect_bounds(&grid.rects[0]);
    assert!((lo.x - want.0.0).abs() < 1e-12 && (hi.y - want.1.1).abs() < 1e-12);
    assert_eq!(boxes[0].height, 2.0);
}

#[test]
fn thresholds_negate_and_unknown_cells() {
    let dir = tempfile::tempdir().unwrap();
    let values = [0u8, 100, 205, 230, 255];
    let image = pgm(5, 1, |c, _| values[c]);
    let states = |yaml: Yaml, unknown| {
        let p = write_map(dir.path(), "t", &yaml, &image);
        load_map(&p, unknown).unwrap()
    };
    use CellState::{Free as F, Occupied as O, Unknown as U};
    let g = states(Yaml::default(), UnknownCells::Occupied);
    assert_eq!(g.cells, vec![O, U, U, F, F]);
    assert_eq!(
        g.rects,
        vec![CellRect {
            x: 0,
            y: 0,
            width: 3,
            height: 1
        }]
    );
    let g = states(Yaml::default(), UnknownCells::Free);
    assert_eq!(
        g.rects,
        vec![CellRect {
            x: 0,
            y: 0,
            width: 1,
            height: 1
        }]
    );
    let negated = Yaml {
        negate: true,
        ..Yaml::default()
    };
    assert_eq!(
        states(negated, UnknownCells::Occupied).cells,
        vec![F, U, O, O, O]
    );
    let lower = Yaml {
        occupied: 0.5,
        free: 0.05,
        ..Yaml::default()
    };
    assert_eq!(
        states(lower, UnknownCells::Occupied).cells,
        vec![O, O, U, U, F]
    );
    // Scale: in-between pixels are occupied from map_server's value 50 up (p = 0.608 -> 90).
    let scale = Yaml {
        mode: "scale",
        ..Yaml::default()
    };
    assert_eq!(
        states(scale, UnknownCells::Occupied).cells,
        vec![O, O, F, F, F]
    );
}

#[test]
fn png_grey_rgb_and_rgba_read_like_the_pgm() {
    let dir = tempfile::tempdir().unwrap();
    let value = |c: usize, r: usize| [0u8, 100, 205, 254][(c * 7 + r * 3) % 4];
    let (w, h) = (23, 17);
    let base = load_map(
        &write_map(dir.path(), "pgm", &Yaml::default(), &pgm(w, h, value)),
        UnknownCells::Occupied,
    )
    .unwrap();
    for (channels, name) in [(1, "grey.png"), (3, "rgb.png")] {
        let yaml = Yaml {
            image: name,
            ..Yaml::default()
        };
        let p = write_map(dir.path(), name, &yaml, &png(w, h, channels, value));
        let g = load_map(&p, UnknownCells::Occupied).unwrap();
        assert_eq!(
            (g.cells.clone(), g.rects.clone()),
            (base.cells.clone(), base.rects.clone()),
            "{name}"
        );
        assert_ne!(g.digest, base.digest);
    }
    // Scale mode leaves alpha out of the mean, so opaque RGBA reads like grey there; trinary
    // averages it in, as map_server does (a 100 pixel becomes (3 * 100 + 255) / 4 = 138.75).
    let scale = |image| Yaml {
        image,
        mode: "scale",
        ..Yaml::default()
    };
    let grey = load_map(
        &write_map(dir.path(), "gs", &scale("gs.png"), &png(w, h, 1, value)),
        UnknownCells::Occupied,
    )
    .unwrap();
    let rgba = load_map(
        &write_map(dir.path(), "rgba", &scale("rgba.png"), &png(w, h, 4, value)),
        UnknownCells::Occupied,
    )
    .unwrap();
    assert_eq!(grey.cells, rgba.cells);
    let yaml = Yaml {
        image: "t.png",
        ..Yaml::default()
    };
    let trinary = load_map(
        &write_map(dir.path(), "t", &yaml, &png(2, 1, 4, |c, _| [0, 100][c])),
        UnknownCells::Occupied,
    )
    .unwrap();
    assert_eq!(trinary.cells, vec![CellState::Occupied, CellState::Unknown]);
}

#[test]
fn a_robot_driving_forward_hits_the_map_wall_and_the_camera_sees_it() {
    let dir = tempfile::tempdir().unwrap();
    write_map(
        dir.path(),
        "hall",
        &Yaml::default(),
        &pgm(100, 60, wall_map),
    );
    let s = load(
        dir.path(),
        "s.ron",
        &scenario_text((10.0, 6.0), "hall.yaml", ""),
    )
    .unwrap();
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    env.reset(Some(0));
    // The camera looks straight at the wall face at x = 6.0 from x = 2.15: depth 3.85 in the
    // middle of the image, labelled as a wall, in the map's colour (shaded).
    let f = env
        .world_mut()
        .query_filtered::<&shopfloor_sensors::camera::CameraFrame, bevy_ecs::prelude::With<Robot>>()
        .single(env.world())
        .unwrap()
        .clone();
    let (u, v) = (f.width as usize / 2, f.height as usize / 2);
    assert_eq!(
        f.label_at(u, v),
        shopfloor_sensors::camera::PixelLabel::Wall
    );
    assert!((f.depth[f.index(u, v)] as f64 - 3.85).abs() < 1e-4);
    let [r, g, b] = f.rgb_at(u, v);
    assert!(r > 2 * g && r > 2 * b, "the map's red: {:?}", [r, g, b]);
    let mut end = None;
    for _ in 0..200 {
        let step = env.step(0).unwrap();
        if step.terminated || step.truncated {
            end = Some(step.info.clone());
            break;
        }
    }
    let info = end.expect("the episode ends");
    let hit = info.collision.expect("a collision ends it");
    assert!(matches!(hit.other, Some(SolidKind::Map(_))), "{hit:?}");
    assert_eq!(hit.kind, CollisionKind::Wall);
    // The robot (radius 0.26) stops at the wall face x = 6.0, 3.74 m from x = 2.0.
    assert!(
        (info.path_length - 3.74).abs() < 0.06,
        "{}",
        info.path_length
    );
}

#[test]
fn a_gate_or_start_inside_occupied_cells_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    write_map(
        dir.path(),
        "hall",
        &Yaml::default(),
        &pgm(100, 60, wall_map),
    );
    let text = scenario_text((10.0, 6.0), "hall.yaml", "")
        .replace("((1.8, 4.0), (1.8, 5.5))", "((6.1, 5.5), (6.1, 4.0))");
    let found = issues(load(dir.path(), "g.ron", &text));
    assert!(
        found.iter().any(|i| i.field == "gates[0].posts.0"
            && i.message
                .contains("lies inside the map's occupied cells (map.yaml)")),
        "{found:?}"
    );
    let text = scenario_text((10.0, 6.0), "hall.yaml", "").replace(
        "Pose(position: (2.0, 3.0), heading_deg: 0.0)",
        "Region(min: (6.0, 1.0), max: (6.2, 5.0), heading_deg: (0.0, 0.0))",
    );
    let found = issues(load(dir.path(), "r.ron", &text));
    assert!(
        found
            .iter()
            .any(|i| i.field == "robot.start" && i.message.contains("the map's occupied cells")),
        "{found:?}"
    );
}

fn one_issue(r: Result<Scenario, ScenarioError>, field: &str, needle: &str) {
    let found = issues(r);
    assert!(
        found
            .iter()
            .any(|i| i.field == field && i.message.contains(needle)),
        "expected `{field}` with `{needle}`, got {found:?}"
    );
}

#[test]
fn bad_maps_are_errors_naming_the_field_or_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = |yaml: &str| scenario_text((10.0, 6.0), yaml, "");
    one_issue(
        load(d, "a.ron", &text("none.yaml")),
        "map.yaml",
        "cannot read the map file",
    );
    std::fs::write(d.join("syntax.yaml"), "image: map.pgm\nresolution: [0.1\n").unwrap();
    one_issue(load(d, "b.ron", &text("syntax.yaml")), "map.yaml", "line");
    let no_image = Yaml {
        image: "absent.pgm",
        ..Yaml::default()
    };
    std::fs::write(d.join("noimg.yaml"), no_image.text()).unwrap();
    one_issue(
        load(d, "c.ron", &text("noimg.yaml")),
        "map.yaml",
        "key `image`: cannot read",
    );
    let mut cut = pgm(100, 60, wall_map);
    cut.truncate(500);
    write_map(d, "cut", &Yaml::default(), &cut);
    one_issue(
        load(d, "d.ron", &text("cut.yaml")),
        "map.yaml",
        "truncated pixel data",
    );
    let thresholds = Yaml {
        image: "ok.pgm",
        free: 0.7,
        ..Yaml::default()
    };
    write_map(d, "thr", &thresholds, &pgm(100, 60, wall_map));
    one_issue(
        load(d, "e.ron", &text("thr.yaml")),
        "map.yaml",
        "key `free_thresh`",
    );
    write_map(
        d,
        "ok",
        &Yaml {
            image: "ok.pgm",
            ..Yaml::default()
        },
        &pgm(100, 60, wall_map),
    );
    one_issue(
        load(d, "f.ron", &scenario_text((8.0, 6.0), "ok.yaml", "")),
        "floor.size",
        "beyond the floor [0, 8] x [0, 6]",
    );
    let shifted = Yaml {
        image: "ok.pgm",
        origin: (-1.0, 0.0),
        ..Yaml::default()
    };
    std::fs::write(d.join("shifted.yaml"), shifted.text()).unwrap();
    one_issue(
        load(d, "g.ron", &text("shifted.yaml")),
        "floor.origin",
        "beyond the floor [0, 10] x [0, 6]: leave `floor.size` and `floor.origin` out",
    );
    one_issue(
        Scenario::from_ron_str(&text("ok.yaml"), "inline"),
        "map.yaml",
        "read from a string",
    );
    // Through the CLI: exit code 2 and the field, no panic.
    let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args(["run", d.join("a.ron").to_str().unwrap(), "--episodes", "1"])
        .env("SHOPFLOOR_NO_PROGRESS", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("map.yaml") && !stderr.contains("panicked"),
        "{stderr}"
    );
}

#[test]
fn the_hash_follows_the_map_content_not_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("maps")).unwrap();
    write_map(
        &d.join("maps"),
        "hall",
        &Yaml::default(),
        &pgm(100, 60, wall_map),
    );
    let a = load(
        d,
        "a.ron",
        &scenario_text((10.0, 6.0), "maps/hall.yaml", ""),
    )
    .unwrap();
    let b = load(
        d,
        "sub/b.ron",
        &scenario_text((10.0, 6.0), "../maps/hall.yaml", ""),
    )
    .unwrap();
    assert_eq!(a.content_hash(), b.content_hash());
    // The RON (what manifests store) holds the absolute path and the digest, and loads again.
    let ron = a.to_ron();
    assert!(ron.contains("digest: Some("), "{ron}");
    let back = Scenario::from_ron_str(&ron, "manifest").unwrap();
    assert_eq!(back, a);
    assert_eq!(back.content_hash(), a.content_hash());
    assert_eq!(
        FloorMap::from_scenario(&back).solids,
        FloorMap::from_scenario(&a).solids
    );
    // Another height is another world.
    let taller = load(
        d,
        "c.ron",
        &scenario_text((10.0, 6.0), "maps/hall.yaml", "").replace("height: 2.0", "height: 2.5"),
    )
    .unwrap();
    assert_ne!(taller.content_hash(), a.content_hash());
    // A changed pixel changes the hash, and the recorded RON no longer loads.
    write_map(
        &d.join("maps"),
        "hall",
        &Yaml::default(),
        &pgm(
            100,
            60,
            |c, r| if (c, r) == (5, 5) { 0 } else { wall_map(c, r) },
        ),
    );
    let changed = Scenario::from_path(d.join("a.ron")).unwrap();
    assert_ne!(changed.content_hash(), a.content_hash());
    one_issue(
        Scenario::from_ron_str(&ron, "manifest"),
        "map.digest",
        "hall.yaml",
    );
    // Moved files: the error names the path.
    std::fs::rename(d.join("maps"), d.join("moved")).unwrap();
    one_issue(
        Scenario::from_ron_str(&ron, "manifest"),
        "map.yaml",
        "hall.yaml: cannot read",
    );
}

#[test]
fn overrides_keep_or_reload_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let values = |c: usize, r: usize| {
        if (c, r) == (90, 5) {
            205
        } else {
            wall_map(c, r)
        }
    };
    write_map(dir.path(), "hall", &Yaml::default(), &pgm(100, 60, values));
    let s = load(
        dir.path(),
        "s.ron",
        &scenario_text((10.0, 6.0), "hall.yaml", ""),
    )
    .unwrap();
    let count = |s: &Scenario| {
        FloorMap::from_scenario(s)
            .solids
            .iter()
            .filter(|x| matches!(x.kind, SolidKind::Map(_)))
            .count()
    };
    assert_eq!(count(&s), 2);
    let o = apply_ron_overrides(&s, &[("map.height".into(), "3.0".into())]).unwrap();
    assert_eq!((count(&o), o.map.as_ref().unwrap().height), (2, 3.0));
    assert!(shopfloor::core::scenario::validate(&o).is_empty());
    let free = apply_ron_overrides(&s, &[("map.unknown".into(), "Free".into())]).unwrap();
    assert_eq!(count(&free), 1);
    let err =
        apply_ron_overrides(&s, &[("map.yaml".into(), "\"elsewhere.yaml\"".into())]).unwrap_err();
    assert!(err.to_string().contains("map.yaml"), "{err}");
}

/// The example hall: the factory's floor plan drawn as a 200 x 140 map_server image at 0.1 m:
/// walls 0.3 m thick inside the floor's edge, the factory's machines and racks (the lathe and
/// pallet rotated, the tank and drum round, so they come out as staircases of boxes), and an
/// unmapped corner (unknown grey, solid by default).
fn hall_pixel(col: usize, row: usize) -> u8 {
    let (x, y) = (col as f64 * 0.1 + 0.05, (139 - row) as f64 * 0.1 + 0.05);
    let rect = |cx: f64, cy: f64, w: f64, h: f64, yaw_deg: f64| {
        let (s, c) = yaw_deg.to_radians().sin_cos();
        let (dx, dy) = (x - cx, y - cy);
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        u.abs() <= w / 2.0 && v.abs() <= h / 2.0
    };
    let disc = |cx: f64, cy: f64, r: f64| (x - cx).powi(2) + (y - cy).powi(2) <= r * r;
    let wall = !(0.3..=19.7).contains(&x) || !(0.3..=13.7).contains(&y);
    let solid = wall
        || rect(6.0, 4.0, 1.4, 1.2, 0.0)
        || rect(14.5, 11.3, 1.4, 1.2, 0.0)
        || rect(10.5, 2.4, 2.0, 1.4, 0.0)
        || rect(12.6, 5.0, 1.6, 1.0, 20.0)
        || rect(10.8, 10.4, 1.8, 1.2, 0.0)
        || disc(18.4, 8.6, 0.6)
        || rect(5.0, 12.9, 6.0, 0.8, 0.0)
        || rect(0.8, 8.5, 0.8, 5.0, 0.0)
        || rect(4.0, 8.2, 1.2, 1.2, 10.0)
        || disc(7.5, 7.5, 0.35)
        || rect(16.0, 1.5, 2.4, 1.6, 0.0);
    if solid {
        0
    } else if x > 18.2 && y > 12.2 {
        205
    } else {
        254
    }
}

#[test]
fn shipped_example_map_matches_its_generator_and_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let image = root.join("scenarios/maps/factory_hall.pgm");
    let want = pgm(200, 140, hall_pixel);
    if std::env::var_os("SHOPFLOOR_WRITE_MAPS").is_some() {
        std::fs::write(&image, &want).unwrap();
    }
    assert!(
        std::fs::read(&image).unwrap() == want,
        "regenerate with SHOPFLOOR_WRITE_MAPS=1"
    );
    let s = Scenario::from_path(root.join("scenarios/factory_map.ron")).unwrap();
    let grid = s.map.as_ref().unwrap().grid().unwrap();
    let occupied = (0..grid.height)
        .flat_map(|r| (0..grid.width).map(move |c| (c, r)))
        .filter(|&(c, r)| grid.is_solid(c, r))
        .count();
    let area: usize = grid.rects.iter().map(CellRect::area).sum();
    assert_eq!(area, occupied);
    assert_eq!(grid.rects.len(), 44, "box count of the example hall");
    let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args([
            "run",
            root.join("scenarios/factory_map.ron").to_str().unwrap(),
            "--episodes",
            "2",
        ])
        .env("SHOPFLOOR_NO_PROGRESS", "1")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn an_experiment_on_a_map_replays_and_names_the_map_when_it_changed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("maps")).unwrap();
    write_map(
        &d.join("maps"),
        "hall",
        &Yaml::default(),
        &pgm(100, 60, wall_map),
    );
    std::fs::write(
        d.join("s.ron"),
        scenario_text((10.0, 6.0), "maps/hall.yaml", ""),
    )
    .unwrap();
    let exp = d.join("exp.ron");
    std::fs::write(
        &exp,
        r#"(seeds: Range(start: 0, end: 2), arms: [(name: "ahead", scenario: "s.ron", policy: "random")])"#,
    )
    .unwrap();
    let out = d.join("out");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_shopfloor"))
            .args(args)
            .env("SHOPFLOOR_NO_PROGRESS", "1")
            .output()
            .unwrap()
    };
    let o = run(&[
        "eval",
        exp.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let key = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .to_string();
    let o = run(&["replay", &key, "--from", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("reproduces its row"));
    // The map changes under the recorded run: the replay refuses and names the map.
    write_map(
        &d.join("maps"),
        "hall",
        &Yaml::default(),
        &pgm(100, 60, |c, r| if c == 30 { 0 } else { wall_map(c, r) }),
    );
    let o = run(&["replay", &key, "--from", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("map.digest") && stderr.contains("hall.yaml"),
        "{stderr}"
    );
}

/// A map whose origin lies below zero (as SLAM maps' do) loads as published: a scenario that
/// leaves `floor.size` out has the map's rectangle as its floor, in the map's own frame, so
/// gates, the start and every reported position are the coordinates RViz shows; the scripted
/// follower drives it; a gate outside the map's rectangle is an error naming the gate.
#[test]
fn a_map_with_a_negative_origin_loads_as_published_in_its_own_frame() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = Yaml {
        origin: (-15.1, -25.0),
        ..Yaml::default()
    };
    write_map(dir.path(), "slam", &yaml, &pgm(100, 60, wall_map));
    // The wall's cells (columns 60 and 61) lie at x = -9.1 to -8.9 in the map's frame.
    let text = |gate: &str| {
        format!(
            r#"(
                map: Some((yaml: "slam.yaml")),
                gates: [(posts: {gate}, colour: (0.0, 1.0, 0.0))],
                robot: (start: Pose(position: (-13.0, -22.0), heading_deg: 90.0)),
            )"#
        )
    };
    let s = load(
        dir.path(),
        "s.ron",
        &text("((-12.5, -21.0), (-12.5, -19.5))"),
    )
    .unwrap();
    assert_eq!(s.floor.origin, (-15.1, -25.0));
    assert!((s.floor.size.0 - 10.0).abs() < 1e-9 && (s.floor.size.1 - 6.0).abs() < 1e-9);
    let map = FloorMap::from_scenario(&s);
    let wall = map
        .solids
        .iter()
        .find(|x| matches!(x.kind, shopfloor::core::floor_map::SolidKind::Map(_)))
        .unwrap();
    let (lo, hi) = wall.footprint.aabb();
    assert!(
        (lo.x + 9.1).abs() < 1e-9 && (hi.x + 8.9).abs() < 1e-9,
        "{lo} {hi}"
    );
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    let r = shopfloor::core::episode::run_episode(
        &mut env,
        &mut shopfloor::core::policy::ScriptedPolicy::default(),
        0,
        0,
        true,
        &mut (),
    )
    .unwrap();
    assert!(r.success(), "{r:?}");
    let path = r.trajectory.unwrap();
    assert!(
        path.iter()
            .all(|&(x, y)| (-15.1..-9.1).contains(&x) && (-25.0..-19.0).contains(&y))
    );
    // A gate off the map's rectangle (the published floor): refused, naming the gate.
    one_issue(
        load(dir.path(), "off.ron", &text("((2.0, 1.0), (2.0, 2.5))")),
        "gates[0].posts.0",
        "lies outside the floor [-15.1, -5.1] x [-25, -19]",
    );
}

/// `load_map`'s errors are typed (`RosMapError`): a caller can tell a missing file, a bad key
/// and a bad image apart and reach the paths, and the messages name the file and key.
#[test]
fn load_map_errors_are_typed_and_name_the_file_and_key() {
    use shopfloor::core::ros_map::{MetaError, RosMapError};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let missing = d.join("none.yaml");
    let e = load_map(&missing, UnknownCells::Occupied).unwrap_err();
    assert!(
        matches!(&e, RosMapError::Read { path, .. } if *path == missing),
        "{e}"
    );
    assert!(e.to_string().starts_with(&missing.display().to_string()));
    let bad = Yaml {
        resolution: -1.0,
        ..Yaml::default()
    };
    let p = write_map(d, "bad", &bad, &pgm(10, 10, wall_map));
    let e = load_map(&p, UnknownCells::Occupied).unwrap_err();
    assert!(
        matches!(
            &e,
            RosMapError::Meta {
                error: MetaError::Key {
                    key: "resolution",
                    ..
                },
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("key `resolution`"), "{e}");
    let p = write_map(d, "gif", &Yaml::default(), b"GIF89a");
    let e = load_map(&p, UnknownCells::Occupied).unwrap_err();
    let RosMapError::Image { yaml, image, error } = &e else {
        panic!("{e}");
    };
    assert_eq!(*yaml, p);
    assert_eq!(*image, d.join(Yaml::default().image));
    assert!(error.0.contains("not a PGM"), "{error}");
}
