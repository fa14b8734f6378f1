//! HumanML3D's 263-dimensional motion features (its `process_file`), one pass per frame.
//!
//! Joints are flat (T, 22, 3) `f64` buffers in SMPL order, Y-up. The steps are those of
//! HumanML3D (MIT, Chuan Guo 2022): [`prepare`] (uniform skeleton, floor, XZ origin),
//! [`place`] (turn about +Y), [`legacy_yaw`] (its smoothed forward direction) and
//! [`assemble`] (the vectors under any per-frame root yaw); [`legacy`] chains them exactly as
//! HumanML3D does. The Python package `dirinv.humanml3d` holds the NumPy reference of every
//! step and the documentation of the layout.

use crate::error::{Error, Result, RowProblem};

/// Joints per frame.
pub const JOINTS: usize = 22;
/// Numbers per feature vector.
pub const WIDTH: usize = 263;

const PARENTS: [usize; JOINTS] = [
    0, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19,
];
/// Parent frame of each joint's local rotation: 0 = the root yaw (first joints of
/// HumanML3D's chains: both hips, spine1 and both collars), else the parent joint.
const ROT_PARENT: [usize; JOINTS] = [
    0, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 0, 0, 12, 13, 14, 16, 17, 18, 19,
];
const RAW: [V; JOINTS] = [
    [0., 0., 0.],
    [1., 0., 0.],
    [-1., 0., 0.],
    [0., 1., 0.],
    [0., -1., 0.],
    [0., -1., 0.],
    [0., 1., 0.],
    [0., -1., 0.],
    [0., -1., 0.],
    [0., 1., 0.],
    [0., 0., 1.],
    [0., 0., 1.],
    [0., 1., 0.],
    [1., 0., 0.],
    [-1., 0., 0.],
    [0., 0., 1.],
    [0., -1., 0.],
    [0., -1., 0.],
    [0., -1., 0.],
    [0., -1., 0.],
    [0., -1., 0.],
    [0., -1., 0.],
];
const LEG: [usize; 2] = [5, 8];
/// Left ankle, left foot, right ankle, right foot.
const FEET: [usize; 4] = [7, 10, 8, 11];
/// Right hip, left hip, right shoulder, left shoulder.
const FACE: [usize; 4] = [2, 1, 17, 16];
const SIGMA: f64 = 20.0;
const EPS: f64 = 1e-12;

type V = [f64; 3];
type M = [[f64; 3]; 3];

fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V, b: V) -> V {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn mul(a: V, s: f64) -> V {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V, b: V) -> V {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: V) -> f64 {
    dot(a, a).sqrt()
}
fn unit(a: V) -> V {
    let n = norm(a);
    if n > EPS {
        mul(a, 1.0 / n)
    } else {
        [0.0; 3]
    }
}
fn get(buf: &[f64], t: usize, j: usize) -> V {
    let i = (t * JOINTS + j) * 3;
    [buf[i], buf[i + 1], buf[i + 2]]
}
fn set(buf: &mut [f64], i: usize, v: V) {
    buf[i..i + 3].copy_from_slice(&v);
}
/// `v` turned about +Y by the angle of (cos, sin) `cs`.
fn rot_y(cs: (f64, f64), v: V) -> V {
    let (c, s) = cs;
    [c * v[0] + s * v[2], v[1], c * v[2] - s * v[0]]
}
/// Yaw about +Y turning (fx, 0, fz) onto +Z; 0 for a zero vector.
fn yaw_to_z(fx: f64, fz: f64) -> f64 {
    if fx.hypot(fz) > EPS {
        (-fx).atan2(fz)
    } else {
        0.0
    }
}

fn check(joints: &[f64], frames: usize) -> Result<()> {
    if frames < 2 {
        return Err(Error::Invalid(format!(
            "joints has {frames} frame(s): HumanML3D features need at least 2"
        )));
    }
    if joints.len() != frames * JOINTS * 3 {
        return Err(Error::Shape(format!(
            "joints holds {} numbers, not {frames} x 22 x 3",
            joints.len()
        )));
    }
    if let Some(i) = joints.iter().position(|x| !x.is_finite()) {
        return Err(Error::BadRow {
            arg: "joints",
            row: i / 3,
            problem: RowProblem::NonFinite,
        });
    }
    Ok(())
}

/// HumanML3D's uniform skeleton (root scaled by the target/source leg length of frame 0,
/// every bone along its own direction with the target length, a zero-length bone along its
/// rest axis), then the floor (lowest joint at y = 0) and frame 0's root XZ at the origin.
pub fn prepare(joints: &[f64], frames: usize, lengths: &[f64]) -> Result<Vec<f64>> {
    check(joints, frames)?;
    if lengths.len() != JOINTS {
        return Err(Error::Shape(format!(
            "lengths holds {} numbers, not 22",
            lengths.len()
        )));
    }
    let leg: f64 = LEG
        .iter()
        .map(|&j| norm(sub(get(joints, 0, j), get(joints, 0, PARENTS[j]))))
        .sum();
    if leg <= 0.0 {
        return Err(Error::Invalid(
            "the right leg (hip, knee, ankle) of frame 0 has zero length".into(),
        ));
    }
    let scale = (lengths[LEG[0]] + lengths[LEG[1]]) / leg;
    let mut out = vec![0.0; joints.len()];
    for t in 0..frames {
        let base = t * JOINTS * 3;
        set(&mut out, base, mul(get(joints, t, 0), scale));
        for j in 1..JOINTS {
            let p = PARENTS[j];
            let bone = sub(get(joints, t, j), get(joints, t, p));
            let n = norm(bone);
            let dir = if n > 0.0 { mul(bone, 1.0 / n) } else { RAW[j] };
            let at = add(get(&out, t, p), mul(dir, lengths[j]));
            set(&mut out, base + 3 * j, at);
        }
    }
    let floor = out
        .iter()
        .skip(1)
        .step_by(3)
        .fold(f64::INFINITY, |a, &b| a.min(b));
    let (x0, z0) = (out[0], out[2]);
    for p in out.chunks_exact_mut(3) {
        p[0] -= x0;
        p[1] -= floor;
        p[2] -= z0;
    }
    Ok(out)
}

/// HumanML3D's initial facing: the yaw turning frame 0's forward (from the across vector
/// `(r_hip - l_hip) + (r_shoulder - l_shoulder)`) onto +Z.
pub fn initial_angle(pos: &[f64]) -> f64 {
    let a = unit(add(
        sub(get(pos, 0, FACE[0]), get(pos, 0, FACE[1])),
        sub(get(pos, 0, FACE[2]), get(pos, 0, FACE[3])),
    ));
    yaw_to_z(a[2], -a[0])
}

/// Every position turned about +Y by `angle`.
pub fn place(pos: &[f64], angle: f64) -> Vec<f64> {
    let cs = (angle.cos(), angle.sin());
    let mut out = vec![0.0; pos.len()];
    for (o, p) in out.chunks_exact_mut(3).zip(pos.chunks_exact(3)) {
        o.copy_from_slice(&rot_y(cs, [p[0], p[1], p[2]]));
    }
    out
}

/// Gaussian smoothing (sigma in samples, radius `int(4 sigma + 0.5)`, edge values repeated:
/// SciPy's `gaussian_filter1d(mode="nearest")`) of a sequence of 2-vectors.
pub fn gaussian_smooth2(x: &[[f64; 2]], sigma: f64) -> Vec<[f64; 2]> {
    let radius = (4.0 * sigma + 0.5) as usize;
    let mut k: Vec<f64> = (0..=2 * radius)
        .map(|i| {
            let d = i as f64 - radius as f64;
            (-0.5 * (d / sigma) * (d / sigma)).exp()
        })
        .collect();
    let total: f64 = k.iter().sum();
    k.iter_mut().for_each(|w| *w /= total);
    let n = x.len() as isize;
    (0..n)
        .map(|t| {
            let mut acc = [0.0; 2];
            for (i, w) in k.iter().enumerate() {
                let s = (t + i as isize - radius as isize).clamp(0, n - 1) as usize;
                acc[0] += w * x[s][0];
                acc[1] += w * x[s][1];
            }
            acc
        })
        .collect()
}

/// Root yaw per frame of HumanML3D's inverse kinematics: forward `cross(+Y, a)` with
/// `a = unit((l_hip - r_hip) + (r_shoulder - l_shoulder))` (its ordering quirk), smoothed
/// (sigma 20 frames), the yaw turning it onto +Z; frame 0's is 0.
pub fn legacy_yaw(glob: &[f64], frames: usize) -> Vec<f64> {
    let fwd: Vec<[f64; 2]> = (0..frames)
        .map(|t| {
            let a = unit(add(
                sub(get(glob, t, FACE[1]), get(glob, t, FACE[0])),
                sub(get(glob, t, FACE[2]), get(glob, t, FACE[3])),
            ));
            [a[2], -a[0]]
        })
        .collect();
    let mut phi: Vec<f64> = gaussian_smooth2(&fwd, SIGMA)
        .iter()
        .map(|f| yaw_to_z(f[0], f[1]))
        .collect();
    if let Some(p) = phi.first_mut() {
        *p = 0.0;
    }
    phi
}

/// The smallest rotation taking unit `u` onto `v` (HumanML3D's `qbetween`), as a matrix;
/// a half turn for `v = -u`, the identity for a zero `v`.
fn between(u: V, v: V) -> M {
    if norm(v) == 0.0 {
        return [[1., 0., 0.], [0., 1., 0.], [0., 0., 1.]];
    }
    let c = dot(u, v);
    let mut m = [[0.0; 3]; 3];
    if 1.0 + c < 1e-9 {
        let a = unit(cross(u, [1.0, 1.0, 1.0]));
        for (i, row) in m.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = 2.0 * a[i] * a[j] - if i == j { 1.0 } else { 0.0 };
            }
        }
        return m;
    }
    let k = cross(u, v);
    let f = 1.0 / (1.0 + c);
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = k[i] * k[j] * f + if i == j { c } else { 0.0 };
        }
    }
    m[0][1] -= k[2];
    m[0][2] += k[1];
    m[1][0] += k[2];
    m[1][2] -= k[0];
    m[2][0] -= k[1];
    m[2][1] += k[0];
    m
}

