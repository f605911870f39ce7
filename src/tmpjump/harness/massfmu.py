"""TMPMass: the harness's point-mass FMU (FMI 2 CS, also ME with states y, v; C), built on demand with gcc.

Two of them with a TMPSpringDamper between them make the jumper as a co-simulated system
(:mod:`tmpjump.harness.cosim`). The C source is ``harness/mass_fmu/TMPMass.c``; this module writes its
modelDescription.xml from one table and compiles the binary with the native FMU builder's
compiler and flags (:func:`tmpjump.native.compile.compile_shared`).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from tmpjump.errors import TMPJumpError
from tmpjump.fmi.fmu_archive import write_fmu_archive
from tmpjump.fmi.native_fmus import fmi_header_dir
from tmpjump.native.compile import compile_shared
from tmpjump.harness.fmus import HarnessError

SOURCE = Path(__file__).resolve().parent / "mass_fmu" / "TMPMass.c"
GUID = "{3f1d0a52-6a3e-4bb8-9c55-7a5c3d2e9b11}"  # compiled into TMPMass.c as TMPMASS_GUID

# name, valueReference, type, causality, variability, initial, start, unit, description
VARIABLES: tuple[tuple, ...] = (
    ("m", 0, "Real", "parameter", "fixed", "exact", 0.0177, "kg", "Mass, > 0"),
    ("g", 1, "Real", "parameter", "fixed", "exact", 9.81, "m/s2", "Gravitational acceleration, >= 0"),
    ("y0", 2, "Real", "parameter", "fixed", "exact", 0.0, "m", "Initial height"),
    ("v0", 3, "Real", "parameter", "fixed", "exact", 0.0, "m/s", "Initial velocity, upward"),
    ("offset", 4, "Real", "parameter", "fixed", "exact", 0.0, "m",
     "Rest length of a link from the reference body to this mass (for u)"),
    ("ground", 0, "Boolean", "parameter", "fixed", "exact", True, None,
     "A ground contact at y = 0 (rest, lift-off, inelastic landing)"),
    ("F_up", 5, "Real", "input", "continuous", None, 0.0, "N", "Upward force on the mass (held over a step)"),
    ("F_down", 6, "Real", "input", "continuous", None, 0.0, "N", "Downward force on the mass (held over a step)"),
    ("y_ref", 7, "Real", "input", "continuous", None, 0.0, "m", "Height of the reference body"),
    ("v_ref", 8, "Real", "input", "continuous", None, 0.0, "m/s", "Velocity of the reference body"),
    ("y", 9, "Real", "output", "continuous", "calculated", None, "m", "Height"),
    ("v", 10, "Real", "output", "continuous", "calculated", None, "m/s", "Velocity, upward"),
    ("R", 11, "Real", "output", "continuous", "calculated", None, "N",
     "Ground reaction m g - (F_up - F_down) at rest, 0 in flight"),
    ("u", 12, "Real", "output", "continuous", "calculated", None, "m",
     "Compression of the link, offset - (y - y_ref)"),
    ("u_dot", 13, "Real", "output", "continuous", "calculated", None, "m/s", "Compression rate v_ref - v"),
    ("t_liftoff", 14, "Real", "output", "discrete", "calculated", None, "s", "Time of the latest lift-off"),
    ("t_landing", 15, "Real", "output", "discrete", "calculated", None, "s",
     "Time of the latest landing (exact inside the step)"),
    ("y_max", 16, "Real", "output", "continuous", "calculated", None, "m",
     "Highest y since the latest lift-off (exact inside the steps)"),
    ("liftoffs", 17, "Real", "output", "discrete", "calculated", None, None, "Number of lift-offs so far"),
    ("airtime", 18, "Real", "output", "discrete", "calculated", None, "s",
     "Duration of the last completed flight (set at its landing)"),
    ("clearance", 19, "Real", "output", "discrete", "calculated", None, "m",
     "Highest y of the last completed flight (set at its landing)"),
    ("contact", 1, "Boolean", "output", "discrete", "calculated", None, None, "True while resting on the ground"),
    ("der(y)", 20, "Real", "local", "continuous", "calculated", None, "m/s", "Model Exchange: dy/dt"),
    ("der(v)", 21, "Real", "local", "continuous", "calculated", None, "m/s2", "Model Exchange: dv/dt"),
)
DERIVATIVE_OF = {"der(y)": "y", "der(v)": "v"}
"""Model Exchange: the state of each derivative (the states y, v are also outputs)."""
DEPENDENCIES = {"y": ("y",), "v": ("v",), "R": ("F_up", "F_down"), "u": ("y", "y_ref"), "u_dot": ("v", "v_ref"),
                "y_max": ("y",), "der(y)": ("v",), "der(v)": ("F_up", "F_down")}
"""What the outputs and derivatives depend on (ModelStructure: states and inputs); the flight records
and the contact flag change only at events."""
UNITS = {"s": 's="1"', "kg": 'kg="1"', "m": 'm="1"', "m/s": 'm="1" s="-1"', "m/s2": 'm="1" s="-2"',
         "N": 'kg="1" m="1" s="-2"'}


def model_description() -> str:
    """modelDescription.xml of TMPMass."""
    units = "\n".join(f'    <Unit name="{u}"><BaseUnit {b}/></Unit>' for u, b in UNITS.items())
    rows, outputs, derivatives, initial = [], [], [], []
    index = {v[0]: k for k, v in enumerate(VARIABLES, start=1)}
    for k, (name, vr, typ, caus, var, init, start, unit, desc) in enumerate(VARIABLES, start=1):
        attrs = [f"name={quoteattr(name)}", f'valueReference="{vr}"', f"description={quoteattr(desc)}",
                 f'causality="{caus}"', f'variability="{var}"'] + ([f'initial="{init}"'] if init else [])
        inner = []
        if unit:
            inner.append(f'unit="{unit}"')
        if start is not None:
            inner.append(f'start="{str(start).lower() if isinstance(start, bool) else repr(start)}"')
        if name in DERIVATIVE_OF:
            inner.append(f'derivative="{index[DERIVATIVE_OF[name]]}"')
        rows.append(f'    <ScalarVariable {" ".join(attrs)}>\n      <{typ} {" ".join(inner)}/>\n    </ScalarVariable>')
        deps = " ".join(str(index[d]) for d in DEPENDENCIES.get(name, ()))
        if caus == "output":
            outputs.append(f'      <Unknown index="{k}" dependencies="{deps}"/>')
        if name in DERIVATIVE_OF:
            derivatives.append(f'      <Unknown index="{k}" dependencies="{deps}"/>')
        if caus == "output" or name in DERIVATIVE_OF:
            initial.append(f'      <Unknown index="{k}"/>')
    out_xml, der_xml, init_xml = "\n".join(outputs), "\n".join(derivatives), "\n".join(initial)
    return f'''<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TMPMass" guid="{GUID}" generationTool="tmpjump harness"
  description="Point mass under gravity with an optional ground contact (exact for a held input)"
  variableNamingConvention="flat" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="TMPMass" canNotUseMemoryManagementFunctions="true"/>
  <CoSimulation modelIdentifier="TMPMass" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
{units}
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError"/>
    <Category name="logAll"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{out_xml}
    </Outputs>
    <Derivatives>
{der_xml}
    </Derivatives>
    <InitialUnknowns>
{init_xml}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
'''


def build_mass_fmu(out_dir: Path) -> Path:
    """Compile TMPMass.c with the FMU builder's compiler and flags and write ``out_dir/TMPMass.fmu``.

    The GUID is defined here only and handed to the C source as a macro.

    Raises
    ------
    HarnessError
        If no C compiler is found or the compilation fails.
    """
    fmu = out_dir / "TMPMass.fmu"
    with tempfile.TemporaryDirectory(prefix="tmpmass_") as tmp:
        lib = Path(tmp) / "TMPMass.so"
        try:
            compile_shared([SOURCE], lib, [fmi_header_dir()], "TMPMass.c", defines=(f'TMPMASS_GUID="{GUID}"',))
        except TMPJumpError as exc:
            raise HarnessError(f"the co-simulation's mass FMU: {exc}") from exc
        entries = {"modelDescription.xml": model_description().encode(),
                   "binaries/linux64/TMPMass.so": lib.read_bytes(), "sources/TMPMass.c": SOURCE.read_bytes()}
        return write_fmu_archive(fmu, entries)
