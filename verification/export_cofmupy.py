"""One variant of the SSP as a CoFmuPy configuration, and the driver that runs it in CoFmuPy.

    python -m verification.interop export cofmupy [--ssp S] [--variant V] [--out DIR]

writes, for case ``C`` (default ``fsmc-nominal``):

``DIR/C.json``
    the CoFmuPy configuration (``cofmupy.Coordinator().start("C.json")``): the four FMUs
    (copied from the SSP beside it), the SSD's connections, ``cosim_method: gauss_seidel`` and,
    per FMU, an ``initialization`` block with every Real parameter of the case's parameter sets
    and the value of every connected input at t0 (what our master transfers after
    Initialization Mode). Without those inputs CoFmuPy starts every input at 0.
``DIR/C.api.json``
    what the JSON cannot express, for the API workaround below: the String and Boolean
    parameters (CoFmuPy 1.0.0 sets every ``initialization`` value with fmi2SetReal) and the
    feedthrough order of our master (CoFmuPy orders FMUs by strongly connected components of
    the connection graph; inside the Plant-Controller loop the order is a Python ``set``'s,
    which depends on PYTHONHASHSEED).

The driver half runs inside CoFmuPy's own virtual environment (it pins fmpy 0.3.20 and
pythonfmu 0.6.3, so it cannot share this project's), as

    <venv>/bin/python -m verification.export_cofmupy run DIR/C.json --stop T --step H --out R.npz
                                                       [--api]
    <venv>/bin/python -m verification.export_cofmupy probe DIR/C.json   # typed values in JSON
    <venv>/bin/python -m verification.export_cofmupy order DIR/C.json   # its sequence order

and imports only the standard library, numpy and cofmupy. ``--api`` is the workaround that was
run for what the JSON cannot express: build the coordinator's parts as ``Coordinator.start``
does, but between ``DefaultMaster(...)`` (fmi2Instantiate) and ``init_simulation``
(fmi2SetupExperiment) call fmpy's ``setString`` / ``setBoolean`` on each handler's FMU, and
give ``DefaultMaster`` our feedthrough order as ``sequence_order``. The FMUs are not changed.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

#: fmpy FMU2Slave setters for the parameter types CoFmuPy's JSON cannot carry.
TYPED_SETTERS = {"String": "setString", "Boolean": "setBoolean", "Integer": "setInteger"}


# -- export (this project's venv) ------------------------------------------------------------
def initial_values(system, stop: float) -> dict[str, float]:
    """Every output at t0 as our master has it after Initialization Mode and the first
    exchange, ``{"Component.variable": value}`` (this instantiates the FMUs once)."""
    from cosim import CoSimulation
    sim = CoSimulation(system)
    try:
        sim.initialize(system.experiment.start_time, stop)
        sim.exchange()
        return dict(zip(sim.columns, sim.outputs.tolist()))
    finally:
        sim.close()


def initial_inputs(system, stop: float) -> dict[str, float]:
    """Every connected input's value at t0, ``{"Component.input": value}``: its source's
    output after Initialization Mode (``initial_values``)."""
    t0 = initial_values(system, stop)
    return {f"{c.end_element}.{c.end_connector}": t0[f"{c.start_element}.{c.start_connector}"]
            for c in system.connections}


def configuration(system, stop: float) -> tuple[dict, dict]:
    """(CoFmuPy configuration, the API side file) of one system description; FMU paths are
    the FMU file names (CoFmuPy looks for them under the configuration's folder)."""
    from cosim import CoSimulation
    inputs = initial_inputs(system, stop)
    fmus, typed = [], {}
    for name, comp in system.components.items():
        init = {}
        for pname, value in comp.parameters.items():
            if isinstance(value, (bool, str)):
                typed.setdefault(name, {})[pname] = \
                    ["Boolean" if isinstance(value, bool) else "String", value]
            else:
                init[pname] = float(value)
        for c in system.connections:
            if c.end_element == name:
                init[c.end_connector] = inputs[f"{name}.{c.end_connector}"]
        fmus.append({"id": name, "name": name, "path": comp.source.name, "initialization": init})
    connections = [{"source": {"id": c.start_element, "variable": c.start_connector,
                               "type": "fmu", "unit": ""},
                    "target": [{"id": c.end_element, "variable": c.end_connector,
                                "type": "fmu", "unit": ""}]}
                   for c in system.connections]
    order = CoSimulation(system).order  # reads the model descriptions only
    config = {"root": "", "edge_sep": " -> ", "cosim_method": "gauss_seidel", "iterative": False,
              "fmus": fmus, "connections": connections}
    return config, {"typed_parameters": typed, "sequence_order": [[n] for n in order]}


def stage(ssp: Path | str, case: str, out: Path | str, overrides: dict | None = None):
    """The case's system description, its FMUs copied into the folder ``out`` (created) for an
    engine that wants them beside its configuration. ``overrides``:
    ``{"Component.variable": value}`` applied over the case's parameter sets."""
    import shutil

    from cosim import read_system_description
    from cosim.ssd import with_parameters
    system = with_parameters(read_system_description(ssp, case), overrides or {})
    Path(out).mkdir(parents=True, exist_ok=True)
    for comp in system.components.values():
        shutil.copyfile(comp.source, Path(out) / comp.source.name)
    return system


def export(ssp: Path | str, case: str, out: Path | str, stop: float,
           overrides: dict | None = None) -> Path:
    """Write ``out/<case>.json``, ``out/<case>.api.json`` and the FMUs; return the JSON path
    (``overrides`` as in ``stage``)."""
    system, out = stage(ssp, case, out, overrides), Path(out)
    config, api = configuration(system, stop)
    path = out / f"{case}.json"
    path.write_text(json.dumps(config, indent=1) + "\n")
    (out / f"{case}.api.json").write_text(json.dumps(api, indent=1) + "\n")
    return path


# -- driver (CoFmuPy's venv: stdlib, numpy, cofmupy only) ----------------------------------
def _coordinator_api(config: Path, api: dict):
    """``Coordinator.start`` step by step, with the typed parameters set between
    fmi2Instantiate and fmi2SetupExperiment and our feedthrough order."""
    from cofmupy import Coordinator
    from cofmupy.data_storage.storage_handler import StorageHandler
    from cofmupy.master import DefaultMaster
    c = Coordinator()
    c.parse_config(str(config))
    c.start_graph_engine(c.config_parser.graph_config)
    mc = c.config_parser.master_config
    c.master = DefaultMaster(fmu_config_list=mc["fmus"], connections=mc["connections"],
                             sequence_order=api["sequence_order"],
                             cosim_method=mc["cosim_method"], iterative=mc["iterative"])
    for fmu_id, values in api["typed_parameters"].items():
        handler = c.master.fmu_handlers[fmu_id]
        for name, (kind, value) in values.items():
            setter = getattr(handler.fmu, TYPED_SETTERS[kind])
            setter([handler.var_name2attr[name].valueReference], [value])
    c.master.init_simulation(input_dict={})
    c.load_stream_handlers(c.config_parser.stream_handlers)
    c.storage_handler = StorageHandler()
    c.load_data_storages(c.config_parser.data_storages)
    return c


def _probe(config: Path, fmu_id: str, name: str, value) -> str:
    """Put one typed parameter into the JSON's initialization and start CoFmuPy: the error."""
    from cofmupy import Coordinator
    data = json.loads(config.read_text())
    for fmu in data["fmus"]:
        if fmu["id"] == fmu_id:
            fmu["initialization"][name] = value
    probe = config.with_name(f".probe-{fmu_id}-{config.name}")
    probe.write_text(json.dumps(data))
    try:
        Coordinator().start(str(probe))
        return "accepted"
    except Exception as exc:  # the message is the measurement
        return f"{type(exc).__name__}: {str(exc).splitlines()[0][:160]}"
    finally:
        probe.unlink()


def run(config: Path, stop: float, step: float, use_api: bool) -> dict:
    """Run ``config`` for round(stop/step) steps of ``step``; results and facts."""
    import numpy as np
    from cofmupy import Coordinator
    import cofmupy
    api = json.loads(config.with_suffix(".api.json").read_text())
    start = time.perf_counter()
    if use_api:
        c = _coordinator_api(config, api)
    else:
        c = Coordinator()
        c.start(str(config))
    plant_u = {k: v[0] for k, v in c.master.get_input_dict()["Plant"].items()
               if k.startswith("u.")}
    for _ in range(int(round(stop / step))):
        c.do_step(step)
    wall = time.perf_counter() - start
    raw = c.get_results()
    arrays = {"time" if k == "time" else f"{k[0]}.{k[1]}": np.asarray(v, dtype=float)
              for k, v in raw.items()}
    return {"arrays": arrays, "wall": wall, "plant_u_first_step": plant_u,
            "sequence_order": c.master.sequence_order, "cofmupy": cofmupy.__version__,
            "pythonhashseed": os.environ.get("PYTHONHASHSEED", "random"),
            "pythonfmu_loaded": getattr(sys.modules.get("pythonfmu"), "__file__", None)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="run a CoFmuPy configuration (in its venv)")
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run CONFIG, write the results (.npz) and facts (.json)")
    r.add_argument("config", type=Path)
    r.add_argument("--stop", type=float, required=True)
    r.add_argument("--step", type=float, required=True)
    r.add_argument("--out", type=Path, required=True, help="results .npz; facts beside (.json)")
    r.add_argument("--api", action="store_true", help="the typed-parameter/order workaround")
    p = sub.add_parser("probe", help="print (JSON) what CoFmuPy does with each typed parameter "
                                     "put into its JSON")
    p.add_argument("config", type=Path)
    o = sub.add_parser("order", help="print (JSON) the sequence order CoFmuPy's graph engine "
                                     "computes in this interpreter (it depends on PYTHONHASHSEED)")
    o.add_argument("config", type=Path)
    args = parser.parse_args(argv)
    config = args.config.resolve()
    if args.command == "order":
        from cofmupy import Coordinator
        c = Coordinator()
        c.parse_config(str(config))
        c.start_graph_engine(c.config_parser.graph_config)
        print(json.dumps(c.graph_engine.sequence_order))
        return 0
    if args.command == "probe":
        api = json.loads(config.with_suffix(".api.json").read_text())
        print(json.dumps({f"{fmu}.{name}": [kind, _probe(config, fmu, name, value)]
                          for fmu, values in api["typed_parameters"].items()
                          for name, (kind, value) in values.items()}))
        return 0
    import numpy as np
    result = run(config, args.stop, args.step, args.api)
    np.savez(args.out, **result.pop("arrays"))
    args.out.with_suffix(".json").write_text(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
