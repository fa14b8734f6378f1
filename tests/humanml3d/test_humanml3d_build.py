"""dirinv.humanml3d.build: every rule of HumanML3D's notebooks on its own (synthetic AMASS clips,
synthetic SMPL-H models with the real keys and shapes), the command line against the Python
API, dim's resampling and rotational clips, and bad rows named by their line of index.csv."""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from amass_synthetic import write_amass, write_body_model, write_humanml3d_corpus
from helpers import DATA, REPO

from dirinv import cli, humanml3d
from dirinv.humanml3d import _build, _dim, _reference
from dirinv.io.body_model import load_body_model

HEADER = "source_path,start_frame,end_frame,new_name\n"
#: HumanML3D's trans_matrix of raw_pose_processing: (x, y, z) -> (x, z, y).
TRANS_MATRIX = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    root = tmp_path_factory.mktemp("body_models") / "smplh"
    for gender, seed in (("male", 0), ("female", 5), ("neutral", 9)):
        (root / gender).mkdir(parents=True)
        write_body_model(root / gender / "model.npz", 52, seed=seed)
    return root


def _index(tmp_path, rows, name="index.csv"):
    path = tmp_path / name
    path.write_text(HEADER + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


def _clip(tmp_path, rel, **kw):
    path = tmp_path / "AMASS" / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_amass(path, **kw)


def run_build(tmp_path, models, rows, mode="legacy", out="H", **kw):
    kw.setdefault("workers", 1)
    return humanml3d.build(
        tmp_path / "AMASS", _index(tmp_path, rows), models, tmp_path / out, mode=mode,
        progress=False, **kw,
    )  # fmt: skip


def _joints(tmp_path, name, out="H"):
    return np.load(tmp_path / out / "joints" / name)


def expected(src, model, step, crop=slice(None), trim=0):
    """raw_pose_processing's joints of a row, written from the notebook: every step-th frame,
    float32 poses, trans and betas[:10], the joints through trans_matrix, the trim, the crop,
    then x negated."""
    z = np.load(src)
    bm = load_body_model(model)
    f32 = lambda a: np.asarray(a, dtype=np.float32).astype(np.float64)  # noqa: E731
    j = bm.joints(f32(z["poses"][::step]), f32(z["trans"][::step]), f32(z["betas"][:10]),
                  num_betas=10)  # fmt: skip
    j = np.dot(j, TRANS_MATRIX)[trim:][crop]
    j[..., 0] *= -1
    return j


# ----------------------------------------------------------------------------- legacy rules


@pytest.mark.parametrize("fps, step", [(120.0, 6), (150.0, 7), (50.0, 2), (20.0, 1), (59.9, 2)])
def test_frame_step_int_fps_over_20_keeps_ceil_t_over_step(tmp_path, models, fps, step):
    src = _clip(tmp_path, "KIT/1/a_poses.npz", T=41, fps=fps)
    res = run_build(tmp_path, models, [("./pose_data/KIT/1/a_poses.npy", 0, 1000, "000000.npy")])
    assert res.errors == []
    j = _joints(tmp_path, "000000.npy")
    assert len(j) == math.ceil(41 / step)
    np.testing.assert_allclose(j, expected(src, models / "male/model.npz", step), atol=2e-6)


def test_betas_first_ten_only(tmp_path, models):
    betas = np.random.default_rng(3).normal(size=16)
    other = betas.copy()
    other[10:] += 1.0
    changed = betas.copy()
    changed[9] += 1.0
    for name, b in (("a", betas), ("b", other), ("c", changed)):
        _clip(tmp_path, f"KIT/1/{name}_poses.npz", T=30, betas=b)
    rows = [
        (f"./pose_data/KIT/1/{n}_poses.npy", 0, 5, f"00000{i}.npy") for i, n in enumerate("abc")
    ]
    assert run_build(tmp_path, models, rows).errors == []
    a, b, c = (_joints(tmp_path, f"00000{i}.npy") for i in range(3))
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-4


def test_float32_inputs(tmp_path, models):
    poses = np.random.default_rng(4).normal(scale=0.3, size=(30, 156))
    rounded = poses.astype(np.float32).astype(np.float64)
    nudged = rounded + np.spacing(np.abs(rounded).astype(np.float32)) * 0.25  # below f32's step
    _clip(tmp_path, "KIT/1/a_poses.npz", T=30, poses=rounded)
    _clip(tmp_path, "KIT/1/b_poses.npz", T=30, poses=nudged)
    rows = [(f"./pose_data/KIT/1/{n}_poses.npy", 0, 5, f"00000{i}.npy") for i, n in enumerate("ab")]
    assert run_build(tmp_path, models, rows).errors == []
    np.testing.assert_array_equal(_joints(tmp_path, "000000.npy"), _joints(tmp_path, "000001.npy"))


@pytest.mark.parametrize(
    "gender, used",
    [("male", "male"), ("female", "female"), ("neutral", "female"), (b"male", "female"),
     ("Male", "female")],
)  # fmt: skip
def test_gender_rule_anything_but_male_gets_the_female_model(tmp_path, models, gender, used):
    src = _clip(tmp_path, "KIT/1/a_poses.npz", T=24, gender=np.array(gender))
    res = run_build(tmp_path, models, [("./pose_data/KIT/1/a_poses.npy", 0, 4, "000000.npy")])
    assert res.errors == []
    want = expected(src, models / used / "model.npz", 6)
    np.testing.assert_allclose(_joints(tmp_path, "000000.npy"), want, atol=2e-6)


def test_axis_change_then_x_negation(tmp_path, models):
    """A world offset (dx, dy, dz) of AMASS's Z-up translation moves every joint by
    (-dx, dz, dy): the (x, z, y) swap, then x negated."""
    trans = np.zeros((12, 3))
    _clip(tmp_path, "KIT/1/a_poses.npz", T=12, trans=trans)
    _clip(tmp_path, "KIT/1/b_poses.npz", T=12, trans=trans + [0.5, -1.0, 2.0])
    rows = [(f"./pose_data/KIT/1/{n}_poses.npy", 0, 2, f"00000{i}.npy") for i, n in enumerate("ab")]
    assert run_build(tmp_path, models, rows).errors == []
    shift = _joints(tmp_path, "000001.npy") - _joints(tmp_path, "000000.npy")
    np.testing.assert_allclose(shift, np.broadcast_to([-0.5, 2.0, -1.0], shift.shape), atol=1e-6)


@pytest.mark.parametrize("dataset, trim", [*_build.TRIMS, ("KIT", 0), ("CMU", 0)])
def test_leading_trims_come_before_the_crop(tmp_path, models, dataset, trim):
    src = _clip(tmp_path, f"{dataset}/s1/a_poses.npz", T=6 * 100)  # 100 frames at 20 fps
    rows = [(f"./pose_data/{dataset}/s1/a_poses.npy", 3, 13, "000000.npy")]
    assert run_build(tmp_path, models, rows).errors == []
    want = expected(src, models / "male/model.npz", 6, slice(3, 13), trim)
    np.testing.assert_allclose(_joints(tmp_path, "000000.npy"), want, atol=2e-6)


def test_crop_is_python_slicing(tmp_path, models):
    """An end beyond the clip is shortened silently, a negative end counts from the end."""
    src = _clip(tmp_path, "KIT/1/a_poses.npz", T=60)  # 10 frames at 20 fps
    rows = [("./pose_data/KIT/1/a_poses.npy", 2, 50, "000000.npy"),
            ("./pose_data/KIT/1/a_poses.npy", 0, -1, "000001.npy")]  # fmt: skip
    assert run_build(tmp_path, models, rows).errors == []
    bm = models / "male/model.npz"
    np.testing.assert_allclose(_joints(tmp_path, "000000.npy"), expected(src, bm, 6, slice(2, 50)),
                               atol=2e-6)  # fmt: skip
    assert len(_joints(tmp_path, "000001.npy")) == 9


def test_humanact12_rows_are_not_trimmed_cropped_or_flipped(tmp_path, models):
    rng = np.random.default_rng(5)
    clip = np.cumsum(rng.normal(scale=0.01, size=(30, 24, 3)), 0) + rng.normal(size=(24, 3))
    folder = tmp_path / "humanact12" / "humanact12"
    folder.mkdir(parents=True)
    np.save(folder / "P01G01R01F0001T0030A0101.npy", clip.astype(np.float32))
    # A name that would trim, and a crop that would cut, were it an AMASS row.
    row = ("./pose_data/humanact12/humanact12/P01G01R01F0001T0030A0101.npy", 5, 8, "000000.npy")
    res = run_build(tmp_path, models, [row], humanact12=tmp_path / "humanact12")
    assert res.errors == []
    j = _joints(tmp_path, "000000.npy")
    np.testing.assert_array_equal(j, clip.astype(np.float32))
    np.testing.assert_array_equal(_joints(tmp_path, "M000000.npy"), _build.swap_left_right(j))
    # The folder that holds the files directly works too.
    res = run_build(tmp_path, models, [row], humanact12=folder, out="H2")
    assert res.errors == [] and np.array_equal(_joints(tmp_path, "000000.npy", "H2"), j)


def test_swap_left_right_mirrors_with_its_finger_lists():
    j = np.random.default_rng(6).normal(size=(3, 52, 3))
    m = _build.swap_left_right(j)
    flip = j * [-1, 1, 1]
    for a, b in zip(_build.LEFT_CHAIN, _build.RIGHT_CHAIN):
        np.testing.assert_array_equal(m[:, a], flip[:, b])
        np.testing.assert_array_equal(m[:, b], flip[:, a])
    for spine in (0, 3, 6, 9, 12, 15):
        np.testing.assert_array_equal(m[:, spine], flip[:, spine])
    # Their quirk: the left index finger (22) takes the right pinky (43), not the right index.
    np.testing.assert_array_equal(m[:, 22], flip[:, 43])
    np.testing.assert_array_equal(m[:, 34], flip[:, 46])  # left thumb <- right ring
    # 24 joints (humanact12): no hands swapped.
    np.testing.assert_array_equal(_build.swap_left_right(j[:, :24])[:, 22], flip[:, 22])


def test_mirror_rows_in_the_build(tmp_path, models):
    _clip(tmp_path, "KIT/1/a_poses.npz", T=60)
    assert (
        run_build(tmp_path, models, [("./pose_data/KIT/1/a_poses.npy", 0, 8, "000000.npy")]).errors
        == []
    )
    j = _joints(tmp_path, "000000.npy")
    np.testing.assert_array_equal(_joints(tmp_path, "M000000.npy"), _build.swap_left_right(j))
    vm = np.load(tmp_path / "H/new_joint_vecs/M000000.npy")
    np.testing.assert_array_equal(vm, humanml3d.features(_build.swap_left_right(j)[:, :22]))


def test_target_skeleton_from_000021_and_float32_outputs(tmp_path, models):
    _clip(tmp_path, "KIT/1/a_poses.npz", T=120, seed=7)
    _clip(tmp_path, "KIT/2/b_poses.npz", T=120, seed=8)
    rows = [("./pose_data/KIT/1/a_poses.npy", 0, 15, "000021.npy"),
            ("./pose_data/KIT/2/b_poses.npy", 0, 15, "000005.npy")]  # fmt: skip
    res = run_build(tmp_path, models, rows)
    assert res.errors == []
    lengths = humanml3d.target_lengths_of(_joints(tmp_path, "000021.npy"))
    np.testing.assert_array_equal(res.target_lengths, lengths)
    assert np.abs(lengths - humanml3d.TARGET_LENGTHS).max() > 1e-3  # another body model
    j = _joints(tmp_path, "000005.npy")
    vecs = np.load(tmp_path / "H/new_joint_vecs/000005.npy")
    np.testing.assert_array_equal(vecs, humanml3d.features(j[:, :22], target_lengths=lengths))
    assert np.abs(vecs - humanml3d.features(j[:, :22])).max() > 1e-4
    back = np.load(tmp_path / "H/new_joints/000005.npy")
    np.testing.assert_array_equal(back, humanml3d.recover_joints(vecs.astype(np.float64)).astype(
        np.float32))  # fmt: skip
    for folder, shape in (("joints", (15, 52, 3)), ("new_joints", (14, 22, 3)),
                          ("new_joint_vecs", (14, 263))):  # fmt: skip
        for name in ("000005.npy", "M000005.npy"):
            a = np.load(tmp_path / "H" / folder / name)
            assert a.dtype == np.float32 and a.shape == shape, (folder, name)
    # Without a 000021 row: HumanML3D's own target skeleton.
    res = run_build(tmp_path, models, rows[1:], out="H2")
    np.testing.assert_array_equal(res.target_lengths, humanml3d.TARGET_LENGTHS)


def test_mean_std_over_every_file_population_std_grouped(tmp_path, models):
    for i in range(3):
        _clip(tmp_path, f"KIT/{i}/a_poses.npz", T=90, seed=10 + i)
    rows = [(f"./pose_data/KIT/{i}/a_poses.npy", 0, 15, f"00000{i}.npy") for i in range(3)]
    res = run_build(tmp_path, models, rows)
    vecs = sorted((tmp_path / "H/new_joint_vecs").glob("*.npy"))
    assert len(vecs) == 6  # mirrors included
    data = np.concatenate([np.load(p).astype(np.float64) for p in vecs])
    std = data.std(axis=0)
    for sl in humanml3d.LAYOUT.values():
        std[sl] = std[sl].mean()
    mean = np.load(tmp_path / "H/Mean.npy")
    assert mean.dtype == np.float32 and np.load(tmp_path / "H/Std.npy").dtype == np.float32
    np.testing.assert_allclose(mean, data.mean(axis=0), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(np.load(tmp_path / "H/Std.npy"), std, rtol=1e-6, atol=1e-7)
    np.testing.assert_array_equal(res.mean, mean)


def test_mean_std_drops_files_with_nan():
    rng = np.random.default_rng(9)
    a, b = rng.normal(size=(5, 263)), rng.normal(size=(7, 263))
    bad = b.copy()
    bad[3, 100] = np.nan
    m, s = _build.mean_std([_build._moments(x) for x in (a, bad, b)])
    both = np.concatenate([a, b])
    np.testing.assert_allclose(m, both.mean(0), rtol=1e-6, atol=1e-7)
    assert np.isfinite(s).all() and s[5] == s[66]  # one value per feature group
    with pytest.raises(ValueError, match="no feature vectors"):
        _build.mean_std([_build._moments(bad)])


NOTEBOOK_ROWS = [
    ("./pose_data/KIT/3/a_poses.npy", 0, 80, "000021.npy"),
    ("./pose_data/Eyes_Japan_Dataset/x/b_poses.npy", 5, 50, "000001.npy"),
    ("./pose_data/MPI_HDM05/y/c_poses.npy", 10, 40, "000002.npy"),
    ("./pose_data/CMU/01/d_poses.npy", 3, 60, "000003.npy"),
    ("./pose_data/TotalCapture/s1/e_poses.npy", 0, 70, "000004.npy"),
    ("./pose_data/KIT/3/a_poses.npy", 30, -1, "000005.npy"),
    ("./pose_data/humanact12/humanact12/P01G01R01F0001T0030A0101.npy", 0, -1, "000006.npy"),
]


@pytest.mark.skipif(
    not os.environ.get("HUMANML3D_REPO"),
    reason="HUMANML3D_REPO (a checkout of EricGuo5513/HumanML3D, run at test time) is not set",
)
def test_legacy_equals_their_notebooks_run_from_a_checkout(tmp_path):
    """Their three notebooks (human_body_prior in float32 torch) and the legacy build on the
    same clips: equal to float32 rounding."""
    pytest.importorskip("torch")
    sys.path.insert(0, str(REPO / "benches"))
    from humanml3d_notebooks import run_notebooks

    index = write_humanml3d_corpus(tmp_path, NOTEBOOK_ROWS)
    run_notebooks(Path(os.environ["HUMANML3D_REPO"]), tmp_path)
    res = humanml3d.build(tmp_path / "amass_data", index, tmp_path / "body_models/smplh",
                          tmp_path / "D", humanact12=tmp_path / "pose_data/humanact12",
                          workers=1, progress=False)  # fmt: skip
    assert res.errors == []
    theirs = {"joints": tmp_path / "joints", "new_joints": tmp_path / "HumanML3D/new_joints",
              "new_joint_vecs": tmp_path / "HumanML3D/new_joint_vecs"}  # fmt: skip
    for folder, tol in (("joints", 2e-6), ("new_joints", 2e-4), ("new_joint_vecs", 5e-4)):
        names = sorted(p.name for p in theirs[folder].glob("*.npy"))
        assert names == sorted(p.name for p in (tmp_path / "D" / folder).glob("*.npy"))
        for name in names:
            a, b = np.load(theirs[folder] / name), np.load(tmp_path / "D" / folder / name)
            assert a.shape == b.shape, (folder, name)
            np.testing.assert_allclose(b, a, atol=tol, err_msg=f"{folder}/{name}")
    for name in ("Mean.npy", "Std.npy"):
        a, b = np.load(tmp_path / "HumanML3D" / name), np.load(tmp_path / "D" / name)
        assert a.dtype == b.dtype == np.float32
        np.testing.assert_allclose(b, a, rtol=1e-4, atol=1e-5, err_msg=name)


# ----------------------------------------------------------------------------- CLI, workers


def test_cli_folder_equals_the_python_api_for_any_workers(tmp_path, models, capsys):
    for i, ds in enumerate(("KIT", "MPI_HDM05", "CMU")):
        _clip(tmp_path, f"{ds}/s/a{i}_poses.npz", T=6 * 90, seed=20 + i, gender="female")
    rows = [(f"./pose_data/{ds}/s/a{i}_poses.npy", 1, 12, f"00000{i}.npy")
            for i, ds in enumerate(("KIT", "MPI_HDM05", "CMU"))]  # fmt: skip
    rows.append(("./pose_data/KIT/s/gone_poses.npy", 0, 5, "000009.npy"))
    api = run_build(tmp_path, models, rows)
    assert len(api.errors) == 1
    index = tmp_path / "index.csv"
    args = ["humanml3d", "build", "--amass", str(tmp_path / "AMASS"), "--index", str(index),
            "--model", str(models), "--out", str(tmp_path / "C"), "--workers", "2"]  # fmt: skip
    assert cli.main(args) == 1
    err = capsys.readouterr().err
    assert "index.csv line 5 (000009.npy)" in err and "gone_poses.npz: no such file" in err
    files = sorted(p.relative_to(tmp_path / "H") for p in (tmp_path / "H").rglob("*.npy"))
    assert len(files) == 2 + 3 * 3 * 2
    for rel in files:
        assert (tmp_path / "H" / rel).read_bytes() == (tmp_path / "C" / rel).read_bytes(), rel
    # --skip-existing: nothing is redone, Mean/Std come out the same bytes.
    before = (tmp_path / "C/Std.npy").read_bytes()
    assert cli.main([*args, "--skip-existing", "--workers", "1", "--no-sync"]) == 1
    out = capsys.readouterr().out
    assert "0 rows written, 3 skipped" in out
    assert (tmp_path / "C/Std.npy").read_bytes() == before


def test_cli_usage_errors(tmp_path, models, capsys):
    index = _index(tmp_path, [])
    base = ["humanml3d", "build", "--index", str(index), "--model", str(models), "--out",
            str(tmp_path / "o")]  # fmt: skip
    assert cli.main([*base, "--amass", str(tmp_path / "none")]) == 2
    assert "--amass" in capsys.readouterr().err
    (tmp_path / "AMASS").mkdir()
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    args = ["humanml3d", "build", "--amass", str(tmp_path / "AMASS"), "--index", str(bad),
            "--model", str(models), "--out", str(tmp_path / "o")]  # fmt: skip
    assert cli.main(args) == 2
    assert "not a HumanML3D index: no column 'source_path'" in capsys.readouterr().err


# ----------------------------------------------------------------------------- bad rows


def test_bad_rows_are_named_by_their_line_of_index_csv(tmp_path, models):
    _clip(tmp_path, "KIT/1/ok_poses.npz", T=60)
    _clip(tmp_path, "KIT/1/slow_poses.npz", T=60, fps=15.0)
    _clip(tmp_path, "KIT/1/short_poses.npz", T=6)
    rows = [
        ("./pose_data/KIT/1/ok_poses.npy", 0, 5, "000000.npy"),
        ("./pose_data/KIT/1/missing_poses.npy", 0, 5, "000001.npy"),
        ("./pose_data/KIT/1/ok_poses.npy", 8, 4, "000002.npy"),
        ("./pose_data/KIT/1/slow_poses.npy", 0, 5, "000003.npy"),
        ("./pose_data/KIT/1/short_poses.npy", 0, 5, "000004.npy"),
        ("./pose_data/KIT/1/ok_poses.npy", "x", 5, "000005.npy"),
        ("./pose_data/humanact12/humanact12/P1.npy", 0, -1, "000006.npy"),
    ]
    res = run_build(tmp_path, models, rows)
    assert [o.error is None for o in res.outcomes] == [True] + [False] * 6
    errs = res.errors
    for line, (err, words) in enumerate(zip(errs, [
        "missing_poses.npz: no such file",
        "start_frame 8 > end_frame 4",
        "frame rate 15 fps is under HumanML3D's 20 fps",
        "leaves 1 frame(s)",
        "start_frame 'x' is not a whole number",
        "humanact12 clip: give the humanact12 folder",
    ]), start=3):  # fmt: skip
        assert f"index.csv line {line} (00000{line - 2}.npy): " in err and words in err, err
    assert (tmp_path / "H/new_joint_vecs/000000.npy").is_file()
    assert not (tmp_path / "H/joints/000001.npy").exists()


def test_a_body_model_without_needed_keys_is_named_with_the_row(tmp_path, models):
    broken = tmp_path / "models"
    for g in ("male", "female"):
        (broken / g).mkdir(parents=True)
    (broken / "male" / "model.npz").write_bytes((models / "male/model.npz").read_bytes())
    with np.load(models / "female/model.npz") as z:
        np.savez(broken / "female/model.npz", **{k: z[k] for k in z.files if k != "J_regressor"})
    _clip(tmp_path, "KIT/1/m_poses.npz", T=30, gender="male")
    _clip(tmp_path, "KIT/1/f_poses.npz", T=30, gender="female")
    rows = [("./pose_data/KIT/1/m_poses.npy", 0, 5, "000000.npy"),
            ("./pose_data/KIT/1/f_poses.npy", 0, 5, "000001.npy")]  # fmt: skip
    res = run_build(tmp_path, broken, rows)
    assert res.outcomes[0].error is None
    (err,) = res.errors
    assert "index.csv line 3 (000001.npy)" in err and "missing key 'J_regressor'" in err
    assert "female/model.npz" in err
    (broken / "female/model.npz").unlink()
    (err,) = run_build(tmp_path, broken, rows, out="H2").errors
    assert "line 3" in err and "female body model" in err and "is missing" in err


def test_target_clip_that_fails_stops_the_build(tmp_path, models):
    with pytest.raises(ValueError, match=r"line 2 \(000021.npy\).*target skeleton.*no such file"):
        run_build(tmp_path, models, [("./pose_data/KIT/1/none_poses.npy", 0, 5, "000021.npy")])


def test_real_index_rows_map_to_amass_paths():
    index = DATA / "humanml3d" / "index.csv"
    if not index.is_file():
        pytest.skip("../shared/data/humanml3d/index.csv is absent")
    rows = humanml3d.read_index(index, "AMASS", "HA")
    assert len(rows) == 14616
    assert rows[0].source == "AMASS/KIT/3/kick_high_left02_poses.npz" and rows[0].line == 2
    act = [r for r in rows if r.is_humanact12]
    assert len(act) == 1191 and act[0].source.endswith("P11G01R02F1812T1847A0402.npy")
    assert len({r.new_name for r in rows}) == len(rows)
    assert any(" " in r.source for r in rows)  # paths with spaces survive the CSV reader


# ----------------------------------------------------------------------------- dim


def test_resample_times_exact_20_fps():
    i, f = _build.resample_times(13, 120.0)  # multiples of 20: every 6th frame exactly
    assert i.tolist() == [0, 6, 12] and f.tolist() == [0.0, 0.0, 0.0]
    i, f = _build.resample_times(11, 50.0)  # t = 0, 0.05, ... 0.2 s: frames 0, 2.5, 5, ...
    assert i.tolist() == [0, 2, 5, 7, 10] and np.allclose(f, [0, 0.5, 0, 0.5, 0])
    with pytest.raises(ValueError, match="under HumanML3D's 20 fps"):
        _build.resample_times(10, 19.0)


def test_slerp_ends_and_midpoint():
    rng = np.random.default_rng(11)
    q = rng.normal(size=(2, 5, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    np.testing.assert_array_equal(_build.slerp(q[0], q[1], np.zeros(5)), q[0])
    mid = _build.slerp(q[0], q[1], np.full(5, 0.5))
    d0 = np.abs(np.sum(mid * q[0], -1))
    d1 = np.abs(np.sum(mid * q[1], -1))
    np.testing.assert_allclose(d0, d1, atol=1e-12)


def test_dim_resamples_any_rate_to_20_fps(tmp_path, models):
    src = _clip(tmp_path, "KIT/1/a_poses.npz", T=121, fps=120.0)
    _clip(tmp_path, "KIT/1/b_poses.npz", T=126, fps=150.0)
    rows = [("./pose_data/KIT/1/a_poses.npy", 0, 1000, "000000.npy"),
            ("./pose_data/KIT/1/b_poses.npy", 0, 1000, "000001.npy")]  # fmt: skip
    assert run_build(tmp_path, models, rows, mode="dim").errors == []
    z = np.load(src)
    bm = load_body_model(models / "male/model.npz")
    want = np.dot(bm.joints(z["poses"][::6], z["trans"][::6], z["betas"][:10], num_betas=10),
                  TRANS_MATRIX) * [-1, 1, 1]  # fmt: skip
    np.testing.assert_allclose(_joints(tmp_path, "000000.npy"), want, atol=1e-6)
    assert len(_joints(tmp_path, "000001.npy")) == 1 + math.floor(125 * 20 / 150)  # 17, not 18


def test_dim_gender_is_read_as_text(tmp_path, models):
    src = _clip(tmp_path, "KIT/1/n_poses.npz", T=24, gender=np.array(b"neutral"))
    _clip(tmp_path, "KIT/1/r_poses.npz", T=24, gender="robot")
    rows = [("./pose_data/KIT/1/n_poses.npy", 0, 4, "000000.npy"),
            ("./pose_data/KIT/1/r_poses.npy", 0, 4, "000001.npy")]  # fmt: skip
    res = run_build(tmp_path, models, rows, mode="dim")
    (err,) = res.errors
    assert "line 3 (000001.npy)" in err and "gender 'robot'" in err
    z = np.load(src)
    bm = load_body_model(models / "neutral/model.npz")
    want = np.dot(bm.joints(z["poses"][::6], z["trans"][::6], z["betas"][:10], num_betas=10),
                  TRANS_MATRIX) * [-1, 1, 1]  # fmt: skip
    np.testing.assert_allclose(_joints(tmp_path, "000000.npy"), want, atol=1e-6)


def _rotational(kind, T=120):
    """AMASS poses (T, 156) whose root turns through what breaks a facing yaw: a cartwheel
    (about the body's forward axis), a forward roll (about its left axis), lying down."""
    poses = np.zeros((T, 156))
    a = np.linspace(0, 2 * np.pi, T)
    up = np.array([np.pi / 2, 0, 0])  # standing: body +Y to world +Z
    from dirinv import multiply
    from dirinv.rotations import axis_angle_to_quat, quat_to_axis_angle

    stand = axis_angle_to_quat(up)
    if kind == "cartwheel":
        spin = axis_angle_to_quat(np.stack([0 * a, 0 * a, a], -1))  # about body +Z (forward)
    elif kind == "roll":
        spin = axis_angle_to_quat(np.stack([a, 0 * a, 0 * a], -1))  # about body +X (left)
    else:  # lying on its back, turning slowly about the world vertical
        spin = axis_angle_to_quat(np.stack([-np.pi / 2 + 0 * a, 0 * a, 0 * a], -1))
    root = multiply(np.broadcast_to(stand, spin.shape), spin)
    if kind == "lying":
        turn = axis_angle_to_quat(np.stack([0 * a, 0 * a, 0.5 * a], -1))
        root = multiply(turn, root)
    poses[:, :3] = quat_to_axis_angle(root)
    poses[:, 3:66] = 0.1 * np.sin(a[:, None] * np.arange(1, 64) / 7)
    trans = np.stack([np.linspace(0, 2, T), 0 * a, 0.9 + 0 * a], -1)
    return poses, trans


@pytest.mark.parametrize("kind", ["cartwheel", "roll", "lying"])
def test_dim_on_rotational_clips_is_finite_and_decodes_to_the_processed_joints(
    tmp_path, models, kind
):
    poses, trans = _rotational(kind)
    _clip(tmp_path, "KIT/1/a_poses.npz", T=len(poses), fps=20.0, poses=poses, trans=trans)
    rows = [("./pose_data/KIT/1/a_poses.npy", 0, 1000, "000000.npy")]
    res = run_build(tmp_path, models, rows, mode="dim")
    assert res.errors == []
    for name in ("000000.npy", "M000000.npy"):
        vecs = np.load(tmp_path / "H/new_joint_vecs" / name)
        assert np.isfinite(vecs).all()
        j = _joints(tmp_path, name)[:, :22].astype(np.float64)
        glob, _, _ = _dim.dim_place(_reference.prepare(j))
        back = np.load(tmp_path / "H/new_joints" / name)
        np.testing.assert_allclose(back, glob[:-1], atol=2e-5)
    assert np.isfinite(res.mean).all() and np.isfinite(res.std).all()


def test_no_nan_on_forward_minus_z_and_coincident_joints():
    from test_humanml3d import rest_pose

    pose = rest_pose() * [-1, 1, -1]  # turned a half turn about +Y: frame 0 faces exactly -Z
    clip = np.broadcast_to(pose, (30, 22, 3)).copy()
    clip[:, :, 2] += np.linspace(0, -1, 30)[:, None]
    clip[:, :, 1] += 1.0
    same = clip.copy()
    same[10:15] = same[10:15, :1]  # every joint at the pelvis for five frames
    for joints in (clip, same):
        for mode in humanml3d.MODES:
            vecs = humanml3d.features(joints, mode=mode)
            assert np.isfinite(vecs).all(), mode
            assert np.isfinite(humanml3d.recover_joints(vecs)).all()


# ----------------------------------------------------------------------------- kill -9, Dask


def _tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*.npy"))}


def _corpus_rows(n):
    return [(f"./pose_data/KIT/{i}/walk_poses.npy", 2, 40, f"{i:06d}.npy") for i in range(n)]


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups (killpg)")
def test_kill_9_leaves_whole_files_and_skip_existing_finishes_the_same_bytes(tmp_path):
    import signal
    import subprocess
    import time

    import dirinv

    index = write_humanml3d_corpus(tmp_path, _corpus_rows(120))
    out, ref = tmp_path / "out", tmp_path / "ref"
    cmd = [sys.executable, "-m", "dirinv", "humanml3d", "build", "--amass",
           str(tmp_path / "amass_data"), "--index", str(index), "--model",
           str(tmp_path / "body_models/smplh"), "--workers", "2", "--out"]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(Path(dirinv.__file__).parents[1]))
    proc = subprocess.Popen(cmd + [str(out)], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(out.glob("new_joint_vecs/*.npy"))) < 6:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    left = list(out.rglob("*.npy"))
    assert 6 <= len(left) < 6 * 120 + 2, "the build should have been killed midway"
    assert not (out / "Mean.npy").exists()
    for p in left:
        np.load(p)  # whole
    subprocess.run(cmd + [str(out), "--skip-existing"], env=env, check=True, capture_output=True)
    subprocess.run(cmd + [str(ref), "--workers", "1"], env=env, check=True, capture_output=True)
    assert _tree(out) == _tree(ref)


def test_a_dask_cluster_writes_the_local_bytes(tmp_path):
    distributed = pytest.importorskip("distributed", reason='needs pip install "dirinv[dask]"')
    import dirinv

    index = write_humanml3d_corpus(tmp_path, _corpus_rows(6))
    args = (tmp_path / "amass_data", index, tmp_path / "body_models/smplh")
    humanml3d.build(*args, tmp_path / "local", workers=1, progress=False)
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = str(Path(dirinv.__file__).parents[1]) + (
        os.pathsep + old if old else ""
    )
    try:
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                      host="127.0.0.1", dashboard_address=None,
                                      silence_logs=40) as c:  # fmt: skip
            res = humanml3d.build(*args, tmp_path / "dask", scheduler=c.scheduler_address,
                                  progress=False)  # fmt: skip
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old
    assert res.errors == []
    assert _tree(tmp_path / "dask") == _tree(tmp_path / "local")
