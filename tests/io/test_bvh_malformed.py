"""Malformed BVH files: every error names the file and the line; no input panics the parser."""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import BVH_DIR, read_shared_bvh

from dirinv import MotionFileError, _core, read_bvh


@pytest.fixture(scope="module")
def motions():
    return read_shared_bvh()


@pytest.fixture(scope="module")
def walk_text():
    path = BVH_DIR / "mass_walk.bvh"
    if not path.is_file():
        pytest.skip("mass_walk.bvh is absent")
    return path.read_bytes().decode()


def _lines(text):
    return text.replace("\r\n", "\n").split("\n")


def _write(tmp_path, name, lines, newline="\n"):
    p = tmp_path / name
    p.write_bytes(newline.join(lines).encode())
    return p


def test_crlf_lf_tabs_parse_the_same(walk_text, tmp_path, motions):
    ref = motions["mass_walk"]
    lines = _lines(walk_text)
    for name, ls, nl in [
        ("lf.bvh", lines, "\n"),
        ("crlf.bvh", lines, "\r\n"),
        ("tabs.bvh", [re.sub(" +", "\t", ln) for ln in lines], "\n"),
        (
            "mixed.bvh",
            [ln.strip() + (" \t " if k % 2 else "") for k, ln in enumerate(lines)],
            "\r\n",
        ),
    ]:
        m = read_bvh(_write(tmp_path, name, ls, nl))
        assert m.joint_names == ref.joint_names
        np.testing.assert_array_equal(m.local_quat, ref.local_quat)
        np.testing.assert_array_equal(m.root_pos, ref.root_pos)
        np.testing.assert_array_equal(m.offsets, ref.offsets)


def test_truncated_file_names_file_and_line(walk_text, tmp_path):
    lines = _lines(walk_text)
    while lines[-1].strip() == "":
        lines.pop()
    n = len(lines)
    # The last frame cut in the middle of a number list.
    cut = lines[:-1] + [" ".join(lines[-1].split()[:-1])]
    p = _write(tmp_path, "cut.bvh", cut)
    count = len(lines[-1].split())
    with pytest.raises(
        MotionFileError,
        match=rf"^{re.escape(str(p))}:{n}: expected {count} numbers, got {count - 1}$",
    ) as e:
        read_bvh(p)
    assert e.value.line == n and e.value.path == str(p)
    # Whole frames missing.
    p = _write(tmp_path, "short.bvh", lines[:-5])
    with pytest.raises(
        MotionFileError, match=rf"^{re.escape(str(p))}:{n - 5}: .*127 of the 132 frames.*truncated"
    ):
        read_bvh(p)
    # The file ends inside the hierarchy.
    p = _write(tmp_path, "head.bvh", lines[:40])
    with pytest.raises(MotionFileError, match=rf"^{re.escape(str(p))}:\d+: unexpected end of file"):
        read_bvh(p)


def test_bad_number_names_file_and_line(walk_text, tmp_path):
    lines = _lines(walk_text)
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time")) + 10
    vals = lines[k].split()
    vals[7] = "1.2.3"
    lines[k] = " ".join(vals)
    p = _write(tmp_path, "bad.bvh", lines)
    with pytest.raises(
        ValueError, match=rf"^{re.escape(str(p))}:{k + 1}: bad number \"1.2.3\" \(value 8 of"
    ):
        read_bvh(p)
    vals[7] = "nan"
    lines[k] = " ".join(vals)
    with pytest.raises(ValueError, match=rf":{k + 1}: bad number \"nan\""):
        read_bvh(_write(tmp_path, "nan.bvh", lines))
    k = next(i for i, ln in enumerate(lines) if "OFFSET" in ln)
    lines[k] = lines[k].replace("OFFSET", "OFSET")
    with pytest.raises(ValueError, match=rf":{k + 1}: unexpected \"OFSET\""):
        read_bvh(_write(tmp_path, "kw.bvh", lines))


def test_wrong_channel_count_names_file_and_line(walk_text, tmp_path):
    lines = _lines(walk_text)
    k = next(i for i, ln in enumerate(lines) if "CHANNELS 3" in ln)
    # The declared count is smaller than the names that follow.
    ls = list(lines)
    ls[k] = ls[k].replace("CHANNELS 3", "CHANNELS 2")
    with pytest.raises(MotionFileError, match=rf":{k + 1}: CHANNELS 2 is followed by more than 2"):
        read_bvh(_write(tmp_path, "c2.bvh", ls))
    # A joint with one channel fewer: every frame line then has one number too many.
    ls = list(lines)
    ls[k] = ls[k].replace(
        "CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 2 Zrotation Xrotation"
    )
    first = next(i for i, ln in enumerate(ls) if ln.startswith("Frame Time")) + 1
    count = len(ls[first].split())
    with pytest.raises(
        MotionFileError, match=rf":{first + 1}: expected {count - 1} numbers, got {count}$"
    ):
        read_bvh(_write(tmp_path, "fewer.bvh", ls))
    # More frame lines than declared.
    ls = list(lines)
    ls.insert(len(ls) - 1, ls[first])
    with pytest.raises(MotionFileError, match="more frame lines than the 132 declared"):
        read_bvh(_write(tmp_path, "extra.bvh", ls))


def test_not_a_bvh(tmp_path):
    p = tmp_path / "x.bvh"
    p.write_text("hello world\n")
    with pytest.raises(MotionFileError, match=rf"^{re.escape(str(p))}:1: not a BVH file"):
        read_bvh(p)
    p.write_text("")
    with pytest.raises(MotionFileError, match=rf"^{re.escape(str(p))}: empty file"):
        read_bvh(p)
    with pytest.raises(FileNotFoundError):
        read_bvh(tmp_path / "missing.bvh")


def test_mutated_files_never_panic(walk_text):
    """Random byte edits of a real file give a parse or a BvhParseError, never a panic."""

    lines = _lines(walk_text)
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time"))
    lines[k - 1] = "Frames: 3"
    base = "\n".join(lines[: k + 4]).encode()
    rng = np.random.default_rng(7)
    alphabet = np.frombuffer(b" \t\r\n{}-+.eE0123456789:xOFFSETCHANNELS", dtype=np.uint8)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(300):
        b = bytearray(base)
        for _ in range(int(rng.integers(1, 6))):
            op = rng.integers(0, 3)
            at = int(rng.integers(0, len(b)))
            if op == 0:
                b[at] = int(rng.choice(alphabet))
            elif op == 1:
                del b[at : at + int(rng.integers(1, 20))]
            else:
                b[at:at] = bytes(rng.choice(alphabet, int(rng.integers(1, 5))))
        try:
            _core.parse_bvh(bytes(b))
            outcomes["ok"] += 1
        except _core.BvhParseError as e:
            msg, line = e.args
            assert isinstance(msg, str) and msg and 0 <= line <= bytes(b).count(b"\n") + 1
            outcomes["error"] += 1
        assert _core.deepmimic_frames(bytes(b)) is None
    assert outcomes["error"] > 100


def test_bvh_without_channels_and_huge_frame_count_is_an_error():
    s = (
        b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\n"
        b"Frames: 1000000000\nFrame Time: 0.1\n"
    )
    with pytest.raises(_core.BvhParseError, match="too large") as e:
        _core.parse_bvh(s)
    assert e.value.args[1] == 8
