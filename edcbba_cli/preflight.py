"""What ``edcbba run`` checks before it creates anything: the output folder, the scheduler.

Each check fails with one line (exit 2) saying what is wrong and where, within seconds.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from edcbba.experiment import probe_scheduler
from edcbba_cli.output import fail


def describe(exc: OSError) -> str:
    """An OS error as ``reason [ENAME] (path)``, one line."""
    name = errno.errorcode.get(exc.errno or -1)
    reason = exc.strerror or str(exc) or type(exc).__name__
    where = f" ({exc.filename})" if exc.filename else ""
    return f"{reason}{f' [{name}]' if name else ''}{where}"


def _nearest_existing(path: Path) -> Path:
    probe = path
    while True:
        try:
            probe.stat()
            return probe
        except (FileNotFoundError, NotADirectoryError):
            if probe.parent == probe:
                return probe
            probe = probe.parent


def check_out_folder(out_dir: Path) -> None:
    """Fail unless ``out_dir`` is a folder, or can be made one, that this process can write.

    Nothing is created: the nearest existing folder on the way is checked instead.
    """
    shown = f"--out = {str(out_dir)!r}"
    try:
        existing = _nearest_existing(out_dir.absolute())
        if not existing.is_dir():
            fail(f"{shown}: {existing} is a file, not a folder")
        if not os.access(existing, os.W_OK | os.X_OK):
            readonly = os.statvfs(existing).f_flag & os.ST_RDONLY
            why = "read-only file system [EROFS]" if readonly else "permission denied [EACCES]"
            fail(f"{shown}: cannot write in {existing} ({why})")
    except OSError as exc:
        fail(f"{shown}: cannot be checked: {describe(exc)}")


def check_scheduler(scheduler: str | None) -> None:
    """Fail unless ``scheduler`` is ``local``, None, or an address something answers at."""
    if scheduler is None or scheduler == "local":
        return
    try:
        probe_scheduler(scheduler)
    except ValueError as exc:
        fail(f"--scheduler = {scheduler!r}: {exc}")
    except OSError as exc:
        fail(f"--scheduler = {scheduler!r}: {exc}; is the scheduler running?")


def check_ns3_backend(specs) -> None:
    """If a run uses ``channel.backend: ns3``, its bridge is built now, or exit 2 naming apt."""
    if not any(spec.scenario.channel_config.backend == "ns3" for spec in specs):
        return
    from netsim.ns3 import Ns3Unavailable, bridge_binary

    try:
        bridge_binary()
    except Ns3Unavailable as exc:
        fail(str(exc))
