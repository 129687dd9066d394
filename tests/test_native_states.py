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

import struct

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


@pytest.fixture
def plant(native_dir, tmp_path):  # noqa: F811
    fmu = Fmu(native_dir, "Plant", tmp_path)
    s = fmu.instance()
    fmu.initialize(s)
    fmu.steps(s, 0, 3)
    yield s, fmu.vr
    Fmu.close(s)


def _refused(s, vr, blob: bytes, message_part: str, capfd):
    before = (s.getReal([vr["q.x"], vr["base.mass"]]), s.getReal([vr["qd.th1"]]))
    state = s.deSerializeFMUstate(blob)
    with pytest.raises(Exception):
        s.setFMUstate(state)
    s.freeFMUstate(state)
    assert (s.getReal([vr["q.x"], vr["base.mass"]]), s.getReal([vr["qd.th1"]])) == before
    s.doStep(3e-3, 1e-3)  # the instance still steps, from where it was
    assert np.isfinite(s.getReal([vr["q.x"]])[0])


def test_an_internal_state_of_one_element_is_refused(plant, capfd):
    s, vr = plant
    layout = Layout(s.serializeFMUstate(s.getFMUstate()))
    m = struct.unpack_from("<Q", layout.blob, layout.internal)[0]
    assert m == 18  # q and qd of the paper's robot
    short = layout.blob[:layout.internal] + struct.pack("<Qd", 1, 0.5) + bytes(8)
    layout.blob = bytearray(short)
    _refused(s, vr, layout.sealed(), "holds 18 numbers", capfd)


def test_an_empty_internal_state_is_refused(plant, capfd):
    s, vr = plant
    layout = Layout(s.serializeFMUstate(s.getFMUstate()))
    layout.blob = bytearray(layout.blob[:layout.internal] + struct.pack("<Q", 0) + bytes(8))
    _refused(s, vr, layout.sealed(), "holds 18 numbers", capfd)


def test_a_stepping_state_flagged_not_initialized_is_refused(plant, capfd):
    s, vr = plant
    layout = Layout(s.serializeFMUstate(s.getFMUstate()))
    struct.pack_into("<Q", layout.blob, layout.initialized, 0)
    _refused(s, vr, layout.sealed(), "not initialized", capfd)


def test_a_state_with_an_invalid_parameter_changes_nothing(plant, capfd):
    """base.mass = -1 in the saved values: configure refuses it, and the instance keeps its own
    values, time and state (then steps on)."""
    s, vr = plant
    layout = Layout(s.serializeFMUstate(s.getFMUstate()))
    struct.pack_into("<d", layout.blob, layout.reals + 8 * vr["base.mass"], -1.0)
    struct.pack_into("<d", layout.blob, layout.time, 99.0)
    _refused(s, vr, layout.sealed(), "base.mass", capfd)


def test_a_non_finite_plant_state_is_refused(plant, capfd):
    s, vr = plant
    layout = Layout(s.serializeFMUstate(s.getFMUstate()))
    struct.pack_into("<d", layout.blob, layout.internal + 8, float("nan"))
    _refused(s, vr, layout.sealed(), "non-finite", capfd)


def test_an_unedited_state_still_restores_exactly(plant):
    s, vr = plant
    blob = s.serializeFMUstate(s.getFMUstate())
    q = s.getReal([vr["q.x"]])
    s.doStep(3e-3, 1e-3)
    state = s.deSerializeFMUstate(blob)
    s.setFMUstate(state)
    s.freeFMUstate(state)
    assert s.getReal([vr["q.x"]]) == q
