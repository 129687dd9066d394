"""Native FMUs for robots of n = 1 and 6 joints, from the pythonfmu twins of those robots.

``build_fmus.py --robot FILE`` builds the twins for an n-joint robot; the generator takes each
twin's model description and start values, and the block sources are compiled against the static
libraries of ``make native`` (the pinocchio translation unit does not depend on n: nothing in the
C++ is sized by a literal). The native SSP then runs through our master and must give the twin
SSP's numbers: bit for bit on this machine.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim
from fmus import build as build_fmus
from native_helpers import MODELS, ROOT, native_dir  # noqa: F401
from spacerobot import robot

sys.path.insert(0, str(ROOT / "native"))
import build as native_build  # noqa: E402
import generate  # noqa: E402

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
SRC = ROOT / "native" / "src"
FLAGS = ["-std=c++17", "-O2", "-DNDEBUG", "-ffp-contract=off", "-fPIC", "-fvisibility=hidden",
         f"-I{SRC}", f"-I{ROOT / 'native' / 'include'}"]


def compile_set(twins: Path, libs: Path, out: Path) -> Path:
    """Native FMUs and SSP in ``out`` for the twins in ``twins``; return the SSP."""
    cxx = shutil.which("c++") or shutil.which("g++")
    common = []
    for name in ("instance", "fmi2_functions"):  # the FMI layer does not depend on the model
        obj = out / f"{name}.o"
        subprocess.run([cxx, *FLAGS, "-c", str(SRC / "fmi" / f"{name}.cpp"), "-o", str(obj)],
                       check=True)
        common.append(str(obj))
    for model in MODELS:
        gen = out / "gen" / model
        generate.generate(twins / f"{model}.fmu", gen, "test")
        so = out / f"{model}.so"
        subprocess.run([cxx, *FLAGS, "-shared", f"-I{gen}", str(SRC / "models" / f"{model.lower()}.cpp"),
                        str(SRC / "fmi" / "model_info.cpp"), *common,
                        str(libs / "libnative_core.a"), str(libs / "libnative_dynamics.a"),
                        "-static-libstdc++", "-static-libgcc",
                        f"-Wl,--version-script={SRC / 'fmi' / 'exports.map'}", "-o", str(so)],
                       check=True)
        with zipfile.ZipFile(out / f"{model}.fmu", "w") as z:
            z.write(gen / "modelDescription.xml", "modelDescription.xml")
            z.write(so, f"binaries/linux64/{model}.so")
    return native_build.build_ssp(twins / "SpaceRobot.ssp", out, MODELS)


@pytest.mark.parametrize("n", [1, 6])
def test_native_fmus_for_n_joints_equal_their_twins(native_dir, tmp_path, n):  # noqa: F811
    twins = tmp_path / "twins"
    twins.mkdir()
    robot_file = twins / "robot.toml"
    robot_file.write_text(robot.nominal().with_links(n).to_toml())
    assert build_fmus.main(["--out", str(twins), "--robot", str(robot_file)]) == 0
    native = tmp_path / "native"
    native.mkdir()
    ssp = compile_set(twins, native_dir / "cmake", native)
    for case in ("fsmc", "smc"):  # the variants of an SSP built for a robot file
        python = cosim.simulate(twins / "SpaceRobot.ssp", variant=case, stop=2.0)
        ours = cosim.simulate(ssp, variant=case, stop=2.0)
        assert sum(k.startswith("Plant.q.th") and k[10:].isdigit() for k in ours) == n
        for key in python:
            np.testing.assert_array_equal(ours[key], python[key], err_msg=f"{case} {key}")
        assert python[f"Plant.q.th{n}"][-1] != python[f"Plant.q.th{n}"][0]  # it moved
