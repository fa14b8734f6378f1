use super::*;
use glam::DQuat;

const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 1 2 3\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Chest\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Xrotation Yrotation Zrotation\n    End Site\n    {\n      OFFSET 0 5 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 90 0 0 0 0 0\n4 5 6 0 90 0 0 0 45\n";

fn close(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
}

#[test]
fn small_file() {
    let b = parse(SMALL.as_bytes()).unwrap();
    assert_eq!(b.names, ["Hips", "Chest", "Chest_end"]);
    assert_eq!(b.parents, [-1, 0, 1]);
    assert_eq!(b.end_site, [false, false, true]);
    assert_eq!(b.num_frames, 2);
    assert_eq!(b.frame_time, 0.5);
    assert_eq!(b.root_pos, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let s = (0.5f64).sqrt();
    assert!(close(&b.local_quat[0..4], &[0.0, 0.0, s, s]));
    assert!(close(&b.local_quat[12..16], &[s, 0.0, 0.0, s]));
    let (s8, c8) = (core::f64::consts::PI / 8.0).sin_cos();
    assert!(close(&b.local_quat[16..20], &[0.0, 0.0, s8, c8]));
    assert!(close(&b.local_quat[20..24], &[0.0, 0.0, 0.0, 1.0]));
    assert!(b.local_pos.is_empty());
}

#[test]
fn intrinsic_order() {
    // Channels "Zrotation Xrotation" with 90 90: Rz(90) * Rx(90), in the order listed.
    let s = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 2 Zrotation Xrotation\n\
             End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n90 90\n";
    let b = parse(s.as_bytes()).unwrap();
    let e = DQuat::from_rotation_z(core::f64::consts::FRAC_PI_2)
        * DQuat::from_rotation_x(core::f64::consts::FRAC_PI_2);
    assert!(close(&b.local_quat[0..4], &[e.x, e.y, e.z, e.w]));
}

#[test]
fn crlf_tabs_and_glued_braces() {
    let s = SMALL.replace('\n', "\r\n").replace("  ", "\t");
    let a = parse(s.as_bytes()).unwrap();
    let b = parse(SMALL.as_bytes()).unwrap();
    assert_eq!(a, b);
    let g = SMALL
        .replace("Hips\n{", "Hips{")
        .replace("Frames: 2", "Frames:2");
    assert_eq!(parse(g.as_bytes()).unwrap(), b);
}

#[test]
fn position_channels_on_joints() {
    let s = SMALL.replace(
        "CHANNELS 3 Xrotation Yrotation Zrotation",
        "CHANNELS 4 Yposition Xrotation Yrotation Zrotation",
    );
    let s = s.replace(
        "1 2 3 90 0 0 0 0 0\n4 5 6 0 90 0 0 0 45\n",
        "1 2 3 90 0 0 7 0 0 0\n4 5 6 0 90 0 8 0 0 45\n",
    );
    let b = parse(s.as_bytes()).unwrap();
    assert_eq!(b.local_pos.len(), 2 * 3 * 3);
    assert_eq!(&b.local_pos[3..6], &[0.0, 7.0, 0.0]);
    assert_eq!(&b.local_pos[12..15], &[0.0, 8.0, 0.0]);
    assert_eq!(&b.local_pos[6..9], &[0.0, 5.0, 0.0]);
}

fn err(s: &str) -> ParseError {
    parse(s.as_bytes()).unwrap_err()
}

#[test]
fn errors_carry_lines() {
    let e = err(&SMALL.replace("4 5 6 0 90 0 0 0 45\n", "4 5 6 0 90 0 0 0\n"));
    assert_eq!(e.line, 20);
    assert_eq!(e.message, "expected 9 numbers, got 8");
    let e = err(&SMALL.replace("4 5 6 0 90", "4 5 x6 0 90"));
    assert_eq!(e.line, 20);
    assert!(e.message.contains("bad number \"x6\""), "{}", e.message);
    let e = err(&SMALL.replace("4 5 6 0 90 0 0 0 45\n", ""));
    assert_eq!(e.line, 19);
    assert!(e.message.contains("truncated"), "{}", e.message);
    let e = err(&SMALL.replace("CHANNELS 3", "CHANNELS 2"));
    assert_eq!(e.line, 9);
    let e = err(&SMALL.replace("CHANNELS 3", "CHANNELS 4"));
    assert_eq!(e.line, 10);
    let e = err(&SMALL.replace("OFFSET 0 10 0", "OFFSET 0 1O 0"));
    assert_eq!(e.line, 8);
    let e = err(&SMALL.replace("Frame Time: 0.5", "Frame Time: 0"));
    assert_eq!(e.line, 18);
    let e = err(&SMALL.replace("  }\n}\nMOTION", "  }\nMOTION"));
    assert_eq!(e.line, 15);
    let e = err(&format!("{SMALL}1 2 3 4 5 6 7 8 9\n"));
    assert_eq!(e.line, 21);
    let e = err(&SMALL.replace("\n4 5 6 0 90 0 0 0 45\n", ""));
    assert_eq!(e.line, 19);
    let e = err(&SMALL.replace("1 2 3 90 0 0 0 0 0\n4 5 6 0 90 0 0 0 45\n", ""));
    assert_eq!(e.line, 18);
    let e = err(&SMALL[..SMALL.len() - 8]);
    assert_eq!(e.line, 20);
    assert_eq!(err("").line, 0);
    assert_eq!(err("hello").line, 1);
    let e = err(&SMALL.replace("1 2 3 90", "1 2 nan 90"));
    assert_eq!(e.line, 19);
}

#[test]
fn absurd_frame_counts_are_errors() {
    let s = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 99999999999999999\nFrame Time: 0.1\n";
    let e = err(s);
    assert_eq!(e.line, 8);
    assert!(e.message.contains("too large"), "{}", e.message);
    let e = err(
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: -3\nFrame Time: 0.1\n",
    );
    assert_eq!(e.line, 8);
    let ok = parse(s.replace("99999999999999999", "3").as_bytes()).unwrap();
    assert_eq!(ok.local_quat, [0.0, 0.0, 0.0, 1.0].repeat(3));
    // A 90-byte file must not allocate (and fill) gigabytes of identity rotations.
    let e = err(&s.replace("99999999999999999", "1000000000"));
    assert_eq!(e.line, 8);
    assert!(e.message.contains("too large"), "{}", e.message);
}

#[test]
fn bad_line_before_a_count_error_comes_first() {
    // Truncated file whose first frame line is bad: the bad line is the first problem.
    let e = err(&SMALL.replace("1 2 3 90 0 0 0 0 0\n4 5 6 0 90 0 0 0 45\n", "1 2 x\n"));
    assert_eq!(e.line, 19);
    assert!(e.message.contains("bad number"), "{}", e.message);
    // One line too many, after a line with too few numbers.
    let e = err(&SMALL.replace("4 5 6 0 90 0 0 0 45\n", "4 5 6\n7 8 9 1 2 3 4 5 6\n"));
    assert_eq!(e.line, 20);
    assert_eq!(e.message, "expected 9 numbers, got 3");
}

#[test]
fn first_bad_line_whatever_the_threads() {
    let mut s = String::from(SMALL.split("Frames").next().unwrap());
    let t = 5000;
    s.push_str(&format!("Frames: {t}\nFrame Time: 0.01\n"));
    for i in 0..t {
        if i == 3001 || i == 4500 {
            s.push_str("1 2 3\n");
        } else {
            s.push_str("1 2 3 4 5 6 7 8 9\n");
        }
    }
    let e = err(&s);
    assert_eq!(e.line, 18 + 3001 + 1);
}
