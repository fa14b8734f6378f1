//! `bvh::parse` against an obviously correct reader of the frame lines, bit for bit, on every
//! BVH file of the shared data (`$DIRINV_SHARED/data/**/*.bvh`, else `../shared` beside the
//! repository; skipped when absent), and on its own small random files.
//!
//! The reference splits each line at whitespace, reads every token with `str::parse::<f64>`,
//! and composes the quaternions with the same glam operations in the same order as the
//! documented convention: per joint, the identity times one half-angle quaternion per
//! rotation channel in the order listed, normalised when the joint has more than one
//! channel; sines and cosines from `libm`, as the parser (the platform's C library differs
//! between targets and between optimisation levels). Its header (joints, channels, offsets)
//! is the parser's: the frames are what a faster number scanner or frame walk would touch,
//! and this is the test it must pass.

use std::path::{Path, PathBuf};

use dirinv_core::bvh::{self, Bvh, Channel};
use glam::DQuat;

/// The folder that contains `data/`.
fn shared() -> PathBuf {
    std::env::var_os("DIRINV_SHARED").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared"),
        PathBuf::from,
    )
}

fn bvh_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            bvh_files(&p, out);
        } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")) {
            out.push(p);
        }
    }
}

/// Rows of the reference: (root_pos, local_quat, local_pos) from the frame lines of `text`,
/// which follow the line that starts with `Frame Time`.
fn reference(text: &str, b: &Bvh) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut lines = text.lines();
    for l in lines.by_ref() {
        if l.trim_start()
            .to_ascii_lowercase()
            .starts_with("frame time")
        {
            break;
        }
    }
    let with_local_pos = b.channels[1..]
        .iter()
        .any(|c| c.iter().any(|x| matches!(x, Channel::Position(_))));
    let (mut root, mut quat, mut lpos) = (Vec::new(), Vec::new(), Vec::new());
    for l in lines {
        let vals: Vec<f64> = l
            .split(|c: char| c <= ' ')
            .filter(|t| !t.is_empty())
            .map(|t| t.parse::<f64>().expect("a number"))
            .collect();
        if vals.is_empty() {
            continue;
        }
        assert_eq!(vals.len(), b.num_channels());
        let mut col = 0;
        for (j, chans) in b.channels.iter().enumerate() {
            let mut q = DQuat::IDENTITY;
            let mut p = [b.offsets[3 * j], b.offsets[3 * j + 1], b.offsets[3 * j + 2]];
            for ch in chans {
                let v = vals[col];
                col += 1;
                match *ch {
                    Channel::Rotation(a) => {
                        let (s, c) = libm::sincos(v * (core::f64::consts::PI / 360.0));
                        let mut r = [0.0, 0.0, 0.0, c];
                        r[usize::from(a)] = s;
                        q *= DQuat::from_array(r);
                    }
                    Channel::Position(a) => p[usize::from(a)] = v,
                }
            }
            if chans.len() > 1 {
                q = q.normalize();
            }
            quat.extend_from_slice(&q.to_array());
            if j == 0 {
                root.extend_from_slice(&p);
            }
            if with_local_pos {
                lpos.extend_from_slice(&p);
            }
        }
    }
    (root, quat, lpos)
}

/// Bit-for-bit equality, naming the first differing value.
fn same_bits(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    if let Some(k) = (0..got.len()).find(|&k| got[k].to_bits() != want[k].to_bits()) {
        panic!("{what}[{k}]: {:e} != {:e}", got[k], want[k]);
    }
}

fn check(name: &str, text: &str) -> usize {
    let b = bvh::parse(text.as_bytes()).unwrap_or_else(|e| panic!("{name}: {e}"));
    let (root, quat, lpos) = reference(text, &b);
    same_bits(&format!("{name} root_pos"), &b.root_pos, &root);
    same_bits(&format!("{name} local_quat"), &b.local_quat, &quat);
    same_bits(&format!("{name} local_pos"), &b.local_pos, &lpos);
    b.num_frames
}

#[test]
fn shared_files_match_the_reference_bit_for_bit() {
    let data = shared().join("data");
    let mut files = Vec::new();
    bvh_files(&data, &mut files);
    files.sort();
    if files.is_empty() {
        eprintln!("skipped: no BVH files under {}", data.display());
        return;
    }
    let mut frames = 0;
    for p in &files {
        let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        frames += check(&p.display().to_string(), &text);
    }
    eprintln!(
        "{} files, {frames} frames: bit for bit as the reference",
        files.len()
    );
}

/// Small random files: every number form the fast path reads or leaves to `str::parse`
/// (signs, leading zeros, 1 to 20 digits, exponents of 1 to 4 digits, values past 2^53),
/// repeated values (the memo), blank lines, tabs and CRLF, in blocks small and large.
#[test]
fn random_files_match_the_reference_bit_for_bit() {
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let head = "HIERARCHY\nROOT Hips\n{\n OFFSET 1 2 3\n CHANNELS 6 Xposition Yposition \
                Zposition Zrotation Xrotation Yrotation\n JOINT a\n {\n  OFFSET 0 1 0\n  \
                CHANNELS 4 Yrotation Xposition Zrotation Xrotation\n  JOINT b\n  {\n   \
                OFFSET 0 1 0\n   CHANNELS 1 Zrotation\n   End Site\n   {\n    OFFSET 0 1 \
                0\n   }\n  }\n }\n}\nMOTION\n";
    for case in 0..200 {
        let frames = 1 + (next() % if case % 10 == 0 { 3000 } else { 40 }) as usize;
        let mut body = String::new();
        let mut last: Vec<String> = vec!["0".into(); 11];
        for _ in 0..frames {
            if next() % 17 == 0 {
                body.push_str(" \t\n");
            }
            for (k, slot) in last.iter_mut().enumerate() {
                let r = next();
                if r % 4 != 0 {
                    *slot = number(&mut next);
                }
                if k > 0 {
                    body.push(if r % 13 == 0 { '\t' } else { ' ' });
                }
                body.push_str(slot);
            }
            body.push_str(if case % 3 == 0 { "\r\n" } else { "\n" });
        }
        let text = format!("{head}Frames: {frames}\nFrame Time: 0.01\n{body}");
        check(&format!("random case {case}"), &text);
    }
}

/// One random decimal: sign, integer and fraction digits, exponent.
fn number(next: &mut impl FnMut() -> u64) -> String {
    let r = next();
    let mut s = String::new();
    match r % 5 {
        0 => s.push('-'),
        1 => s.push('+'),
        _ => {}
    }
    let digits = |n: u64, next: &mut dyn FnMut() -> u64| -> String {
        (0..n)
            .map(|_| char::from(b'0' + (next() % 10) as u8))
            .collect()
    };
    let int = (r >> 8) % 8;
    let frac = (r >> 16) % 14;
    s.push_str(&digits(int, next));
    if frac > 0 || int == 0 {
        s.push('.');
        s.push_str(&digits(frac.max(1), next));
    }
    if (r >> 24) % 6 == 0 {
        s.push(if (r >> 30) % 2 == 0 { 'e' } else { 'E' });
        match (r >> 32) % 3 {
            0 => s.push('-'),
            1 => s.push('+'),
            _ => {}
        }
        let width = 1 + ((r >> 40) % 4) as usize;
        s.push_str(&format!("{:0width$}", (r >> 44) % 41));
    }
    s
}
