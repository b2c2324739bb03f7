"""Replays and camera paths from Python: the report's shape is the
command line's, and what it records follows from the arguments."""

import math

import pytest

import tetcast


@pytest.fixture(scope="module")
def demo():
    return tetcast.read("demo")


def test_replay_returns_the_report(demo):
    report = tetcast.replay(
        demo, "stop-and-go", hz=10, size=(32, 24), controller="fixed:3", seconds=1.5, levels=False
    )
    frames = report["frames"]
    # One frame per tick, both ends included.
    assert len(frames) == math.floor(1.5 * 10) + 1 == report["summary"]["frames"]
    assert report["controller"] == "fixed:3" and report["size"] == [32, 24] and report["hz"] == 10
    assert [f["frame"] for f in frames] == list(range(len(frames)))
    assert all(f["block"] == 3 and f["level"] == 0 for f in frames)
    # The path holds still from t = 1 s on: those frames are not moving.
    assert [f["moving"] for f in frames if f["t"] > 1.0 + 1e-9] == [False] * 5


def test_replay_of_a_path_dict_with_a_tf_dict(demo):
    path = tetcast.camera_path("orbit", demo, (24, 24), seconds=0.5, deg_per_s=90)
    assert path["size"] == [24, 24] and path["keyframes"][-1]["t"] == 0.5
    tf = {"points": [[0.0, 1.0, 0.0, 0.0, 0.5], [1.0, 0.0, 0.0, 1.0, 2.0]]}
    report = tetcast.replay(demo, path, hz=8, controller="vtk-rule", tf=tf, levels=False, check_exact=True)
    assert report["size"] == [24, 24] and len(report["frames"]) == 5
    assert all(f["moving"] for f in report["frames"][1:])
    assert all(f["real_mae"] >= 0 for f in report["frames"])


def test_replay_errors_carry_the_cli_message(demo):
    with pytest.raises(tetcast.InputError, match=r"--hz 0: must be in \[0\.001, 1000\]"):
        tetcast.replay(demo, hz=0)
    with pytest.raises(tetcast.InputError, match="--controller"):
        tetcast.replay(demo, controller="best")
    with pytest.raises(tetcast.InputError, match="path kind \"spiral\""):
        tetcast.camera_path("spiral", demo)
    with pytest.raises(tetcast.FileError, match="nope.json"):
        tetcast.replay(demo, "nope.json")
