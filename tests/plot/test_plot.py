"""Tests of dirinv.plot: files written, images not blank, real clips, synthetic data, errors."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import DEEPMIMIC

import dirinv
from dirinv import _atomic

pytest.importorskip("matplotlib")
import matplotlib.image as mpimg  # noqa: E402

import dirinv.plot as dplot  # noqa: E402

# ----------------------------------------------------------------------------- data


def _deepmimic_root(name: str) -> np.ndarray:
    """Root orientations (T, 4) as (w, x, y, z), parsed straight from the JSON."""
    path = DEEPMIMIC / f"humanoid3d_{name}.txt"
    if not path.is_file():
        pytest.skip(f"shared data not available: {path}")
    frames = np.asarray(json.loads(path.read_text())["Frames"], dtype=np.float64)
    return frames[:, 4:8]


def _deepmimic_motion(name: str) -> dirinv.Motion:
    """A Motion by a minimal forward-kinematics reading (independent of dirinv's readers)."""
    path = DEEPMIMIC / f"humanoid3d_{name}.txt"
    char = DEEPMIMIC / "humanoid3d_character.txt"
    if not (path.is_file() and char.is_file()):
        pytest.skip(f"shared data not available: {path}")
    frames = np.asarray(json.loads(path.read_text())["Frames"], dtype=np.float64)
    joints = sorted(json.loads(char.read_text())["Skeleton"]["Joints"], key=lambda j: j["ID"])
    T, J = len(frames), len(joints)
    local = np.tile([0.0, 0.0, 0.0, 1.0], (T, J, 1))
    local[:, 0] = frames[:, [5, 6, 7, 4]]
    col = 8
    for k, jt in enumerate(joints[1:], start=1):
        if jt["Type"] == "spherical":
            local[:, k] = frames[:, [col + 1, col + 2, col + 3, col]]
            col += 4
        elif jt["Type"] == "revolute":
            a = frames[:, col]
            local[:, k] = np.stack([0 * a, 0 * a, np.sin(a / 2), np.cos(a / 2)], axis=1)
            col += 1
    assert col == frames.shape[1]
    return dirinv.Motion(
        joint_names=[jt["Name"] for jt in joints],
        parents=[jt["Parent"] for jt in joints],
        offsets=[[jt["AttachX"], jt["AttachY"], jt["AttachZ"]] for jt in joints],
        frame_time=float(frames[0, 0]),
        up="y",
        root_pos=frames[:, 1:4],
        local_quat=local,
        name=name,
    )


def _flip(T: int = 60) -> np.ndarray:
    """Synthetic backflip: one turn about the root z axis, (x, y, z, w)."""
    t = np.linspace(0, 2 * np.pi, T)
    return np.stack([0 * t, 0 * t, np.sin(t / 2), np.cos(t / 2)], axis=1)


def _assert_image(path: Path, min_kb: float = 15.0) -> None:
    assert path.is_file(), path
    assert path.stat().st_size > min_kb * 1024, f"{path} is only {path.stat().st_size} bytes"
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
    rgb = img[..., :3]
    assert rgb.std() > 0.05, "image is (nearly) blank"
    # Some colour, not only grey: the curves are drawn in colour.
    assert (rgb.max(axis=2) - rgb.min(axis=2)).max() > 0.3
    left = list(path.parent.glob(f".{path.name}.*{_atomic.TMP_SUFFIX}"))  # what a write hides
    assert not left, f"temporary file left behind: {left}"


# ----------------------------------------------------------------------------- real clips


@pytest.mark.parametrize("clip", ["backflip", "crawl"])
def test_sphere_real_clip(tmp_path, clip):
    q = _deepmimic_root(clip)
    out = tmp_path / f"{clip}_sphere.png"
    fig = dplot.plot_sphere(
        q, {"X": "x", "Z": "z", "chosen": [0.1, 0.2, 0.97]}, up="y", scalar_first=True,
        frame_time=1 / 30, path=out,
    )  # fmt: skip
    _assert_image(out, 40)
    legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    assert len(legends) == 1
    texts = [t.get_text() for t in legends[0].get_texts()]
    assert any(t.startswith("X = +x: clearance") for t in texts)
    # The legend's clearance is the library's.
    cx = np.degrees(dirinv.clearance(q, "x", scalar_first=True).min())
    assert f"{cx:.1f}°" in texts[0]


@pytest.mark.parametrize("clip", ["backflip", "crawl"])
def test_clearance_real_clip(tmp_path, clip):
    q = _deepmimic_root(clip)
    out = tmp_path / "c.png"
    fig = dplot.plot_clearance(q, {"X": "x", "Z": "z"}, scalar_first=True, path=out)
    _assert_image(out)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "clearance (degrees)"
    assert ax.get_xlabel() == "frame"
    lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == len(q)]
    assert len(lines) == 2
    np.testing.assert_allclose(
        lines[0].get_ydata(), np.degrees(dirinv.clearance(q, "x", scalar_first=True))
    )


