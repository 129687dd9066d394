"""Edited FMU states: a saved state of a native FMU whose bytes were changed and whose checksum
was recomputed (what a tool that stores states on disk, or a corrupted file, gives back) is
validated against the instance before anything is applied, and a refused restore changes
nothing (issue 28: an internal state of one element read past its end, an uninitialized state
dereferenced a null plant, a refused restore left base.mass at -1).

The serialized layout (native/src/fmi/instance.cpp, Instance::serialize): magic (8 bytes), GUID
(u64 length + bytes), state, n, n reals, n booleans (u64), n strings, time, clock base, clock
step, clock count, has_stop, stop, initialized, dirty, bad_outputs (string), m, m internal
doubles, FNV-1a 64 checksum of everything before it.
"""
from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmu_helpers import Fmu
from native_helpers import native_dir  # noqa: F401

pytestmark = pytest.mark.fmu


def fnv1a(data: bytes) -> int:
    h = 1469598103934665603
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


class Layout:
    """Offsets of the fields of one serialized state."""

    def __init__(self, blob: bytes):
        self.blob = bytearray(blob)
        p = 8
        n = struct.unpack_from("<Q", blob, p)[0]
        p += 8 + n                                  # GUID
        self.state = p
        p += 8
        n = struct.unpack_from("<Q", blob, p)[0]
        p += 8
        self.reals = p
        p += 8 * n + 8 * n                          # reals, booleans
        for _ in range(n):                          # strings
            p += 8 + struct.unpack_from("<Q", blob, p)[0]
        self.time = p
        p += 8 * 6                                  # time, base, step, count, has_stop, stop
        self.initialized = p
        p += 16                                     # initialized, dirty
        p += 8 + struct.unpack_from("<Q", blob, p)[0]  # bad_outputs
        self.internal = p

    def sealed(self) -> bytes:
        body = bytes(self.blob[:-8])
        return body + struct.pack("<Q", fnv1a(body))


def started_plant(native: Path, tmp: Path):
    """A native Plant instance after three steps, and its value references."""
    fmu = Fmu(native, "Plant", tmp)
    s = fmu.instance()
    fmu.initialize(s)
    fmu.steps(s, 0, 3)
    return s, fmu.vr


def refused(s, vr, blob: bytes) -> None:
    """``blob`` is deserialized but refused by fmi2SetFMUstate; values and time unchanged; the
    instance steps on from where it was."""
    before = (s.getReal([vr["q.x"], vr["base.mass"]]), s.getReal([vr["qd.th1"]]))
    state = s.deSerializeFMUstate(blob)
    try:
        s.setFMUstate(state)
    except Exception:  # noqa: BLE001 - fmpy raises on the fmi2Error it must get
        pass
    else:
        raise AssertionError("the edited state was accepted")
    s.freeFMUstate(state)
    assert (s.getReal([vr["q.x"], vr["base.mass"]]), s.getReal([vr["qd.th1"]])) == before
    s.doStep(3e-3, 1e-3)
    assert np.isfinite(s.getReal([vr["q.x"]])[0])


def edit(case: str, layout: Layout, vr: dict) -> None:
    """Spoil ``layout``'s bytes as ``case`` says."""
    if case in ("one element", "empty"):
        m = struct.unpack_from("<Q", layout.blob, layout.internal)[0]
        assert m == 18  # q and qd of the paper's robot
        tail = struct.pack("<Qd", 1, 0.5) if case == "one element" else struct.pack("<Q", 0)
        layout.blob = bytearray(layout.blob[:layout.internal] + tail + bytes(8))
    elif case == "not initialized":
        struct.pack_into("<Q", layout.blob, layout.initialized, 0)
    elif case == "invalid parameter":  # base.mass = -1 and time 99 in the saved values
        struct.pack_into("<d", layout.blob, layout.reals + 8 * vr["base.mass"], -1.0)
        struct.pack_into("<d", layout.blob, layout.time, 99.0)
    elif case == "non-finite":
        struct.pack_into("<d", layout.blob, layout.internal + 8, float("nan"))
    else:
        raise ValueError(case)


def run_case(case: str, native: str, tmp: str) -> None:
    """One case, in this process (the test runs it in a child: a crash fails it, not the run)."""
    s, vr = started_plant(Path(native), Path(tmp))
    layout = Layout(s.serializeFMUstate(s.getFMUstate()))
    edit(case, layout, vr)
    refused(s, vr, layout.sealed())
    Fmu.close(s)


CASES = ["one element", "empty", "not initialized", "invalid parameter", "non-finite"]


@pytest.mark.parametrize("case", CASES)
def test_an_edited_state_is_refused_and_changes_nothing(native_dir, tmp_path, case):  # noqa: F811
    """Each case in a child process (a crash there is this test's failure, with its output):
    an internal vector of 1 or 0 elements, a stepping state flagged not initialized, base.mass
    = -1 with time 99, a non-finite plant state."""
    code = (f"import test_native_states as t; t.run_case({case!r}, {str(native_dir)!r}, "
            f"{str(tmp_path)!r})")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, env=env)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-3000:])


def test_an_unedited_state_still_restores_exactly(native_dir, tmp_path):  # noqa: F811
    s, vr = started_plant(native_dir, tmp_path)
    blob = s.serializeFMUstate(s.getFMUstate())
    q = s.getReal([vr["q.x"]])
    s.doStep(3e-3, 1e-3)
    state = s.deSerializeFMUstate(blob)
    s.setFMUstate(state)
    s.freeFMUstate(state)
    assert s.getReal([vr["q.x"]]) == q
    Fmu.close(s)
