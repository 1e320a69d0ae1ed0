"""The project builds as a wheel without a deprecation warning from its build backend.

setuptools deprecated ``project.license`` as a TOML table (``{ text = "MIT" }``), to be removed
on 2027-02-18, in favour of an SPDX expression string, which setuptools accepts from 77.0
(PEP 639). pip shows the backend's warnings only with ``-v``, so the build runs verbose.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _source_copy(dest: Path) -> Path:
    """What a build reads, copied, so the build's egg-info and build/ stay out of the tree."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    packages = {p.rstrip("*") for p in config["tool"]["setuptools"]["packages"]["find"]["include"]}
    src = dest / "src"
    src.mkdir()
    for name in ("pyproject.toml", config["project"]["readme"]):
        shutil.copy2(ROOT / name, src / name)
    for name in sorted(packages):
        shutil.copytree(ROOT / name, src / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return src


def test_wheel_builds_without_deprecation_warnings(tmp_path: Path) -> None:
    src = _source_copy(tmp_path)
    out = tmp_path / "wheels"
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "--disable-pip-version-check",
         "-w", str(out), str(src)],
        capture_output=True, text=True, timeout=300)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-4000:]
    warnings = [line for line in log.splitlines() if "deprecat" in line.lower()]
    assert warnings == [], "\n".join(warnings)
    (wheel,) = out.glob("swarm_hils-*.whl")
    with zipfile.ZipFile(wheel) as z:
        name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        metadata = z.read(name).decode("utf-8")
    assert "License-Expression: MIT" in metadata.splitlines()
