"""The pythonfmu machinery shared by the tmpjump slaves (TMPSpringDamper, TMPJumper).

The physics is not here: the slaves call :mod:`tmpjump`. This module turns the interface table
(:mod:`tmpjump.fmi.interface`, as :mod:`tmpjump_interface` maps it for pythonfmu) into pythonfmu
variables and makes every FMI entry point safe.

Why every entry point catches everything but one: the binary our build puts into the FMU
(``fmu_src/pythonfmu_export``, pythonfmu 0.7.0's wrapper with fixes) answers a Python exception
escaping a slave method with ``fmi2Error`` and keeps the instance; pythonfmu's own binaries (the
win64 DLL of the FMU) answer ``fmi2Fatal`` and release the instance's Python objects although
they stay in use. So the slaves raise only where a failing call is what the importer must see:

* invalid parameters make ``exitInitializationMode`` fail. The slave logs which parameter and
  why, then raises :class:`ParametersRefused`, so that a default ``fmpy.simulate_fmu`` call
  raises instead of returning rows of NaN that look like a result (a refused *step* comes too
  late: fmpy has already recorded the first row). Where pythonfmu's own binary over-releases
  after the exception (Windows), the slave keeps one extra reference to itself, its class and its
  log queue (:data:`_REFUSED`), so that the instance stays safe to reset and free;
* every problem is logged with status ``fmi2Error``, naming the variable, its value and what is
  allowed (our binary forwards errors whatever ``loggingOn`` says, as the FMI standard wants;
  pythonfmu's own only with ``loggingOn=True``);
* a quantity that cannot be computed reads as NaN (never silently: the error is logged);
* a ``fmi2DoStep`` that cannot be completed (a NaN input, a fold limit) is refused with
  ``fmi2Discard`` and a message naming the cause.

Fixed parameters are checked together at ``exitInitializationMode`` (one at a time, an
intermediate combination could be invalid); setting one after initialization is refused with an
error. Inputs are checked when set.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any, Callable, Optional

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

import tmpjump
from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper
from tmpjump.errors import InvalidParameterError, TMPJumpError

from tmpjump_interface import (CALCULATED_PARAMETER, DEFAULT_EXPERIMENTS, INPUT, MODEL_DESCRIPTIONS, OUTPUT,
                               PARAMETER, VARIABLES, Var)

STATE_FORMAT = "tmpjump-pythonfmu-state-1"
"""Tag of a serialized FMU state; a state of another format or model is refused."""

_CAUSALITY = {
    PARAMETER: Fmi2Causality.parameter,
    CALCULATED_PARAMETER: Fmi2Causality.calculatedParameter,
    INPUT: Fmi2Causality.input,
    OUTPUT: Fmi2Causality.output,
}
_VARIABILITY = {
    "fixed": Fmi2Variability.fixed,
    "continuous": Fmi2Variability.continuous,
    "discrete": Fmi2Variability.discrete,
}
_INITIAL = {"exact": Fmi2Initial.exact, "calculated": Fmi2Initial.calculated, None: None}
_SCALAR_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}

NAN = float("nan")

_REFUSED: list[tuple[Any, ...]] = []
"""Windows only: one extra reference to the slave, its class and its log queue per refused
initialization, which pythonfmu's own binary releases once more than it owns after the exception."""


class ParametersRefused(Exception):
    """Raised out of ``exitInitializationMode``: the importer gets fmi2Error (fmi2Fatal from
    pythonfmu's own binaries). The reason is the error message logged just before."""

_ENUMERATIONS = {v.name: v.enumeration for variables in VARIABLES.values() for v in variables
                 if v.enumeration is not None}
"""The enumeration behind each Integer parameter that stands for one (crease_law, liftoff)."""