@pytest.mark.parametrize("clip", ["backflip", "crawl"])
def test_features_real_motion(tmp_path, clip):
    m = _deepmimic_motion(clip)
    out = tmp_path / "f.png"
    fig = dplot.plot_feature_dif_dim(m, None, "z", path=out)
    _assert_image(out)
    ax = fig.axes[0]
    assert "neck" in ax.get_title()
    assert ax.get_xlabel() == "time (s)"
    dif, dim = (ln.get_ydata() for ln in ax.get_lines()[:2])
    # DIF jumps where the facing axis passes the vertical; DIM about z does not.
    assert np.abs(np.diff(dif)).max() > 2 * np.abs(np.diff(dim)).max()


def test_features_from_positions_match_motion(tmp_path):
    m = _deepmimic_motion("backflip")
    pos = m.global_positions()
    rel = pos - pos[:, :1]
    q = _deepmimic_root("backflip")
    a = dplot.plot_feature_dif_dim(m, None, "z", joint="right_wrist", component="z")
    b = dplot.plot_feature_dif_dim(
        q, rel, "z", joint=8, component=2, scalar_first=True, frame_time=m.frame_time
    )
    for la, lb in zip(a.axes[0].get_lines()[:2], b.axes[0].get_lines()[:2]):
        np.testing.assert_allclose(la.get_ydata(), lb.get_ydata(), atol=1e-9)
        np.testing.assert_allclose(la.get_xdata(), lb.get_xdata())


def test_report_real_motion(tmp_path):
    m = _deepmimic_motion("backflip")
    paths = dplot.plot_report(m, tmp_path / "plots", directions={"X": "x", "Z": "z"},
                              dim_direction="z")  # fmt: skip
    assert set(paths) == {"sphere", "clearance", "features"}
    assert [p.name for p in paths.values()] == [
        "backflip_sphere.png", "backflip_clearance.png", "backflip_features.png",
    ]  # fmt: skip
    for p in paths.values():
        _assert_image(p)
    assert sorted(x.name for x in (tmp_path / "plots").iterdir()) == sorted(
        p.name for p in paths.values()
    )


# ----------------------------------------------------------------------------- synthetic


def test_synthetic_flip_all_plots(tmp_path):
    q = _flip()
    f1 = dplot.plot_sphere(q, ["x", "z"], path=tmp_path / "s")  # no suffix -> .png
    assert (tmp_path / "s.png").is_file()
    f2 = dplot.plot_clearance(q, "x", phase="phase")
    assert f2.axes[0].get_xlabel() == "phase (normalised time)"
    f3 = dplot.plot_feature_dif_dim(q, None, "z", phase="frame")
    lines = f3.axes[0].get_lines()
    # The root's own up axis, yaw removed about z: stays in the x-y plane of the world.
    dim = lines[1].get_ydata()
    np.testing.assert_allclose(dim, -np.sin(np.linspace(0, 2 * np.pi, 60)), atol=1e-9)
    for f in (f1, f2, f3):
        assert f.get_size_inches()[0] > 5


