"""Error messages of a pythonfmu 0.7.0 slave delivered to the importer whatever ``loggingOn`` says.

The FMI standard filters *debug* logging with ``loggingOn`` / ``fmi2SetDebugLogging``; errors and
warnings are meant to reach the importer's logger in any case (a native FMU of ours always logs
them). pythonfmu 0.7.0 instead drops every message of the slave's log queue unless the importer
instantiated with ``loggingOn=True`` (its ``PyLogger::log`` tests ``debugLogging_`` first), so a
default ``fmpy.simulate_fmu`` call (``debug_logging=False``) never sees why a parameter was
refused.

pythonfmu hands the slave the address of its logger object (the ``logger`` keyword of
``Fmi2Slave.__init__``), whose last field is the importer's ``fmi2CallbackFunctions``. On the one
platform whose object layout we know (pythonfmu 0.7.0's Linux x86-64 library, built with
libstdc++: vtable, ``bool debugLogging_``, ``std::string instanceName_`` at byte 16,
``std::vector categories_`` at 48, ``const fmi2CallbackFunctions* f_`` at 72, as its
``Fmi2Logger::debugLog`` reads them), :class:`ImporterLogger` calls the importer's
``fmi2CallbackLogger`` directly. It first checks the layout: the instance name stored in the
object must read back as the name the slave was given, and the callback pointers must be set.
Anywhere else (another pythonfmu version, another platform, a layout that does not check out)
:meth:`ImporterLogger.available` is False and the slave falls back to pythonfmu's log queue,
which reaches the importer only with ``loggingOn=True``.
"""

from __future__ import annotations

import ctypes
import platform
import sys
from typing import Optional

KNOWN_PYTHONFMU = "0.7.0"
"""The pythonfmu version whose logger layout :class:`ImporterLogger` knows."""

_NAME_OFFSET = 16        # std::string instanceName_: {char *data; size_t size; char local[16]}
_CALLBACKS_OFFSET = 72   # const fmi2CallbackFunctions *f_
_SSO_CAPACITY = 15       # libstdc++ keeps strings of up to 15 chars inside the object

# fmi2CallbackFunctions: logger, allocateMemory, freeMemory, stepFinished, componentEnvironment
_LOGGER_FIELD = 0
_ENVIRONMENT_FIELD = 4 * ctypes.sizeof(ctypes.c_void_p)

# void logger(fmi2ComponentEnvironment, fmi2String instanceName, fmi2Status, fmi2String category,
#             fmi2String message, ...): called with no variadic arguments (the message has '%'
#             doubled), so the fixed-argument prototype is a valid call.
_LOGGER_TYPE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                ctypes.c_char_p)


def _pointer_at(address: int) -> int:
    return ctypes.c_void_p.from_address(address).value or 0


def _known_platform(pythonfmu_version: str) -> bool:
    return (pythonfmu_version == KNOWN_PYTHONFMU and sys.platform.startswith("linux")
            and platform.machine() in ("x86_64", "AMD64"))


class ImporterLogger:
    """The importer's FMI logger, reached around pythonfmu's ``loggingOn`` filter where possible.

    Parameters
    ----------
    logger_address : int or None
        The ``logger`` keyword pythonfmu passes to the slave (the address of its logger object).
    instance_name : str
        The instance name the slave was given (checked against the object).
    pythonfmu_version : str
        The version of the running pythonfmu.
    """

    def __init__(self, logger_address: Optional[int], instance_name: str, pythonfmu_version: str) -> None:
        self._instance = instance_name.encode("utf-8", "replace")
        self._call: Optional[ctypes._CFuncPtr] = None
        self._environment = 0
        if not logger_address or not _known_platform(pythonfmu_version):
            return
        try:
            self._attach(int(logger_address))
        except (ValueError, OSError, OverflowError):  # an unreadable address: no direct path
            self._call = None

    def _attach(self, address: int) -> None:
        data = _pointer_at(address + _NAME_OFFSET)
        size = ctypes.c_size_t.from_address(address + _NAME_OFFSET + ctypes.sizeof(ctypes.c_void_p)).value
        if size != len(self._instance) or not data:
            return
        if size <= _SSO_CAPACITY and data != address + _NAME_OFFSET + 2 * ctypes.sizeof(ctypes.c_void_p):
            return  # a short name lives inside the object: anything else is another layout
        if ctypes.string_at(data, size) != self._instance:
            return
        callbacks = _pointer_at(address + _CALLBACKS_OFFSET)
        if not callbacks:
            return
        function = _pointer_at(callbacks + _LOGGER_FIELD)
        if not function:
            return
        self._environment = _pointer_at(callbacks + _ENVIRONMENT_FIELD)
        self._call = _LOGGER_TYPE(function)

    @property
    def available(self) -> bool:
        """True if messages can be delivered directly (the layout checked out)."""
        return self._call is not None

    def log(self, status: int, category: str, message: str) -> bool:
        """Deliver one message (``message`` already has every '%' doubled); False if not available."""
        if self._call is None:
            return False
        self._call(self._environment or None, self._instance, int(status), category.encode("utf-8", "replace"),
                   message.encode("utf-8", "replace"))
        return True
