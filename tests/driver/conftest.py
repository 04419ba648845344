"""Fixtures of the driver tests: emulated DU ROBOs on real pseudo-terminals.

Every test talks to the emulator through a pty, with pyserial on the host side; nothing on the
serial line is mocked.  Waits use generous timeouts, so a loaded machine slows the tests down
rather than failing them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from mactrack.emulator import EmulatorSpec, PtyServer


@pytest.fixture
def emulator(tmp_path: Path) -> Iterator[Callable[..., PtyServer]]:
    """Start emulated robots in background threads: ``emulator(spec, eta_m_s=...)``.

    Each one gets a link ``tmp_path/duroboN`` to its pty; all are closed after the test.
    """
    servers: list[PtyServer] = []

    def start(spec: EmulatorSpec | None = None, **kwargs: Any) -> PtyServer:
        link = tmp_path / f"durobo{len(servers)}"
        server = PtyServer(spec or EmulatorSpec(), link_path=link, **kwargs).start()
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.close()
