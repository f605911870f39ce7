"""Design studies on the batch engines: sweeps, optimisation, calibration, their dask distribution,
and the study files and figures they write."""
