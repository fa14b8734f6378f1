//! Forward kinematics against a naive per-joint composition written from the definitions
//! (Hamilton products and `q v q*` on plain arrays, no glam).

use super::*;

/// A 31-joint tree like a CMU rig without end sites: chains off the root and off joint 11.
const PARENTS: [i64; 31] = [
    -1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 15, 13, 17, 18, 19, 20, 21, 20, 13, 24,
    25, 26, 27, 28, 27,
];

/// Deterministic uniform numbers in [-1, 1) (splitmix64).
struct Numbers(u64);

impl Numbers {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    fn fill(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.next()).collect()
    }
}

fn hamilton(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

fn normalised(q: &[f64]) -> [f64; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

fn turn(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let r = hamilton(
        hamilton(q, [v[0], v[1], v[2], 0.0]),
        [-q[0], -q[1], -q[2], q[3]],
    );
    [r[0], r[1], r[2]]
}

/// `(global quaternions, positions)` of one frame, joint by joint from the definitions.
fn naive(
    parents: &[i64],
    offsets: &[f64],
    lq: &[f64],
    root: &[f64],
    lp: Option<&[f64]>,
) -> (Vec<f64>, Vec<f64>) {
    let j_count = parents.len();
    let mut g = vec![[0.0; 4]; j_count];
    let mut p = vec![[0.0; 3]; j_count];
    for j in 0..j_count {
        let l = normalised(&lq[4 * j..4 * j + 4]);
        if j == 0 {
            g[0] = l;
            p[0] = [root[0], root[1], root[2]];
            continue;
        }
        let par = parents[j] as usize;
        g[j] = hamilton(g[par], l);
        let src = lp.unwrap_or(offsets);
        let r = turn(g[par], [src[3 * j], src[3 * j + 1], src[3 * j + 2]]);
        p[j] = [p[par][0] + r[0], p[par][1] + r[1], p[par][2] + r[2]];
    }
    (g.concat(), p.concat())
}

struct Clip {
    offsets: Vec<f64>,
    lq: Vec<f64>,
    root: Vec<f64>,
    lp: Vec<f64>,
}

fn clip(frames: usize, seed: u64) -> Clip {
    let j = PARENTS.len();
    let mut n = Numbers(seed);
    Clip {
        offsets: n.fill(3 * j),
        lq: n.fill(4 * j * frames),
        root: n.fill(3 * frames),
        lp: n.fill(3 * j * frames),
    }
}

fn run_f64(c: &Clip, frames: usize, with_lp: bool) -> (Vec<f64>, Vec<f64>) {
    let sk = Skeleton::new(&PARENTS, &c.offsets).expect("valid skeleton");
    let j = PARENTS.len();
    let (mut oq, mut op) = (vec![0.0; 4 * j * frames], vec![0.0; 3 * j * frames]);
    let lp = with_lp.then_some(&c.lp[..]);
    forward_kinematics(&sk, &c.lq, &c.root, lp, OnInvalid::Raise, &mut oq, &mut op)
        .expect("valid clip");
    (oq, op)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn matches_the_naive_composition_f64() {
    // 40_000 frames run in parallel chunks when the pool has threads.
    for &(frames, with_lp) in &[(1, false), (7, true), (40_000, false), (3_001, true)] {
        let c = clip(frames, frames as u64);
        let (oq, op) = run_f64(&c, frames, with_lp);
        let j = PARENTS.len();
        for t in (0..frames).step_by(97.max(frames / 50)) {
            let lp = with_lp.then(|| &c.lp[3 * j * t..3 * j * (t + 1)]);
            let (gq, gp) = naive(
                &PARENTS,
                &c.offsets,
                &c.lq[4 * j * t..4 * j * (t + 1)],
                &c.root[3 * t..3 * t + 3],
                lp,
            );
            assert!(
                max_diff(&oq[4 * j * t..4 * j * (t + 1)], &gq) < 1e-13,
                "frame {t}"
            );
            assert!(
                max_diff(&op[3 * j * t..3 * j * (t + 1)], &gp) < 1e-13,
                "frame {t}"
            );
        }
    }
}

#[test]
fn global_quat_and_global_positions_agree_with_the_fused_pass() {
    let frames = 500;
    let c = clip(frames, 3);
    let (oq, op) = run_f64(&c, frames, false);
    let sk = Skeleton::new(&PARENTS, &c.offsets).unwrap();
    let mut q = vec![0.0; oq.len()];
    global_quat(&sk, &c.lq, OnInvalid::Raise, &mut q).unwrap();
    assert_eq!(q, oq);
    let mut p = vec![0.0; op.len()];
    global_positions(&sk, &oq, &c.root, None, OnInvalid::Raise, &mut p).unwrap();
    assert!(max_diff(&p, &op) < 1e-13); // the reads renormalise
}

#[test]
fn f32_follows_f64() {
    let frames = 300;
    let c = clip(frames, 5);
    let (oq, op) = run_f64(&c, frames, false);
    let to32 = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    let sk = Skeleton::new(&PARENTS, &to32(&c.offsets)).unwrap();
    let (mut q, mut p) = (vec![0f32; oq.len()], vec![0f32; op.len()]);
    let (lq, root) = (to32(&c.lq), to32(&c.root));
    forward_kinematics(&sk, &lq, &root, None, OnInvalid::Raise, &mut q, &mut p).unwrap();
    let back = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
    assert!(max_diff(&back(&q), &oq) < 2e-5);
    assert!(max_diff(&back(&p), &op) < 1e-4);
}

#[test]
fn single_joint_and_empty_clips() {
    let sk = Skeleton::new(&[-1], &[0.0, 0.0, 0.0]).unwrap();
    let (mut q, mut p) = (vec![0.0; 4], vec![0.0; 3]);
    forward_kinematics(
        &sk,
        &[0.0, 0.0, 0.0, 2.0],
        &[1.0, 2.0, 3.0],
        None,
        OnInvalid::Raise,
        &mut q,
        &mut p,
    )
    .unwrap();
    assert_eq!((q, p), (vec![0.0, 0.0, 0.0, 1.0], vec![1.0, 2.0, 3.0]));
    let sk = Skeleton::new(&PARENTS, &[0.0; 93]).unwrap();
    forward_kinematics(&sk, &[], &[], None, OnInvalid::Raise, &mut [], &mut []).unwrap();
}

#[test]
fn bad_skeletons_are_errors_not_panics() {
    let off = [0.0; 9];
    assert!(matches!(
        Skeleton::<f64>::new(&[], &[]),
        Err(Error::Invalid(_))
    ));
    let e = Skeleton::<f64>::new(&[0, 0, 1], &off).unwrap_err();
    assert!(e.to_string().contains("`parents[0]` = 0"), "{e}");
    for parents in [[-1, 1, 0], [-1, 0, 5], [-1, 0, -1], [-1, 2, 0]] {
        let e = Skeleton::<f64>::new(&parents, &off).unwrap_err();
        assert!(e.to_string().contains("must come before it"), "{e}");
    }
    assert!(matches!(
        Skeleton::<f64>::new(&[-1, 0, 1], &off[..8]),
        Err(Error::Shape(_))
    ));
    let mut inf = off;
    inf[4] = f64::INFINITY;
    let e = Skeleton::<f64>::new(&[-1, 0, 1], &inf).unwrap_err();
    assert_eq!(
        e,
        Error::BadRow {
            arg: "offsets",
            row: 1,
            problem: RowProblem::NonFinite
        }
    );
}

#[test]
fn wrong_lengths_are_shape_errors() {
    let c = clip(4, 9);
    let sk = Skeleton::new(&PARENTS, &c.offsets).unwrap();
    let j = PARENTS.len();
    let (mut q, mut p) = (vec![0.0; 16 * j], vec![0.0; 12 * j]);
    let r = forward_kinematics(
        &sk,
        &c.lq[..4 * j * 4 - 1],
        &c.root,
        None,
        OnInvalid::Raise,
        &mut q,
        &mut p,
    );
    assert!(matches!(r, Err(Error::Shape(_))));
    let r = forward_kinematics(
        &sk,
        &c.lq,
        &c.root[..9],
        None,
        OnInvalid::Raise,
        &mut q,
        &mut p,
    );
    assert!(matches!(r, Err(Error::Shape(_))));
    let r = forward_kinematics(
        &sk,
        &c.lq,
        &c.root,
        Some(&c.lp[..3]),
        OnInvalid::Raise,
        &mut q,
        &mut p,
    );
    assert!(matches!(r, Err(Error::Shape(_))));
    let r = global_quat(&sk, &c.lq, OnInvalid::Raise, &mut q[..4]);
    assert!(matches!(r, Err(Error::Shape(_))));
}

#[test]
fn bad_rows_are_named_or_become_nan() {
    let frames = 40_000;
    let j = PARENTS.len();
    let mut c = clip(frames, 11);
    // Frame 30_000, joint 13: zero norm (and a later frame NaN); joint 13 has descendants.
    let row = 30_000 * j + 13;
    c.lq[4 * row..4 * row + 4].fill(0.0);
    c.lq[4 * (35_000 * j + 2)] = f64::NAN;
    let sk = Skeleton::new(&PARENTS, &c.offsets).unwrap();
    let (mut q, mut p) = (vec![0.0; 4 * j * frames], vec![0.0; 3 * j * frames]);
    let e = forward_kinematics(&sk, &c.lq, &c.root, None, OnInvalid::Raise, &mut q, &mut p);
    let want = Error::BadRow {
        arg: "local_quat",
        row,
        problem: RowProblem::ZeroNorm,
    };
    assert_eq!(e, Err(want.clone()));
    assert_eq!(global_quat(&sk, &c.lq, OnInvalid::Raise, &mut q), Err(want));
    forward_kinematics(&sk, &c.lq, &c.root, None, OnInvalid::Nan, &mut q, &mut p).unwrap();
    let t = 30_000;
    let nan_q = |k: usize| {
        q[4 * (t * j + k)..4 * (t * j + k) + 4]
            .iter()
            .all(|x| x.is_nan())
    };
    let nan_p = |k: usize| {
        p[3 * (t * j + k)..3 * (t * j + k) + 3]
            .iter()
            .all(|x| x.is_nan())
    };
    // Joint 13 and its descendants (14.., 17.., 24..) lose their rotation; 13's position
    // depends only on its parent's, the children's on 13's rotation.
    assert!(nan_q(13) && nan_q(14) && nan_q(30) && !nan_q(12) && !nan_q(6));
    assert!(!nan_p(13) && nan_p(14) && nan_p(17) && !nan_p(12));
    // Root position: row t.
    let mut c2 = clip(10, 1);
    c2.root[3 * 6 + 1] = f64::INFINITY;
    let (mut q, mut p) = (vec![0.0; 40 * j], vec![0.0; 30 * j]);
    let sk = Skeleton::new(&PARENTS, &c2.offsets).unwrap();
    let e = forward_kinematics(
        &sk,
        &c2.lq,
        &c2.root,
        None,
        OnInvalid::Raise,
        &mut q,
        &mut p,
    );
    assert!(
        matches!(
            e,
            Err(Error::BadRow {
                arg: "root_pos",
                row: 6,
                ..
            })
        ),
        "{e:?}"
    );
    forward_kinematics(&sk, &c2.lq, &c2.root, None, OnInvalid::Nan, &mut q, &mut p).unwrap();
    assert!(p[3 * 6 * j..3 * 7 * j].iter().all(|x| x.is_nan()));
    assert!(p[3 * 5 * j..3 * 6 * j].iter().all(|x| x.is_finite()));
    // A joint translation: row t J + j; with NaN, that joint and its descendants.
    c2.root[3 * 6 + 1] = 0.5;
    c2.lp[3 * (2 * j + 25)] = f64::NAN;
    let lp = Some(&c2.lp[..]);
    let e = forward_kinematics(&sk, &c2.lq, &c2.root, lp, OnInvalid::Raise, &mut q, &mut p);
    assert!(matches!(e, Err(Error::BadRow { arg: "local_pos", row, .. }) if row == 2 * j + 25));
    forward_kinematics(&sk, &c2.lq, &c2.root, lp, OnInvalid::Nan, &mut q, &mut p).unwrap();
    let frame = &p[3 * 2 * j..3 * 3 * j];
    assert!(frame[3 * 24..3 * 25].iter().all(|x| x.is_finite()));
    assert!(frame[3 * 25..].iter().all(|x| x.is_nan()));
    // global_positions names its own input.
    let mut gq = q.clone();
    gq[4 * (3 * j + 4)..4 * (3 * j + 5)].fill(0.0);
    let e = global_positions(&sk, &gq, &c2.root, None, OnInvalid::Raise, &mut p);
    assert!(matches!(e, Err(Error::BadRow { arg: "global_quat", row, .. }) if row == 3 * j + 4));
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let frames = 20_000;
    let c = clip(frames, 21);
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let four = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    let a = serial.install(|| run_f64(&c, frames, true));
    let b = four.install(|| run_f64(&c, frames, true));
    assert_eq!(a, b);
}
