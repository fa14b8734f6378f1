//! Criterion benches of the core loops, without Python in the way.
//!
//! `cargo bench -p dirinv-core --bench yaw` (add `-- --quick` for a short run). Workload:
//! root quaternions (T, 4) and 24 root-relative joint vectors per frame (T, 24, 3), float32
//! and float64, with output buffers allocated once (the `out=` path of the Python API).
//! Throughput is reported as bytes read plus written.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dirinv_core::{yaw, Conventions, Direction, OnInvalid, Real, Up};

const JOINTS: usize = 24;

/// Deterministic pseudo-random unit quaternions and vectors (no extra dependency).
fn inputs<T: Real>(frames: usize) -> (Vec<T>, Vec<T>) {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut quat = Vec::with_capacity(4 * frames);
    for _ in 0..frames {
        let q = [next(), next(), next(), next()];
        let n = (q.iter().map(|x| x * x).sum::<f64>()).sqrt().max(1e-3);
        quat.extend(q.iter().map(|x| T::from_f64(x / n)));
    }
    let vecs = (0..3 * JOINTS * frames)
        .map(|_| T::from_f64(next()))
        .collect();
    (quat, vecs)
}

fn bench_dtype<T: Real>(c: &mut Criterion, name: &str) {
    let dir = Direction::new([1.0, 0.0, 0.0], Up::Z).expect("unit x");
    let conv = Conventions {
        up: Up::Z,
        scalar_first: false,
        on_invalid: OnInvalid::Raise,
    };
    let mut group = c.benchmark_group(format!("yaw_{name}"));
    group.sample_size(20);
    for frames in [1_000usize, 100_000, 1_000_000] {
        let (quat, vecs) = inputs::<T>(frames);
        let mut oq = vec![T::ZERO; quat.len()];
        let mut ov = vec![T::ZERO; vecs.len()];
        let bytes = 2 * (quat.len() + vecs.len()) * std::mem::size_of::<T>();
        group.throughput(Throughput::Bytes(bytes as u64));
        group.bench_with_input(
            BenchmarkId::new("canonicalize_with_vectors", frames),
            &frames,
            |b, _| {
                b.iter(|| {
                    yaw::canonicalize_with_vectors(
                        black_box(&quat),
                        black_box(&vecs),
                        JOINTS,
                        &dir,
                        conv,
                        &mut oq,
                        &mut ov,
                    )
                    .expect("finite inputs")
                })
            },
        );
        group.throughput(Throughput::Bytes(
            (2 * vecs.len() + quat.len()) as u64 * std::mem::size_of::<T>() as u64,
        ));
        group.bench_with_input(BenchmarkId::new("to_invariant", frames), &frames, |b, _| {
            b.iter(|| {
                yaw::to_invariant(
                    black_box(&quat),
                    black_box(&vecs),
                    JOINTS,
                    &dir,
                    conv,
                    &mut ov,
                )
                .expect("finite inputs")
            })
        });
        group.throughput(Throughput::Bytes(
            2 * quat.len() as u64 * std::mem::size_of::<T>() as u64,
        ));
        group.bench_with_input(BenchmarkId::new("canonicalize", frames), &frames, |b, _| {
            b.iter(|| {
                yaw::canonicalize(black_box(&quat), &dir, conv, &mut oq).expect("finite inputs")
            })
        });
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_dtype::<f64>(c, "f64");
    bench_dtype::<f32>(c, "f32");
}

criterion_group!(yaw_benches, benches);
criterion_main!(yaw_benches);
