"""What software made a result: swarm-hils's version, its git commit when it runs from a
checkout (and whether that tree had uncommitted changes), the versions of Python, numpy,
pymavlink and Dask, and the host's name.

Here, not in ``swarm/``, because an OBC writes it into its journal's header and ``obc/`` must
run on a companion computer without the rest: there git and Dask may be missing (their fields
are then null) and nothing fails. It is computed once per process (:func:`current`, git
invoked at most once) and never per frame.
"""

from __future__ import annotations

import functools
import platform
import socket
import subprocess
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGE = "swarm-hils"
CHECKOUT = Path(__file__).resolve().parents[1]  # the source tree when run from a checkout
GIT_TIMEOUT_S = 5.0
UNKNOWN = "unknown (made before results named the version)"


@dataclass(frozen=True)
class Provenance:
    version: str  # one string that tells two builds apart: 0.1.0+gc3515476b9ed.dirty
    swarm_hils: str | None
    git_commit: str | None  # null: not run from a git checkout, or no git here
    git_dirty: bool | None  # uncommitted changes to tracked files at start
    python: str
    numpy: str | None
    pymavlink: str | None
    dask: str | None
    host: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _installed(name: str) -> str | None:
    """A distribution's version from its metadata (nothing imported), None when absent."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def git_state(root: Path) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git checkout at `root` with one `git status`; (None, None) when
    `root` is not one, or git is missing or fails."""
    if not (root / ".git").exists():  # an installed copy: never ask an enclosing repository
        return None, None
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain=v2", "--branch",
             "--untracked-files=no"], capture_output=True, text=True, timeout=GIT_TIMEOUT_S,
            check=True, stdin=subprocess.DEVNULL).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    lines = out.splitlines()
    commit = next((ln.split()[2] for ln in lines if ln.startswith("# branch.oid ")), None)
    if commit is None or commit == "(initial)":  # no commit yet
        return None, None
    return commit, any(not ln.startswith("#") for ln in lines)


def label(package: str | None, commit: str | None, dirty: bool | None) -> str:
    """The version string: the package's, with the commit (and ``.dirty``) as a local part."""
    text = package or "unknown"
    if commit is not None:
        text += f"+g{commit[:12]}" + (".dirty" if dirty else "")
    return text


def collect(root: Path = CHECKOUT) -> Provenance:
    """This process's provenance, asking git about `root` (what :func:`current` caches)."""
    package = _installed(PACKAGE)
    commit, dirty = git_state(root)
    return Provenance(label(package, commit, dirty), package, commit, dirty,
                      platform.python_version(), _installed("numpy"), _installed("pymavlink"),
                      _installed("dask"), socket.gethostname())


@functools.cache
def current() -> Provenance:
    """This process's provenance, computed on first use: the code a process runs does not
    change while it runs, and a sweep worker asks for it once per task."""
    return collect()


def version_of(block: object) -> str:
    """The version a recorded provenance block names (UNKNOWN for a result made before
    results said, or a block that is not one)."""
    version = block.get("version") if isinstance(block, dict) else None
    return version if isinstance(version, str) else UNKNOWN
