//! `shopfloor snapshot`: writes the camera's RGB, depth and label images and the policy stack
//! as PNGs of the right size, and the readings as JSON; bad arguments are clear errors.

use std::path::Path;
use std::process::Command;

/// Width and height from a PNG's IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is a PNG",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

#[test]
fn snapshot_writes_images_and_readings() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args([
            "snapshot", "factory", "--seed", "3", "--count", "3", "--every", "20",
        ])
        .args(["--scale", "2", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "snapshot failed:\n{stderr}");

    let text = std::fs::read_to_string(dir.path().join("readings.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["seed"], 3);
    let shots = json["snapshots"].as_array().unwrap();
    assert_eq!(shots.len(), 3);
    let steps: Vec<u64> = shots.iter().map(|s| s["step"].as_u64().unwrap()).collect();
    assert_eq!(steps, vec![0, 20, 40]);
    for shot in shots {
        // The readings of every sensor and the estimate are there, next to the truth.
        let r = &shot["readings"];
        for key in ["gps", "imu", "encoders"] {
            assert!(r[key].is_object(), "readings.{key} in {shot}");
        }
        assert!(shot["estimate"]["x"].is_number());
        assert!(shot["truth"]["x"].is_number());
        let names = shot["vector_names"].as_array().unwrap();
        assert_eq!(names.len(), shot["vector"].as_array().unwrap().len());
        let images: Vec<&str> = shot["images"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(images.len(), 4, "rgb, depth, label and stack: {images:?}");
        for file in images {
            let expected = if file.ends_with("_stack.png") {
                (3 * 64 * 2, 64 * 2)
            } else {
                (64 * 2, 64 * 2)
            };
            assert_eq!(png_size(&dir.path().join(file)), expected, "{file}");
        }
    }
    // The robot moved along the route between the snapshots.
    let x = |i: usize| shots[i]["truth"]["x"].as_f64().unwrap();
    let y = |i: usize| shots[i]["truth"]["y"].as_f64().unwrap();
    assert!((x(2) - x(0)).hypot(y(2) - y(0)) > 0.5);
}

#[test]
fn snapshot_rejects_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    for (args, expect) in [
        (vec!["snapshot", "factory", "--count", "0"], "--count"),
        (vec!["snapshot", "no_such_scenario"], "no_such_scenario"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
            .args(&args)
            .arg("--out")
            .arg(dir.path())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