/// One feature vector (frame `t` to `t + 1`) into `row`.
fn frame(glob: &[f64], t: usize, phi: &[f64], thr: f64, fold: bool, row: &mut [f64]) {
    let half = 0.5 * (phi[t + 1] - phi[t]);
    row[0] = if fold { half.sin().asin() } else { half };
    let next = (phi[t + 1].cos(), phi[t + 1].sin());
    let root = get(glob, t, 0);
    let v = rot_y(next, sub(get(glob, t + 1, 0), root));
    row[1] = v[0];
    row[2] = v[2];
    row[3] = root[1];
    let cs = (phi[t].cos(), phi[t].sin());
    let (c, s) = cs;
    let yaw: M = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]];
    let mut w = [[[0.0; 3]; 3]; JOINTS];
    for j in 1..JOINTS {
        let p = get(glob, t, j);
        let r = rot_y(cs, [p[0] - root[0], p[1], p[2] - root[2]]);
        set(row, 4 + 3 * (j - 1), r);
        w[j] = between(RAW[j], unit(sub(p, get(glob, t, PARENTS[j]))));
        let par = if ROT_PARENT[j] == 0 {
            &yaw
        } else {
            &w[ROT_PARENT[j]]
        };
        let o = 67 + 6 * (j - 1);
        for col in 0..2 {
            for i in 0..3 {
                row[o + 3 * col + i] =
                    par[0][i] * w[j][0][col] + par[1][i] * w[j][1][col] + par[2][i] * w[j][2][col];
            }
        }
    }
    for j in 0..JOINTS {
        let d = sub(get(glob, t + 1, j), get(glob, t, j));
        set(row, 193 + 3 * j, rot_y(cs, d));
    }
    for (k, &j) in FEET.iter().enumerate() {
        let d = sub(get(glob, t + 1, j), get(glob, t, j));
        row[259 + k] = if dot(d, d) < thr { 1.0 } else { 0.0 };
    }
}

/// The (T - 1) x 263 vectors of placed joints `glob` under root yaws `phi` (radians about
/// +Y turning the body onto +Z, one per frame). `fold`: HumanML3D's yaw rate
/// `asin(sin(dphi / 2))`; else `dphi / 2`.
pub fn assemble(
    glob: &[f64],
    frames: usize,
    phi: &[f64],
    thr: f64,
    fold: bool,
) -> Result<Vec<f64>> {
    check(glob, frames)?;
    if phi.len() != frames {
        return Err(Error::Shape(format!(
            "phi holds {} numbers, not {frames}",
            phi.len()
        )));
    }
    let mut out = vec![0.0; (frames - 1) * WIDTH];
    for (t, row) in out.chunks_exact_mut(WIDTH).enumerate() {
        frame(glob, t, phi, thr, fold, row);
    }
    Ok(out)
}

