//! Replays every file under `rust/fuzz/regressions/<target>/` (inputs that once crashed a
//! fuzz target, plus hand-made edge cases) through the same harness the fuzz targets run.
//! A new crash found by `rust/fuzz/run.sh` is copied there and stays fixed.

use std::fs;
use std::path::{Path, PathBuf};

#[allow(dead_code)]
mod harness {
    include!("../../fuzz/src/harness.rs");
}

fn replay(target: &str, run: fn(&[u8])) -> usize {
    let dir: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/regressions")
        .join(target);
    let mut n = 0;
    let mut entries: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    entries.sort();
    for path in entries {
        if path.extension().is_some_and(|e| e == "md") {
            continue;
        }
        let data = fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let r = std::panic::catch_unwind(|| run(&data));
        assert!(r.is_ok(), "{} panics the {target} harness", path.display());
        n += 1;
    }
    n
}

#[test]
fn bvh_regressions() {
    assert!(replay("bvh", harness::bvh) > 0);
}

#[test]
fn deepmimic_regressions() {
    assert!(replay("deepmimic", harness::deepmimic) > 0);
}

#[test]
fn batch_regressions() {
    assert!(replay("batch", harness::batch) > 0);
}