def test_z_up_and_float32(tmp_path):
    # An upright clip in Z-up turning about the vertical: p_t stays at the root's +z.
    t = np.linspace(0, 3, 40)
    q = np.stack([0 * t, 0 * t, np.sin(t / 2), np.cos(t / 2)], axis=1).astype(np.float32)
    fig = dplot.plot_clearance(q, {"X": "x", "Z": "z"}, up="z", path=tmp_path / "c.png")
    ys = [ln.get_ydata() for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) == 40]
    np.testing.assert_allclose(ys[0], 90, atol=1e-3)
    np.testing.assert_allclose(ys[1], 0, atol=1e-3)
    dplot.plot_sphere(q, {"X": "x"}, up="z", path=tmp_path / "s.png")
    _assert_image(tmp_path / "s.png")


def test_single_frame_and_given_axes():
    import matplotlib.figure

    q = np.array([[0.0, 0.0, 0.0, 1.0]])
    fig = matplotlib.figure.Figure()
    ax = fig.add_subplot()
    assert dplot.plot_clearance(q, "x", ax=ax) is fig
    ax3 = fig.add_subplot(projection="3d")
    assert dplot.plot_sphere(q, "x", ax=ax3, field=False) is fig
    dplot.plot_feature_dif_dim(q, [[0.0, 1.0, 0.0]], "z")


