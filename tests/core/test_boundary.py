"""edcbba.core is pure: no SimPy, no netsim, no I/O layer (STYLE.md, 1)."""

from __future__ import annotations

import subprocess
import sys


def test_core_imports_only_numpy_and_stdlib():
    code = (
        "import sys, edcbba.core; "
        "bad = [m for m in ('simpy', 'netsim', 'pandas', 'pydantic', 'yaml', 'edcbba.run') "
        "if m in sys.modules]; "
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
