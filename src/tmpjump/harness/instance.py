"""One FMU instance driven call by call through fmpy (FMI 2 or FMI 3, ME or CS).

:func:`fmpy.simulate_fmu` runs whole simulations; this module is for the probes that need the
individual calls: setting continuous states, reading derivatives and directional derivatives,
one ``doStep`` per grid point. Names are resolved to value references from the FMU's own
modelDescription; the FMI call statuses are checked by fmpy (an Error raises).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any, Iterator, Sequence

import numpy as np
from fmpy import instantiate_fmu
from fmpy.simulation import apply_start_values

from tmpjump.harness.fmus import FMUInfo, HarnessError, xml_start_values


class Instance:
    """An initialised FMU instance (ME: in continuous-time mode; CS: ready to step)."""

    def __init__(self, info: FMUInfo, interface: str, fmu: Any) -> None:
        self.info = info
        self.interface = interface
        self.fmu = fmu
        self.fmi3 = info.fmi_major >= 3
        md = info.description
        self.state_refs = [d.variable.derivative.valueReference for d in md.derivatives] if interface == "ME" else []
        self.derivative_refs = [d.variable.valueReference for d in md.derivatives] if interface == "ME" else []
        self.state_names = [d.variable.derivative.name for d in md.derivatives] if interface == "ME" else []
        self.n_states = len(self.state_refs)
        # Buffers reused by the hot calls of an integrator (set states, get derivatives).
        self._x = np.zeros(max(self.n_states, 1))
        self._dx = np.zeros(max(self.n_states, 1))
        self._x_ptr = self._x.ctypes.data_as(_double_p())
        self._dx_ptr = self._dx.ctypes.data_as(_double_p())
        self._refs: dict[tuple[str, ...], list[int]] = {}

    # -- values ------------------------------------------------------------------------------
    def refs(self, names: Sequence[str]) -> list[int]:
        key = tuple(names)
        if key not in self._refs:
            try:
                self._refs[key] = [self.info.variables[n].valueReference for n in names]
            except KeyError as exc:
                raise HarnessError(f"{self.info.label} has no variable {exc.args[0]!r}") from exc
        return self._refs[key]

    def get(self, names: Sequence[str]) -> np.ndarray:
        """Real (Float64) values of the named variables."""
        vrs = self.refs(names)
        values = self.fmu.getFloat64(vrs) if self.fmi3 else self.fmu.getReal(vrs)
        return np.array(values, dtype=float)

    def get_any(self, names: Sequence[str]) -> np.ndarray:
        """Values of variables of any scalar type (Real, Integer, Boolean) as floats."""
        out = np.empty(len(names))
        for k, name in enumerate(names):
            var = self.info.variables.get(name)
            if var is None:
                raise HarnessError(f"{self.info.label} has no variable {name!r}")
            vr = [var.valueReference]
            if var.type in ("Real", "Float64"):
                out[k] = self.get([name])[0]
            elif var.type == "Boolean":
                out[k] = float(bool(self.fmu.getBoolean(vr)[0]))
            elif self.fmi3:
                out[k] = float(self.fmu.getInt32(vr)[0]) if var.type == "Int32" else float(self.fmu.getInt64(vr)[0])
            else:
                out[k] = float(self.fmu.getInteger(vr)[0])
        return out

    def set(self, names: Sequence[str], values: Sequence[float] | np.ndarray) -> None:
        vrs = self.refs(names)
        if self.fmi3:
            self.fmu.setFloat64(vrs, [float(v) for v in values])
        else:
            self.fmu.setReal(vrs, [float(v) for v in values])

    # -- model exchange ------------------------------------------------------------------------
    def _need_me(self) -> None:
        if self.interface != "ME":
            raise HarnessError(f"{self.info.label}: this call needs the Model Exchange interface")

    def states(self) -> np.ndarray:
        self._need_me()
        x = np.zeros(self.n_states)
        self.fmu.getContinuousStates(x.ctypes.data_as(_double_p()), self.n_states)
        return x

    def set_states(self, x: Sequence[float] | np.ndarray) -> None:
        self._need_me()
        self._x[: self.n_states] = x
        self.fmu.setContinuousStates(self._x_ptr, self.n_states)

    def derivatives(self) -> np.ndarray:
        self._need_me()
        if self.fmi3:
            self.fmu.getContinuousStateDerivatives(self._dx_ptr, self.n_states)
        else:
            self.fmu.getDerivatives(self._dx_ptr, self.n_states)
        return self._dx[: self.n_states].copy()

    def set_time(self, t: float) -> None:
        self._need_me()
        self.fmu.setTime(float(t))

    @property
    def n_event_indicators(self) -> int:
        return int(self.info.description.numberOfEventIndicators or 0)

    def event_indicators(self) -> np.ndarray:
        self._need_me()
        z = np.zeros(max(self.n_event_indicators, 1))
        if self.n_event_indicators:
            self.fmu.getEventIndicators(z.ctypes.data_as(_double_p()), self.n_event_indicators)
        return z[: self.n_event_indicators]

    def event_update(self) -> None:
        """Enter event mode, iterate the discrete states to a fixed point, return to continuous time."""
        self._need_me()
        self.fmu.enterEventMode()
        _finish_initialization_me(self.fmu, self.fmi3)

    def directional_derivative(self, unknown_refs: Sequence[int], known_refs: Sequence[int],
                               seed: Sequence[float]) -> np.ndarray:
        """d(unknowns) for a change ``seed`` of the knowns (one column of a Jacobian for a unit seed)."""
        values = self.fmu.getDirectionalDerivative(list(unknown_refs), list(known_refs), list(seed))
        return np.array(values, dtype=float)

    # -- co-simulation -------------------------------------------------------------------------
    def do_step(self, t: float, h: float) -> None:
        if self.interface != "CS":
            raise HarnessError(f"{self.info.label}: doStep needs the Co-Simulation interface")
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)


def _double_p() -> Any:
    import ctypes

    return ctypes.POINTER(ctypes.c_double)


def _finish_initialization_me(fmu: Any, fmi3: bool) -> None:
    """In event mode: iterate the discrete states to a fixed point, enter continuous-time mode."""
    for _ in range(100):
        if fmi3:
            need_update = fmu.updateDiscreteStates()[0]
        else:
            need_update = fmu.newDiscreteStates()[0]
        if not need_update:
            break
    else:
        raise HarnessError("the FMU's event iteration did not converge in 100 rounds")
    fmu.enterContinuousTimeMode()


@contextmanager
def open_instance(info: FMUInfo, interface: str, start_values: dict[str, Any] | None = None,
                  apply_defaults: bool = False, start_time: float = 0.0,
                  tolerance: float | None = None) -> Iterator[Instance]:
    """Instantiate and initialise the FMU; terminate and free it afterwards.

    Parameters
    ----------
    info : FMUInfo
    interface : {"ME", "CS"}
    start_values : dict, optional
        Variable name -> value (SI; enumerations as their integer value).
    apply_defaults : bool
        Also set every start value of modelDescription.xml first (as most importers do).
    """
    if interface not in info.interfaces:
        raise HarnessError(f"{info.label} has no {interface} interface")
    md = info.description
    fmi3 = info.fmi_major >= 3
    fmu = instantiate_fmu(str(info.unzipdir), md, fmi_type="ModelExchange" if interface == "ME" else "CoSimulation")
    values: dict[str, Any] = xml_start_values(info) if apply_defaults else {}
    values.update(start_values or {})
    try:
        if fmi3:
            apply_start_values(fmu, md, values)
            fmu.enterInitializationMode(tolerance=tolerance, startTime=start_time)
        else:
            fmu.setupExperiment(tolerance=tolerance, startTime=start_time)
            apply_start_values(fmu, md, values)
            fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        if interface == "ME":
            _finish_initialization_me(fmu, fmi3)
        instance = Instance(info, interface, fmu)
        yield instance
        fmu.terminate()
    finally:
        try:
            fmu.freeInstance()
        except Exception:  # noqa: BLE001 - freeing after a failed call must not hide the first error
            pass
