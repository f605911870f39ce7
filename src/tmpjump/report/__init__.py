"""The paper-reproduction report (every number of the paper the model can compute, side by side) and
its figures."""
