"""The validation harness of the tmpjump FMUs.

It runs the FMUs through fmpy (and libcosimpy), never through tmpjump's own Python classes, and
compares them with the reference solver (:mod:`tmpjump.simulation.solver`) and with linearised transfer
functions (:mod:`tmpjump.simulation.linearize`, python-control). One module per job:

* :mod:`tmpjump.harness.checks`: the check rows (name, measured, threshold, pass);
* :mod:`tmpjump.harness.fmus`: what an FMU is (model, FMI version, interfaces) and its start values;
* :mod:`tmpjump.harness.instance`: one FMU instance through fmpy, FMI 2 or 3, ME or CS;
* :mod:`tmpjump.harness.static`: fmpy's validator, ``fmutool -check``, the interface of docs/ARCHITECTURE.md;
* :mod:`tmpjump.harness.reference`: release jumps and the force grid against the reference solver;
* :mod:`tmpjump.harness.linear`: state-space models three ways, small-signal step and sine responses;
* :mod:`tmpjump.harness.massfmu`, :mod:`tmpjump.harness.cosim`: the system-level co-simulation (libcosimpy, fmpy);
* :mod:`tmpjump.harness.report`: the whole run, the Markdown report and the JSON summary.
"""