def jumper_from_parameters(values: dict[str, Any]) -> Jumper:
    """The validated :class:`tmpjump.Jumper` of a set of FMU parameter values (SI).

    Raises
    ------
    InvalidParameterError
        Naming the first parameter outside its limits (MODEL.md, "Limits").
    """
    choices = {name: _choice(name, values[name]) for name in _ENUMERATIONS if name in values}
    design = TMPDesign(
        N=values["N"], alpha=values["alpha"], c=values["c"], d=values["d"], l=values["l"], m=values["m"],
        kM_hat=values["kM_hat"], kS_hat=values["kS_hat"], theta_M0=values["theta_M0"],
        theta_1=values["theta_1"], theta_2=values["theta_2"],
        main_fold_coefficient=values["main_fold_coefficient"], crease_law=choices["crease_law"])
    extra = {"g": values["g"]} if "g" in values else {}  # the jumper's parameters; the force element has none
    if "liftoff" in choices:
        extra["liftoff"] = choices["liftoff"]
    return Jumper(design=design, eta=values["eta"], m1=values["m1"], m2=values["m2"],
                  u_max=values["u_max"], **extra)


def _choice(name: str, value: Any) -> str:
    """tmpjump's choice (``"secant"``, ``"spring-only"``...) of the Integer value of an enumeration parameter."""
    enumeration = _ENUMERATIONS[name]
    choice = enumeration.choice_of(value)
    if choice is None:
        raise InvalidParameterError(name, value, enumeration.allowed)
    return choice