def test_import_is_lazy():
    import subprocess

    code = (
        "import dirinv, sys; dirinv.clearance([0, 0, 0, 1.0]); print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    code = "import dirinv, sys; dirinv.plot; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    # Plotting never touches pyplot (no global backend or figure registry is changed).
    code = (
        "import dirinv.plot, sys; dirinv.plot.plot_clearance([[0, 0, 0, 1.0]], 'x'); "
        "print('matplotlib' in sys.modules, 'matplotlib.pyplot' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True False"


def test_missing_matplotlib_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(ImportError, match=r"pip install dirinv\[plot\]"):
        dplot.plot_clearance(_flip(), "x")


# ----------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    "quat, match",
    [
        (np.zeros((5, 3)), r"Expected `quat` to have shape \(\.\.\., 4\)"),
        (np.zeros((0, 4)), "empty"),
        (np.zeros((2, 5, 4)), r"shape \(T, 4\)"),
        (np.array([[0, 0, 0, 1.0], [0, 0, 0, 0]]), r"quat\[1\] has zero norm"),
        (np.array([[0, 0, 0, 1.0], [np.nan, 0, 0, 1]]), r"quat\[1\] is not finite"),
    ],
)
def test_bad_quat(quat, match):
    for fn in (dplot.plot_sphere, dplot.plot_clearance):
        with pytest.raises(ValueError, match=match):
            fn(quat, "x")
    with pytest.raises(ValueError, match=match):
        dplot.plot_feature_dif_dim(quat, None, "z")


def test_bad_options(tmp_path):
    q = _flip(10)
    with pytest.raises(ValueError, match="`directions` is empty"):
        dplot.plot_clearance(q, {})
    with pytest.raises(ValueError, match=r"directions\['bad'\]"):
        dplot.plot_clearance(q, {"bad": "w"})
    with pytest.raises(ValueError, match="non-zero"):
        dplot.plot_sphere(q, {"zero": [0, 0, 0]})
    with pytest.raises(TypeError, match="`directions` must be"):
        dplot.plot_clearance(q, 3.0)
    with pytest.raises(ValueError, match="`threshold` must be in"):
        dplot.plot_clearance(q, "x", threshold=120)
    with pytest.raises(ValueError, match="`phase`"):
        dplot.plot_clearance(q, "x", phase="beats")
    with pytest.raises(ValueError, match="`up`"):
        dplot.plot_clearance(q, "x", up="w")
    with pytest.raises(ValueError, match="`dpi`"):
        dplot.plot_clearance(q, "x", dpi=0)
    with pytest.raises(ValueError, match="`field`"):
        dplot.plot_sphere(q, {"X": "x"}, field="nope")
    with pytest.raises(ValueError, match="3D axes"):
        import matplotlib.figure

        dplot.plot_sphere(q, "x", ax=matplotlib.figure.Figure().add_subplot())
    with pytest.raises(ValueError, match=r"Expected `vectors` to have shape \(10, J, 3\)"):
        dplot.plot_feature_dif_dim(q, np.zeros((9, 2, 3)), "z")
    with pytest.raises(ValueError, match="`component`"):
        dplot.plot_feature_dif_dim(q, np.zeros((10, 2, 3)), "z", component="w")
    with pytest.raises(ValueError, match="out of range"):
        dplot.plot_feature_dif_dim(q, np.zeros((10, 2, 3)), "z", joint=5)
    with pytest.raises(ValueError, match="no joint names"):
        dplot.plot_feature_dif_dim(q, np.zeros((10, 2, 3)), "z", joint="head")
    with pytest.raises(ValueError, match="No joint 'head'"):
        dplot.plot_feature_dif_dim(q, np.zeros((10, 2, 3)), "z", joint="head",
                                   joint_names=["a", "b"])  # fmt: skip
    with pytest.raises(ValueError, match="`frame_time`"):
        dplot.plot_clearance(q, "x", frame_time=-1)
    assert not list(tmp_path.iterdir())


def _result(d, method="exact"):
    """A search result, as dirinv.motion_direction returns it."""
    return dirinv.MotionDirection(
        direction=np.asarray(d, dtype=np.float64), clearance=1.0, worst_frame=0, method=method,
        rule=method, frames=1,
    )  # fmt: skip


def test_uses_motion_direction_when_present(monkeypatch, tmp_path):
    calls = []

    def fake(quat, method="exact", **kw):
        calls.append(method)
        return _result([0.0, 0.0, 1.0], method)

    # The one resolver (dirinv._direction) runs every search of the plots.
    monkeypatch.setattr(dirinv._direction, "motion_direction", fake)
    q = _flip(30)
    fig = dplot.plot_clearance(q)  # defaults: facing, lateral, optimum
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert [lb.split(" =")[0] for lb in labels[1:]] == ["facing X", "lateral Z", "optimum"]
    assert calls == ["exact"]
    fig = dplot.plot_feature_dif_dim(q, None, "auto")
    assert calls[-1] == "auto"
    assert "r = +z" in fig.axes[0].get_lines()[1].get_label()
    # A result object is accepted as a direction, too.
    dplot.plot_sphere(q, {"best": _result([0.0, 0.0, 1.0])}, field=False)
    paths = dplot.plot_report(q, tmp_path, name="a b/c")
    assert sorted(p.name for p in paths.values()) == [
        "a_b_c_clearance.png", "a_b_c_features.png", "a_b_c_sphere.png",
    ]  # fmt: skip


def test_docstring_examples_run():
    import doctest

    attempted = 0
    for mod in (dplot, dplot.sphere, dplot.features, dplot.clearance, dplot.report):
        res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
        assert res.failed == 0, mod.__name__
        attempted += res.attempted
    assert attempted >= 8


def test_direction_forms():
    q = _flip(20)
    forms = [(0.0, 0.0, 1.0), [0, 0, 1], np.array([0.0, 0.0, 3.0]), "z", _result([0, 0, 1])]
    for d in forms:
        fig = dplot.plot_clearance(q, d)
        lines = [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) == 20]
        assert len(lines) == 1
        np.testing.assert_allclose(lines[0].get_ydata(), 90.0, atol=1e-9)
    fig = dplot.plot_clearance(q, ["x", (0, 0, 1)])
    assert len([ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) == 20]) == 2
    with pytest.raises(ValueError, match="twice"):
        dplot.plot_clearance(q, ["x", "x"])


