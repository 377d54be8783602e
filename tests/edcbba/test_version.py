"""``edcbba.__version__``: the installed distribution's version, else pyproject's; cheap."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from importlib.metadata import PackageNotFoundError
from pathlib import Path

import edcbba

ROOT = Path(__file__).parents[2]


def pyproject_version() -> str:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]


def test_version_is_the_distributions():
    assert edcbba.__version__ == pyproject_version()
    assert "__version__" in edcbba.__all__


def test_version_falls_back_to_pyproject_when_not_installed(monkeypatch):
    def missing(name):
        raise PackageNotFoundError(name)

    monkeypatch.setattr("importlib.metadata.version", missing)
    assert edcbba._read_version() == pyproject_version()


def test_importing_edcbba_and_its_version_stays_cheap():
    code = (
        "import sys, edcbba; edcbba.__version__\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('pandas', 'simpy', 'netsim', 'scipy', 'pydantic')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.strip()
    assert out == "[]"
