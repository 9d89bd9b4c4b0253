"""Peer masters run from the tests: libcosim (libcosimpy), on an .ssp exactly as it is, or on one FMU."""

from __future__ import annotations

from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
from pathlib import Path

import numpy as np


def libcosim_run(ssp: Path, stop: float, step: float, signals: list[tuple[str, str]],
                 scenario: Path | None = None) -> dict[str, np.ndarray]:
    """The archive in libcosim exactly as it is: its algorithm, step and thread count come from
    the file's OSP annotation; `scenario`: an OSP scenario file, loaded into its scenario manager
    before the first step. Every communication point of `signals`, by 'component.variable'."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    return _observed(CosimExecution.from_ssp_file(str(ssp)), stop, step, signals, scenario)


def libcosim_fmu_run(fmu: Path, stop: float, step: float, variables: list[str]) -> dict[str, np.ndarray]:
    """One FMU in libcosim (a local slave named 'fmu', stepped every `step` in the calling
    thread): every communication point of `variables`, by name, as 'fmu.name'."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=int(round(step * 1e9)))
    execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmu), instance_name="fmu"))
    return _observed(execution, stop, step, [("fmu", v) for v in variables])


def _observed(execution, stop: float, step: float, signals: list[tuple[str, str]], scenario: Path | None = None):
    from libcosimpy._internal import libcosimc, wrap_function
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    n = int(round(stop / step)) + 1
    observer = CosimObserver.create_time_series(buffer_size=n + 10)
    execution.add_observer(observer)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {}
    for comp, var in signals:
        refs[comp, var] = next(v.reference for v in execution.slave_variables(index[comp]) if v.name.decode() == var)
        observer.start_time_series(index[comp], refs[comp, var], CosimVariableType.REAL)
    if scenario is not None:
        manager = CosimManipulator.create_scenario_manager()
        execution.add_manipulator(manager)
        assert execution.load_scenario(manager, str(scenario))
    assert execution.simulate_until(int(round(stop * 1e9)))
    # libcosimpy's own reader drops samples whose step number is 0; read through the C API
    samples = wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples",
                            argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t, c_double * n,
                                      c_int64 * n, c_int64 * n], restype=c_int64)
    out = {}
    for comp, var in signals:
        values, steps, times = (c_double * n)(), (c_int64 * n)(), (c_int64 * n)()
        got = samples(observer._CosimObserver__ptr, index[comp], refs[comp, var], 0, n, values, steps, times)
        assert got == n, f"libcosim returned {got} samples of {comp}.{var}, expected {n}"
        out[f"{comp}.{var}"] = np.array(values[:])
        out["time"] = np.array(times[:]) * 1e-9
    return out