def _pitch_motion() -> dirinv.Motion:
    """A two-joint rig facing +Y in a Z-up world, pitching forward about its lateral +X axis."""
    t = np.linspace(0, np.pi / 2, 30)
    q = np.stack([np.sin(t / 2), 0 * t, 0 * t, np.cos(t / 2)], axis=1)
    local = np.stack([q, np.tile([0.0, 0, 0, 1], (30, 1))], axis=1)
    m = dirinv.Motion(["hips", "Head"], [-1, 0], [[0, 0, 0], [0, 0, 0.5]], 1 / 60, "z",
                      np.zeros((30, 3)), local, facing=(0, 1, 0), lateral=(1, 0, 0),
                      name="pitch")  # fmt: skip
    return m


def test_motion_facing_z_and_z_up(tmp_path):
    m = _pitch_motion()
    fig = dplot.plot_clearance(m)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[1].startswith("facing Y = +y: min 0.0°")
    assert labels[2].startswith("lateral X = +x: min 90.0°")
    fig = dplot.plot_feature_dif_dim(m, None, "lateral", component="y")
    assert "Head" in fig.axes[0].get_title()
    assert fig.axes[0].get_xlabel() == "time (s)"
    paths = dplot.plot_report(m, tmp_path, dim_direction="x")
    for p in paths.values():
        _assert_image(p)
    assert paths["sphere"].name == "pitch_sphere.png"


def test_up_defaults_and_contradiction():
    m = _pitch_motion()  # Z-up
    fig = dplot.plot_clearance(m, "x", up="z")  # agreeing with the Motion is fine
    assert fig.axes[0].get_lines()
    for fn in (dplot.plot_sphere, dplot.plot_clearance):
        with pytest.raises(ValueError, match="contradicts the Motion"):
            fn(m, "x", up="y")
    with pytest.raises(ValueError, match="contradicts the Motion"):
        dplot.plot_feature_dif_dim(m, None, "x", up="y")
    with pytest.raises(ValueError, match="contradicts the Motion"):
        dplot.plot_report(m, "/nonexistent/never-written", up="y")
    # Bare quaternions: up=None is "y" (the flip about z passes +x through the vertical).
    q = _flip(20)
    a = dplot.plot_clearance(q, "x").axes[0].get_lines()[1].get_ydata()
    b = dplot.plot_clearance(q, "x", up="y").axes[0].get_lines()[1].get_ydata()
    np.testing.assert_array_equal(a, b)
    assert a.min() < 10.0
    c = dplot.plot_clearance(q, "x", up="z").axes[0].get_lines()[1].get_ydata()
    np.testing.assert_allclose(c, 90.0)


def test_facing_lateral_of_bare_quaternions_are_x_and_z():
    q = _flip(20)
    f = [ln.get_ydata() for ln in dplot.plot_clearance(q, ["facing", "x"]).axes[0].get_lines()]
    np.testing.assert_array_equal(f[1], f[3])
    f = [ln.get_ydata() for ln in dplot.plot_clearance(q, ["lateral", "z"]).axes[0].get_lines()]
    np.testing.assert_array_equal(f[1], f[3])


def test_sphere_trajectory_is_up_in_root():
    q = _deepmimic_root("backflip")
    clip = dplot._inputs.Clip(q, None, True)
    np.testing.assert_allclose(
        clip.vertical_in_root(), dirinv.up_in_root(q, scalar_first=True), atol=1e-12
    )


def test_patch_targets_reach_the_modules(tmp_path):
    from unittest import mock

    made = []

    def fake_sphere(*args, **kw):
        made.append(kw["path"])
        return mock.Mock()

    with mock.patch("dirinv.plot.report.plot_sphere", fake_sphere):
        paths = dplot.plot_report(_flip(10), tmp_path, directions="z", dim_direction="z")
    assert made == [paths["sphere"]] and not paths["sphere"].exists()
    assert paths["clearance"].is_file() and paths["features"].is_file()
    # The heading field is drawn on the search's own lattice.
    with mock.patch("dirinv.plot._grid.fibonacci_sphere", wraps=dirinv.fibonacci_sphere) as fib:
        dplot.plot_sphere(_flip(10), "z")
    fib.assert_called_once()
    assert dirinv.plot.sphere.plot_sphere is dirinv.plot.plot_sphere
