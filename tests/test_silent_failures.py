"""Failures are not swallowed in silence (issue 17, item 5).

Where ignoring an error is right (cleanup of what is already gone, best-effort scheduling
hints, a wake-up already pending) the ``contextlib.suppress`` says why in a comment; where a
user would want to know (a ground station or OBC refusing datagrams, statistics not written),
the failure is counted or logged instead.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import pytest

from groundstation import view
from groundstation.links import UdpLink
from groundstation.signing import GcsCodec
from link.config import LinkConfig
from link.emulator import Emulator
from wire.hil import mavlink

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("wire", "sim", "obc", "link", "swarm", "groundstation")


def _reason(lines: list[str], k: int) -> bool:
    """A comment on the statement's line, its body's first line, or the lines just above it
    (back to a blank line, a definition or a docstring)."""
    if "#" in lines[k] or (k + 1 < len(lines) and "#" in lines[k + 1]):
        return True
    for line in reversed(lines[:k]):
        text = line.strip()
        if not text or text.startswith(("def ", "class ", '"""')) or text.endswith('"""'):
            return False
        if text.startswith("#"):
            return True
    return False


def test_every_suppression_says_why() -> None:
    seen, silent = 0, []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = str(path.relative_to(ROOT))
            lines = path.read_text(encoding="utf-8").splitlines()
            for k, line in enumerate(lines):
                if re.search(r"\bsuppress\(", line.split("#")[0]) and "def " not in line:
                    seen += 1
                    if not _reason(lines, k):
                        silent.append(f"{rel}:{k + 1}: {line.strip()}")
    assert seen >= 20  # the scan finds them (the packages hold about 30)
    assert silent == []


def _heartbeat() -> mavlink.MAVLink_heartbeat_message:
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, mavlink.MAV_STATE_ACTIVE, 3)


def test_the_ground_station_counts_and_shows_refused_sends() -> None:
    # Linux refuses a broadcast from a socket without SO_BROADCAST (EACCES): a send that
    # fails every time, with no other host involved.
    link = UdpLink(GcsCodec(None, 1), [("255.255.255.255", 9)])
    try:
        link.send(_heartbeat(), None, 0.0)
        link.send(_heartbeat(), None, 0.1)
        assert (link.send_errors, link.bytes_out) == (2, 0)
    finally:
        link._sock.close()
    assert view.load_line(None, 0.0, 10.0, link.send_errors).endswith("2 sends refused")
    assert "refused" not in view.load_line(None, 0.0, 10.0, 0)


def test_link_statistics_not_written_are_reported(tmp_path: Path,
                                                  caplog: pytest.LogCaptureFixture) -> None:
    stats = tmp_path / "no-such-dir" / "link-stats.json"
    emu = Emulator(LinkConfig(), 1, tmp_path / "radios", stats_path=stats)
    emu.start()
    with caplog.at_level(logging.WARNING, logger="link.emulator"):
        emu.close()
    assert not stats.exists()
    assert any(str(stats) in r.getMessage() for r in caplog.records)


def test_the_obc_counts_ground_station_sends_refused(caplog: pytest.LogCaptureFixture) -> None:
    from obc.config import ObcConfig
    from obc.process import ObcEndpoints, ObcProcess

    local = ("127.0.0.1", 0)
    proc = ObcProcess(ObcConfig(1, 1), ObcEndpoints(sim=("127.0.0.1", 9), hil_bind=local,
                                                    gcs_bind=local,
                                                    gcs_out=[("255.255.255.255", 9)]),
                      None, None)
    try:
        with caplog.at_level(logging.WARNING, logger="obc"):
            proc._gcs_send(b"\xfd")
            proc._gcs_send(b"\xfd")
        assert proc.stats["gcs_send_errors"] == 2  # reported in the journal's exit event
        told = [r.getMessage() for r in caplog.records if "refused" in r.getMessage()]
        assert len(told) == 1 and "255.255.255.255:9" in told[0]  # once, not every period
    finally:
        proc.close()
