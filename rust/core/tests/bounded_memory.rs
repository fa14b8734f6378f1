//! Absurd header values cost no more than the file: the peak of live heap bytes (a counting
//! global allocator) while parsing stays a small multiple of the input's size.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
/// Tests share the counters: one measurement at a time.
static ONE: Mutex<()> = Mutex::new(());

fn grew(n: usize) {
    let now = LIVE.fetch_add(n, Ordering::SeqCst) + n;
    PEAK.fetch_max(now, Ordering::SeqCst);
}

// SAFETY: forwards to `System` unchanged and only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        grew(l.size());
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Ordering::SeqCst);
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        LIVE.fetch_sub(l.size(), Ordering::SeqCst);
        grew(n);
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Peak heap bytes allocated while `f` runs, above what was live before.
fn peak_of<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = LIVE.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    let r = f();
    let peak = PEAK.load(Ordering::SeqCst) - before;
    eprintln!("peak heap: {peak} bytes");
    (peak, r)
}

const ABSURD: &[u8] = b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation \
Xrotation Yrotation\n}\nMOTION\nFrames: 4000000000000\nFrame Time: 0.01\n1 2 3\n4 5 6\n";

#[test]
fn bvh_claiming_4e12_frames_with_2_lines_is_rejected_cheaply() {
    let _g = ONE.lock().unwrap_or_else(|e| e.into_inner());
    let (peak, r) = peak_of(|| dirinv_core::bvh::parse(ABSURD));
    let e = r.expect_err("must be rejected");
    assert_eq!(e.line, 11, "{e}"); // the last frame line
    assert!(
        e.message
            .contains("ends after 2 of the 4000000000000 frames"),
        "{e}"
    );
    // Joint tables, the frame-line index and the message: a few KiB, for a 130-byte file.
    assert!(peak < 64 * ABSURD.len() + 16 * 1024, "peak {peak} bytes");
}

#[test]
fn bvh_without_channels_cannot_ask_for_gigabytes() {
    let _g = ONE.lock().unwrap_or_else(|e| e.into_inner());
    let file = b"HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n}\nMOTION\nFrames: 18446744073709551615\n\
Frame Time: 1\n";
    let (peak, r) = peak_of(|| dirinv_core::bvh::parse(file));
    assert!(r
        .expect_err("must be rejected")
        .message
        .contains("too large"));
    assert!(peak < 16 * 1024, "peak {peak} bytes");
}

#[test]
fn bvh_reading_stays_a_small_multiple_of_its_output() {
    let _g = ONE.lock().unwrap_or_else(|e| e.into_inner());
    let mut file = b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition \
Zposition Zrotation Xrotation Yrotation\n JOINT c\n {\n  OFFSET 0 1 0\n  CHANNELS 3 Zrotation \
Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 1 0\n  }\n }\n}\nMOTION\nFrames: 20000\n\
Frame Time: 0.01\n"
        .to_vec();
    for i in 0..20_000 {
        file.extend_from_slice(format!("{i} 1 2 10.5 -20.25 30 1 2 3\n").as_bytes());
    }
    let (peak, r) = peak_of(|| dirinv_core::bvh::parse(&file));
    let b = r.expect("valid");
    let output = 8 * (b.local_quat.len() + b.root_pos.len() + b.local_pos.len());
    // The output, plus the frame-line index (24 bytes per frame): under 2x the output.
    assert!(
        peak < 2 * output,
        "peak {peak} bytes for {output} bytes of output"
    );
}

#[test]
fn deepmimic_fast_path_is_bounded_by_the_file() {
    let _g = ONE.lock().unwrap_or_else(|e| e.into_inner());
    let mut file = b"{\"Frames\": ".to_vec();
    file.extend(std::iter::repeat_n(b'[', 200_000));
    file.extend(std::iter::repeat_n(b']', 200_000));
    file.push(b'}');
    let (peak, r) = peak_of(|| dirinv_core::deepmimic::frames_table(&file));
    // Not a table: the caller's JSON route words the error.
    assert!(r.is_none());
    // 4 KiB of slack, as below: the counter is global, and libtest's other threads allocate
    // a few bytes now and then (under Wine a 78-byte one failed CI: 400,090 for 400,012).
    assert!(
        peak <= file.len() + 4096,
        "peak {peak} bytes for a {}-byte file",
        file.len()
    );
    let mut rows = b"{\"Frames\": [".to_vec();
    for i in 0..20_000 {
        rows.extend_from_slice(format!("[{i}, 0.5, -1e-3, 2],").as_bytes());
    }
    rows.extend_from_slice(b"[1, 2, 3, 4]]}");
    let (peak, r) = peak_of(|| dirinv_core::deepmimic::frames_table(&rows));
    assert_eq!(r.map(|t| (t.rows, t.cols)), Some((20_001, 4)));
    // (+ 4 KiB: the counter is global, and libtest's other threads allocate a few bytes
    // now and then; the table itself needs 1.99x here, so 2x alone failed 2 runs in 15.)
    assert!(
        peak <= 2 * rows.len() + 4096,
        "peak {peak} bytes for {} bytes",
        rows.len()
    );
}

/// Two joints (a root and its End Site), no channels, `Frames: {frames}`, no data lines.
fn no_channels(frames: usize) -> Vec<u8> {
    format!(
        "HIERARCHY\nROOT a\n{{\n OFFSET 0 0 0\n End Site\n {{\n  OFFSET 0 1 0\n }}\n}}\n\
         MOTION\nFrames: {frames}\nFrame Time: 0.1\n"
    )
    .into_bytes()
}

#[test]
fn bvh_without_channels_costs_at_most_8_mib() {
    // Found by the fuzzer's 256 MB allocation limit: `Frames: 2000000` and no data lines
    // made 128 MB of identity rotations from a 100-byte file.
    let _g = ONE.lock().unwrap_or_else(|e| e.into_inner());
    let file = no_channels(2_000_000);
    let (peak, r) = peak_of(|| dirinv_core::bvh::parse(&file));
    let e = r.expect_err("must be rejected");
    assert!(e.message.contains("too large") && e.line == 11, "{e}");
    assert!(peak < 16 * 1024, "peak {peak} bytes");
    let ok = dirinv_core::bvh::parse(&no_channels(100_000));
    assert_eq!(ok.map(|b| b.local_quat.len()).ok(), Some(100_000 * 2 * 4));
}
