"""The validation harness of the tmpjump FMUs.

It runs the FMUs through fmpy (and libcosimpy), never through tmpjump's own Python classes, and
compares them with the reference solver (:mod:`tmpjump.solver`) and with linearised transfer
functions (:mod:`tmpjump.linearize`, python-control). One module per job:

* :mod:`harness.checks`: the check rows (name, measured, threshold, pass);
* :mod:`harness.fmus`: what an FMU is (model, FMI version, interfaces) and its start values;
* :mod:`harness.instance`: one FMU instance through fmpy, FMI 2 or 3, ME or CS;
* :mod:`harness.static`: fmpy's validator, ``fmutool -check``, the interface of ARCHITECTURE.md;
* :mod:`harness.reference`: release jumps and the force grid against the reference solver;
* :mod:`harness.linear`: state-space models three ways, small-signal step and sine responses;
* :mod:`harness.massfmu`, :mod:`harness.cosim`: the system-level co-simulation (libcosimpy, fmpy);
* :mod:`harness.report`: the whole run, the Markdown report and the JSON summary.
"""