class TMPSlave(Fmi2Slave):
    """Base of the tmpjump slaves: variables from the interface table, safe FMI entry points.

    A subclass sets ``MODEL`` (a key of :data:`tmpjump_interface.VARIABLES`) and implements
    :meth:`_configure` (build its model from the parameters), :meth:`_compute` (one output or
    calculated parameter), :meth:`_input_problem`, :meth:`_step` and the state hooks
    :meth:`_dynamic_state` / :meth:`_restore_dynamic_state`.
    """

    MODEL: str = ""
    author = "tmpjump developers"
    license = "MIT"
    version = tmpjump.__version__

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.description = MODEL_DESCRIPTIONS[self.MODEL]
        self.default_experiment = DefaultExperiment(**DEFAULT_EXPERIMENTS[self.MODEL])
        self._specs: dict[str, Var] = {v.name: v for v in VARIABLES[self.MODEL]}
        self._values: dict[str, Any] = {v.name: v.start for v in self._specs.values()
                                        if v.causality in (PARAMETER, INPUT)}
        self._initialized = False
        self._config_key: Optional[tuple] = None
        self._config: Any = None
        self._config_error: Optional[str] = None
        self._logged: set[str] = set()
        for spec in VARIABLES[self.MODEL]:
            self._register(spec)

    # -- registration ------------------------------------------------------------------------
    def _register(self, spec: Var) -> None:
        kind = _SCALAR_TYPES[spec.type]
        settable = spec.causality in (PARAMETER, INPUT)
        var = kind(spec.name, causality=_CAUSALITY[spec.causality], description=spec.description,
                   variability=_VARIABILITY[spec.variability], initial=_INITIAL[spec.initial],
                   getter=self._getter(spec.name),
                   setter=self._setter(spec.name) if settable else None)
        self.register_variable(var, nested=False)

    def _getter(self, name: str) -> Callable[[], Any]:
        return lambda: self._read(name)

    def _setter(self, name: str) -> Callable[[Any], None]:
        return lambda value: self._write(name, value)

    # -- logging -----------------------------------------------------------------------------
    def _error(self, message: str, once: bool = False) -> None:
        """Log ``message`` with status Error (``once``: not again until something changes)."""
        if once and message in self._logged:
            return
        self._logged.add(message)
        # The FMI logger takes a printf format string: a literal '%' must be doubled.
        self.log(message.replace("%", "%%"), Fmi2Status.error)

    def _guard(self, where: str, action: Callable[[], Any], fallback: Any = None) -> Any:
        """Run ``action``; on any exception log it with status Error and return ``fallback``."""
        try:
            return action()
        except Exception as exc:  # noqa: BLE001 - an exception must never reach pythonfmu's C layer
            self._error(f"{where}: {type(exc).__name__}: {exc}")
            return fallback

    # -- values ------------------------------------------------------------------------------
    def _read(self, name: str) -> Any:
        spec = self._specs[name]
        if spec.causality in (PARAMETER, INPUT):
            return self._parameter_value(name)
        try:
            return self._compute(name)
        except TMPJumpError as exc:
            self._error(f"{name} cannot be computed: {exc}", once=True)
            return NAN

    def _parameter_value(self, name: str) -> Any:
        return self._values[name]

    def _write(self, name: str, value: Any) -> None:
        spec = self._specs[name]
        if spec.causality == PARAMETER:
            if self._initialized:
                self._error(f"parameter {name} is fixed after initialization: the value {value!r} "
                            f"is ignored (it stays {self._values[name]!r}); reset the FMU to change it")
                return
            self._values[name] = value
            self._logged.clear()
            return
        self._values[name] = value
        self._logged.clear()
        problem = self._input_problem(name, value)
        if problem:
            self._error(problem)

    def _checked_config(self) -> Any:
        """The model built from the current parameters (cached), or raise TMPJumpError."""
        key = tuple(self._values[v.name] for v in self._specs.values() if v.causality == PARAMETER)
        if key != self._config_key:
            self._config_key, self._config, self._config_error = key, None, None
            try:
                self._config = self._configure({n: self._parameter_value(n) for n in self._values})
            except TMPJumpError as exc:
                self._config_error = str(exc)
        if self._config_error is not None:
            raise TMPJumpError(self._config_error)
        return self._config

    # -- typed accessors of pythonfmu, made safe ----------------------------------------------
    def _set_typed(self, kind: type, vrs: list[int], values: list[Any]) -> None:
        for vr, value in zip(vrs, values):
            var = self.vars.get(vr)
            if var is None:
                self._error(f"set: no variable has value reference {vr}")
            elif not isinstance(var, kind):
                self._error(f"set: variable {var.name} (vr {vr}) is not of type {kind.__name__}")
            elif var.setter is None:
                self._error(f"set: variable {var.name} is a {self._specs[var.name].causality} "
                            "and cannot be set")
            else:
                self._guard(f"set {var.name}", lambda: var.setter(value))

    def _get_typed(self, kind: type, cast: Callable[[Any], Any], fallback: Any, vrs: list[int]) -> list[Any]:
        out = []
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None or not isinstance(var, kind):
                self._error(f"get: value reference {vr} is not a variable of type {kind.__name__}")
                out.append(fallback)
            else:
                out.append(self._guard(f"get {var.name}", lambda: cast(var.getter()), fallback))
        return out

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._guard("fmi2SetReal", lambda: self._set_typed(Real, vrs, values))

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._guard("fmi2SetInteger", lambda: self._set_typed(Integer, vrs, values))

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._guard("fmi2SetBoolean", lambda: self._set_typed(Boolean, vrs, values))

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        for vr in vrs:
            self._error(f"set: value reference {vr} is not a String variable (this FMU has none)")

    def get_real(self, vrs: list[int]) -> list[float]:
        return self._guard("fmi2GetReal", lambda: self._get_typed(Real, float, NAN, vrs), [NAN] * len(vrs))

    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._guard("fmi2GetInteger", lambda: self._get_typed(Integer, int, 0, vrs), [0] * len(vrs))

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._guard("fmi2GetBoolean", lambda: self._get_typed(Boolean, bool, False, vrs),
                           [False] * len(vrs))

    def get_string(self, vrs: list[int]) -> list[str]:
        for vr in vrs:
            self._error(f"get: value reference {vr} is not a String variable (this FMU has none)")
        return [""] * len(vrs)

    # -- life cycle ----------------------------------------------------------------------------
    def setup_experiment(self, start_time: float = 0.0, stop_time: Optional[float] = None,
                         tolerance: Optional[float] = None) -> None:
        pass  # the integrator's tolerances are fixed (those of the reference solver)

    def enter_initialization_mode(self) -> None:
        pass

    def exit_initialization_mode(self) -> None:
        def finish() -> Optional[str]:
            self._initialized = True
            try:
                self._checked_config()
                self._on_initialized()
            except TMPJumpError as exc:
                self._error(f"invalid parameters: {exc}", once=True)
                return str(exc)
            return None
        refused = self._guard("fmi2ExitInitializationMode", finish)
        if refused is not None:
            if sys.platform == "win32":  # pythonfmu's own DLL: see the module docstring
                _REFUSED.append((self, type(self), self.log_queue))
            raise ParametersRefused("invalid parameters (the error logged before this one says which)")

    def _on_initialized(self) -> None:
        """Hook: set up the dynamic state once the parameters are fixed."""

    def terminate(self) -> None:
        pass

    def do_step(self, current_time: float, step_size: float) -> bool:
        return bool(self._guard(f"fmi2DoStep(t = {current_time!r} s, h = {step_size!r} s)",
                                lambda: self._checked_step(current_time, step_size), False))

    def _checked_step(self, t: float, h: float) -> bool:
        if not self._initialized:
            return self._discard(t, h, "doStep called before exitInitializationMode")
        if not (math.isfinite(t) and math.isfinite(h) and h > 0.0):
            return self._discard(t, h, f"the communication step must be finite and > 0 s, got {h!r} s")
        try:
            config = self._checked_config()
        except TMPJumpError as exc:
            return self._discard(t, h, f"invalid parameters: {exc}")
        for spec in self._specs.values():
            if spec.causality == INPUT:
                problem = self._input_problem(spec.name, self._values[spec.name])
                if problem:
                    return self._discard(t, h, problem)
        try:
            self._step(config, t, h)
        except TMPJumpError as exc:
            return self._discard(t, h, str(exc))
        return True

    def _discard(self, t: float, h: float, reason: str) -> bool:
        self._error(f"doStep from t = {t!r} s over h = {h!r} s not completed (Discard): {reason}")
        return False

    # -- FMU state (fmi2GetFMUstate / fmi2SetFMUstate / serialization) -------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        # A snapshot of plain Python values: it must not share mutable objects with the instance.
        return self._guard("fmi2GetFMUstate", lambda: {
            "format": STATE_FORMAT,
            "model": self.MODEL,
            "values": dict(self._values),
            "initialized": self._initialized,
            "dynamic": self._dynamic_state(),
        }, {"format": None, "error": "the state could not be captured (see the previous message)"})

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        def restore() -> None:
            if not isinstance(state, dict) or state.get("format") != STATE_FORMAT \
                    or state.get("model") != self.MODEL:
                reason = state.get("error") if isinstance(state, dict) else None
                self._error(f"fmi2SetFMUstate: not a {self.MODEL} state of format {STATE_FORMAT}"
                            + (f" ({reason})" if reason else "") + "; the state is unchanged")
                return
            values = state["values"]
            if set(values) != set(self._values):
                self._error("fmi2SetFMUstate: the state's variables do not match this FMU; unchanged")
                return
            self._values = dict(values)
            self._initialized = bool(state["initialized"])
            self._logged.clear()
            self._restore_dynamic_state(state["dynamic"])
        self._guard("fmi2SetFMUstate", restore)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        # json writes floats with repr(), which reads back to the same double: bit-identical replay.
        try:
            return json.dumps(state, allow_nan=True, sort_keys=True).encode("utf-8")
        except Exception as exc:  # noqa: BLE001 - see the module docstring
            return json.dumps({"format": None, "error": f"state not serializable: {exc}"}).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict[str, Any]:
        try:
            state = json.loads(bytes(data).decode("utf-8"))
            return state if isinstance(state, dict) else {"format": None, "error": "not a JSON object"}
        except Exception as exc:  # noqa: BLE001 - see the module docstring
            return {"format": None, "error": f"corrupt serialized state: {type(exc).__name__}: {exc}"}

    # -- hooks of the models -----------------------------------------------------------------
    def _configure(self, values: dict[str, Any]) -> Any:
        """Build the model from validated parameters; raise TMPJumpError naming a bad one."""
        raise NotImplementedError

    def _compute(self, name: str) -> Any:
        """Value of an output or calculated parameter; raise TMPJumpError if it cannot be computed."""
        raise NotImplementedError

    def _input_problem(self, name: str, value: Any) -> Optional[str]:
        """A message if the input value is unusable, else None."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"input {name} = {value!r} is not a finite number"
        return None

    def _step(self, config: Any, t: float, h: float) -> None:
        """Advance from t to t + h; raise TMPJumpError if the step cannot be completed."""
        raise NotImplementedError

    def _dynamic_state(self) -> dict[str, Any]:
        """The evolving state as JSON-friendly plain values."""
        return {}

    def _restore_dynamic_state(self, dynamic: dict[str, Any]) -> None:
        """Inverse of :meth:`_dynamic_state`."""
