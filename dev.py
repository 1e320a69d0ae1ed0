#!/usr/bin/env python3
"""Set up the project's virtual environment and run its main job or its tests.

    python3 dev.py run      # install, then run the default scenario
    python3 dev.py test     # install (Chromium too, where it can), then ruff, mypy, all tests
    python3 dev.py bench    # install (with the benchmark extra), then `swarm bench`

Only python3 (with venv) is needed; everything else is installed into .venv. `test` also
installs Debian's Chromium and ChromeDriver for the browser tests when it runs as root on a
machine with apt-get; elsewhere those tests skip, and it says so.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / "bin"
DEFAULT_SCENARIO = "scenarios/paper-table1-d3.yaml"
# what tests/web_browser.py drives: Debian's chromium and chromium-driver packages
BROWSER = (Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver"))
BROWSER_PACKAGES = ["chromium", "chromium-driver"]


def _run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


def ensure_venv(extras: str) -> None:
    """Create .venv and install the package with `extras`; skip when nothing changed."""
    stamp = VENV / f".installed-{extras or 'base'}"
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if stamp.exists() and stamp.read_text() == digest:
        return
    if not (BIN / "python").exists():
        _run([sys.executable, "-m", "venv", str(VENV)])
    _run([str(BIN / "python"), "-m", "pip", "install", "-q", "--upgrade", "pip"])
    target = f".[{extras}]" if extras else "."
    _run([str(BIN / "python"), "-m", "pip", "install", "-q", "-e", target])
    stamp.write_text(digest)


def _apt_install_browser() -> str:
    """Run apt-get update and install; "" when both succeed, else what failed."""
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", *BROWSER_PACKAGES]):
        print("+", " ".join(cmd), flush=True)
        try:
            status = subprocess.run(cmd, cwd=ROOT, env=env).returncode
        except OSError as exc:
            return f"{' '.join(cmd)}: {exc}"
        if status != 0:
            return f"{' '.join(cmd)} failed with exit status {status}"
    return ""


def ensure_browser() -> bool:
    """Install Chromium and its driver for the browser tests if they are missing and this can.

    Both present: nothing to do. Missing, as root with apt-get: `apt-get update`, then
    `apt-get install -y chromium chromium-driver`. Not root, no apt-get, or apt-get failed:
    one line saying that the browser tests will be skipped and why. True if both are there.
    """
    if all(p.exists() for p in BROWSER):
        return True
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        why = "not root, so dev.py cannot apt-get install them"
    elif shutil.which("apt-get") is None:
        why = "no apt-get on this machine"
    else:
        why = _apt_install_browser() or "still missing after apt-get install"
    missing = [str(p) for p in BROWSER if not p.exists()]
    if not missing:
        return True
    print(f"dev.py: the browser tests will be skipped: {' and '.join(missing)} not installed "
          f"({why})", flush=True)
    return False


def main(argv: list[str]) -> int:
    job = argv[0] if argv else "run"
    rest = argv[1:]
    env = dict(os.environ, PATH=f"{BIN}:{os.environ.get('PATH', '')}", MPLBACKEND="Agg")
    if job == "run":
        ensure_venv("")
        cmd = [str(BIN / "swarm"), "run", DEFAULT_SCENARIO, *rest]
    elif job == "test":
        ensure_browser()
        ensure_venv("test,bench")
        lint = subprocess.run([str(BIN / "ruff"), "check", "."], cwd=ROOT, env=env)
        if lint.returncode != 0:
            print("dev.py: ruff found problems (above); tests not run", file=sys.stderr)
            return lint.returncode
        # the packages and settings are pyproject.toml's [tool.mypy]
        types = subprocess.run([str(BIN / "mypy")], cwd=ROOT, env=env)
        if types.returncode != 0:
            print("dev.py: mypy found problems (above); tests not run", file=sys.stderr)
            return types.returncode
        cmd = [str(BIN / "python"), "-m", "pytest", *rest]
    elif job == "bench":
        ensure_venv("bench")
        cmd = [str(BIN / "swarm"), "bench", *rest]
    else:
        print(f"dev.py: unknown job {job!r}; use run, test or bench", file=sys.stderr)
        return 2
    return subprocess.run(cmd, cwd=ROOT, env=env).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