/// HumanML3D's `process_file`: (T - 1) x 263 vectors of (T, 22, 3) joints.
pub fn legacy(joints: &[f64], frames: usize, lengths: &[f64], thr: f64) -> Result<Vec<f64>> {
    let pos = prepare(joints, frames, lengths)?;
    let glob = place(&pos, initial_angle(&pos));
    let phi = legacy_yaw(&glob, frames);
    assemble(&glob, frames, &phi, thr, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lengths() -> Vec<f64> {
        (0..JOINTS)
            .map(|j| if j == 0 { 0.0 } else { 0.1 + 0.01 * j as f64 })
            .collect()
    }

    /// A rest pose turned about +Y by `a`, moved along +X by `x`.
    fn clip(frames: usize) -> Vec<f64> {
        let l = lengths();
        let mut out = Vec::new();
        for t in 0..frames {
            let a = 0.05 * t as f64;
            let mut pose = [[0.0; 3]; JOINTS];
            for j in 1..JOINTS {
                let mut dir = RAW[j];
                if j == 16 || j == 17 {
                    dir = if j == 16 {
                        [1.0, 0.0, 0.0]
                    } else {
                        [-1.0, 0.0, 0.0]
                    };
                }
                pose[j] = add(pose[PARENTS[j]], mul(dir, l[j] * 1.5));
            }
            for p in pose {
                let q = rot_y((a.cos(), a.sin()), p);
                out.extend_from_slice(&[q[0] + 0.02 * t as f64, q[1] + 1.0, q[2]]);
            }
        }
        out
    }

    #[test]
    fn prepare_puts_the_clip_on_the_target_skeleton_floor_and_origin() {
        let l = lengths();
        let pos = prepare(&clip(5), 5, &l).unwrap();
        for t in 0..5 {
            for j in 1..JOINTS {
                let n = norm(sub(get(&pos, t, j), get(&pos, t, PARENTS[j])));
                assert!((n - l[j]).abs() < 1e-12);
            }
        }
        let low = pos
            .iter()
            .skip(1)
            .step_by(3)
            .fold(f64::INFINITY, |a, &b| a.min(b));
        assert!(low.abs() < 1e-15 && pos[0].abs() < 1e-15 && pos[2].abs() < 1e-15);
    }

    #[test]
    fn between_takes_u_onto_v_even_reversed() {
        for (u, v) in [
            ([0., -1., 0.], unit([0.3, 0.2, -0.5])),
            ([1., 0., 0.], [-1., 0., 0.]),
        ] {
            let m = between(u, v);
            let got = [dot(m[0], u), dot(m[1], u), dot(m[2], u)];
            assert!(norm(sub(got, v)) < 1e-12, "{got:?} vs {v:?}");
        }
    }

    #[test]
    fn a_steady_turn_has_a_steady_yaw_rate_and_no_nan() {
        let f = legacy(&clip(200), 200, &lengths(), 0.002).unwrap();
        assert_eq!(f.len(), 199 * WIDTH);
        assert!(f.iter().all(|x| x.is_finite()));
        // in the middle, away from the smoothing's edges: minus half the per-frame turn (the
        // root yaw undoes the body's)
        let rate = f[100 * WIDTH];
        assert!((rate + 0.025).abs() < 1e-6, "{rate}");
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let mut j = clip(3);
        assert!(matches!(
            legacy(&j, 1, &lengths(), 0.0),
            Err(Error::Invalid(_))
        ));
        assert!(matches!(
            legacy(&j[..10], 3, &lengths(), 0.0),
            Err(Error::Shape(_))
        ));
        j[3 * 25 + 1] = f64::NAN;
        assert_eq!(
            legacy(&j, 3, &lengths(), 0.0),
            Err(Error::BadRow {
                arg: "joints",
                row: 25,
                problem: RowProblem::NonFinite
            })
        );
        assert!(matches!(
            assemble(&clip(3), 3, &[0.0; 2], 0.0, true),
            Err(Error::Shape(_))
        ));
        let flat = vec![0.0; 3 * JOINTS * 3];
        assert!(matches!(
            prepare(&flat, 3, &lengths()),
            Err(Error::Invalid(_))
        ));
    }
}
