//! Bad calibration sweep files give one line naming the file, the key and what is allowed;
//! the expected line is written at the top of each file in `tests/calibrate_inputs/bad/`.

use granflow::calibrate::sweep_file::load_sweep;
use std::path::Path;

#[test]
fn every_bad_sweep_file_gives_its_one_line_error() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/calibrate_inputs/bad");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let expected = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# error: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# error: ...`", path.display()));
        let err = load_sweep(&path).expect_err(&path.display().to_string());
        let line = err.to_string();
        assert!(
            line.ends_with(expected),
            "{}:\n got {line}\nwant …{expected}",
            path.display()
        );
        assert!(!line.contains('\n'), "{line}");
        seen += 1;
    }
    assert!(seen >= 5, "bad sweep files found: {seen}");
}

#[test]
fn the_good_tiny_sweep_has_one_point_per_grid_entry() {
    // 1 e × (2 μ × 3 φ) = 6 runs, each with the overrides that made it.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/calibrate_inputs/tiny-sweep.toml");
    let sweep = load_sweep(&path).unwrap();
    assert_eq!(sweep.points.len(), 6);
    let p = &sweep.points[4];
    assert_eq!(p.case.contact.mu, 0.5);
    assert_eq!(p.case.particles.phi, 0.3);
    assert_eq!(p.case.contact.restitution, Some(0.7));
    assert!(p.overrides.contains(&"particles.phi=0.3".to_owned()));
}
