"""Numerics on the model: the reference solver (solve_ivp with events), force histories, linearisation,
and the batch engines that integrate many designs at once (NumPy and the native C library)."""
