"""What a new user hits first: CLI argument mistakes, output folders, constructor misuse,
degrees passed where radians are expected. Every mistake gives a message naming the
argument, a usage exit status (2) for bad arguments, and never a traceback."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO

import dirinv
from dirinv import cli

SAMPLE = dirinv.samples()[0]


def _main(capsys, *args):
    rc = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return rc, out.out, out.err


def test_features_out_is_a_file(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    rc, _, err = _main(capsys, "features", SAMPLE, "--out", target)
    assert rc == 2
    assert f"--out {target}: cannot create the folder: a file of that name exists" in err


def test_analyze_plot_is_a_file(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    rc, out, err = _main(capsys, "analyze", SAMPLE, "--plot", target)
    assert rc == 2 and out == ""
    assert "--plot" in err and "cannot create the folder" in err


@pytest.mark.parametrize(
    "direction, words",
    [("foo", "got 'foo'"), ("0,0,0", "non-zero 3-vector"), ("1,2", "got shape (2,)")],
)
def test_features_bad_direction_is_checked_once_up_front(tmp_path, capsys, direction, words):
    rc, out, err = _main(
        capsys, "features", SAMPLE, "--out", tmp_path / "o", "--direction", direction
    )
    assert rc == 2 and out == ""
    assert err.startswith("error: --direction") and words in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("deg", ["-5", "120"])
def test_analyze_min_clearance_out_of_range(capsys, deg):
    rc, out, err = _main(capsys, "analyze", SAMPLE, "--min-clearance", deg)
    assert rc == 2 and out == ""
    assert "--min-clearance must be between 0 and 90 degrees" in err


def test_missing_file_reason_is_not_repeated(tmp_path, capsys):
    missing = tmp_path / "nope.bvh"
    rc, _, err = _main(capsys, "analyze", missing)
    assert rc == 1
    assert f"error: {missing}: no such file or directory" in err
    assert "Errno" not in err


def test_table_has_no_trailing_spaces(capsys):
    rc, out, _ = _main(capsys, "analyze", SAMPLE)
    assert rc == 0
    assert all(line == line.rstrip() for line in out.splitlines())


def test_readme_sample_output_matches_the_command(capsys):
    readme = REPO / "README.md"
    text = readme.read_text()
    block = re.search(r"```text\n\$ dirinv analyze[^\n]*\n(.*?)```", text, re.S)
    assert block, "README lost its `dirinv analyze` sample output"
    rc, out, _ = _main(capsys, "analyze")
    assert rc == 0
    assert block.group(1) == out, "README's `dirinv analyze` output is stale: paste the new one"


def test_min_clearance_in_degrees_is_caught():
    q = np.array([[0.0, 0, 0, 1]])
    with pytest.raises(ValueError, match=re.escape("pass np.radians(30)")):
        dirinv.motion_direction(q, method="auto", min_clearance=30)
    with pytest.raises(ValueError, match=r"`min_clearance` must be an angle in \[0, pi/2\]"):
        dirinv.clearance_report(q, min_clearance=-0.1)


def test_features_of_a_path_says_read_it_first():
    with pytest.raises(TypeError, match=re.escape("read it first with dirinv.read_motion")):
        dirinv.features(str(SAMPLE))


def _motion(**kw):
    args = dict(
        joint_names=["root", "head"],
        parents=[-1, 0],
        offsets=[[0, 0, 0], [0, 1, 0]],
        frame_time=1 / 30,
        up="y",
        root_pos=np.zeros((2, 3)),
        local_quat=np.tile([0.0, 0, 0, 1], (2, 2, 1)),
    )
    args.update(kw)
    return dirinv.Motion(**args)


def test_motion_constructor_misuse_names_the_argument():
    _motion()  # the valid one
    bad_q = np.tile([0.0, 0, 0, 1], (2, 2, 1))
    bad_q[1, 1, 2] = np.nan
    zero_q = np.tile([0.0, 0, 0, 1], (2, 2, 1))
    zero_q[1, 1] = 0
    cases = [
        (dict(joint_names="ab"), TypeError, "`joint_names` must be a list"),
        (dict(offsets=[0, 0, 0]), ValueError, r"Expected `offsets` to have shape \(2, 3\)"),
        (dict(offsets="abc"), TypeError, "`offsets` must hold real numbers"),
        (dict(parents=[-1, 0.5]), ValueError, "`parents` must hold integer joint indices"),
        (dict(parents=["a", "b"]), TypeError, "`parents` must hold real numbers"),
        (dict(frame_time="fast"), TypeError, "`frame_time` must be a number of seconds"),
        (dict(root_pos=[["a"] * 3] * 2), TypeError, "`root_pos` must hold real numbers"),
        (dict(local_quat=bad_q), ValueError, r"local_quat\[1, 1\] is not finite"),
        (dict(local_quat=zero_q), ValueError, r"local_quat\[1, 1\] has zero norm"),
        (dict(root_pos=[[0, 0, 0], [0, np.inf, 0]]), ValueError, r"root_pos\[1\] is not finite"),
    ]
    for kw, exc, msg in cases:
        with pytest.raises(exc, match=msg):
            _motion(**kw)


def test_features_npz_metadata_is_self_describing(tmp_path, capsys):
    rc, out, _ = _main(capsys, "features", SAMPLE, "--out", tmp_path)
    assert rc == 0
    z = np.load(out.split()[0])
    assert z["direction"].shape == (3,) and 0 <= float(z["clearance"]) <= np.pi / 2
    assert str(z["source"]) == str(Path(SAMPLE).resolve())
    assert str(z["version"]) == dirinv.__version__
    conv = str(z["conventions"])
    for words in ("(x, y, z, w)", "clearance: min over frames", "radians", "up='y'"):
        assert words in conv


def test_analyze_table_says_where_the_plots_went(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    rc, out, _ = _main(capsys, "analyze", SAMPLE, "--plot", tmp_path / "plots")
    assert rc == 0
    assert out.splitlines()[-1] == f"plots: 3 PNG files in {tmp_path / 'plots'}"
    assert len(list((tmp_path / "plots").glob("*.png"))) == 3


def test_reconstruction_repr_is_one_line():
    m = dirinv.read_motion(SAMPLE)
    r = repr(dirinv.reconstruct(dirinv.features(m, "z")))
    assert r == f"Reconstruction({m.name!r}, frames={m.num_frames}, joints={m.num_joints}, " + (
        "kind='dim', dtype=float64)"
    )


def test_convention_arguments_are_checked_even_for_a_motion():
    m = dirinv.read_motion(SAMPLE)
    q = m.root_quat
    for fn in (dirinv.canonicalize, dirinv.clearance, dirinv.motion_direction):
        for x in (m, q):
            with pytest.raises(ValueError, match=r"`up` must be"):
                fn(x, up="q")
    # bool("False") is True: a string flag must not slip through
    for x in (m, q, [q, q]):
        with pytest.raises(TypeError, match=r"`scalar_first` must be True or False"):
            dirinv.motion_direction(x, scalar_first="False")
    with pytest.raises(TypeError, match=r"`scalar_first` must be True or False"):
        dirinv.clearance_report(q, scalar_first="no")


def test_loading_a_file_that_is_not_an_npz(tmp_path):
    npy = tmp_path / "a.npy"
    np.save(npy, np.zeros(3))
    for path in (SAMPLE, npy):
        with pytest.raises(ValueError, match=r"not a dirinv Motion file \((not an|a single)"):
            dirinv.Motion.load(path)
        with pytest.raises(ValueError, match=r"not a dirinv Features file \((not an|a single)"):
            dirinv.Features.load(path)
    with pytest.raises(FileNotFoundError):
        dirinv.Motion.load(tmp_path / "missing.npz")


@pytest.mark.parametrize("kind, direction", [("gf", "z"), ("gf", "1,0,0"), ("dif", "exact")])
def test_features_direction_with_gf_or_dif_is_a_usage_error(tmp_path, capsys, kind, direction):
    args = ["features", SAMPLE, "--out", tmp_path / "o", "--kind", kind]
    rc, out, err = _main(capsys, *args, "--direction", direction)
    assert rc == 2 and out == ""
    assert "--direction applies to --kind dim only" in err
    rc, out, _ = _main(capsys, *args)
    assert rc == 0 and out.strip().endswith(".npz")
