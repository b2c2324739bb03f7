"""Fixtures of the tetcast pytest suite.

- ``cli``: the ``tetcast`` binary whose output the Python images must equal
  bit for bit: ``$TETCAST_BIN``, else the workspace's ``target/debug`` or
  ``target/release`` build. Where ``TETCAST_BIN`` is set, a missing binary
  fails; otherwise the tests that need one skip.
- ``data``: ``$TETCAST_DATA`` (Blunt Fin, SPX, ...); tests needing a data
  file skip without it.
- Hermetic: the level-of-detail cache goes to a temporary folder, never
  ``~/.cache``; outputs go to pytest's ``tmp_path``.
"""

import os
import pathlib
import subprocess
import tempfile

import pytest

_CACHE = tempfile.mkdtemp(prefix="tetcast-pytest-cache-")
os.environ["TETCAST_CACHE"] = _CACHE

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _find_cli():
    env = os.environ.get("TETCAST_BIN")
    if env:
        p = pathlib.Path(env)
        if not p.is_file():
            raise RuntimeError(f"TETCAST_BIN={env}: no such file")
        return p
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "tetcast"
        if p.is_file():
            return p
    return None


@pytest.fixture(scope="session")
def cli():
    """Run the ``tetcast`` binary; returns the completed process."""
    exe = _find_cli()
    if exe is None:
        pytest.skip("no tetcast binary (set TETCAST_BIN or build the workspace)")

    def run(*args, check=True):
        r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"tetcast {' '.join(map(str, args))}: {r.stderr}")
        return r

    return run


@pytest.fixture(scope="session")
def data():
    """A data file of ``$TETCAST_DATA``, or a skip."""
    root = os.environ.get("TETCAST_DATA")

    def file(name):
        if not root:
            pytest.skip("TETCAST_DATA is not set")
        p = pathlib.Path(root) / name
        if not p.is_file():
            pytest.fail(f"TETCAST_DATA={root}: {name} is missing")
        return p

    return file
