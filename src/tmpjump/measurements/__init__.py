"""Laboratory measurements in, model inputs out: universal-tester load-unload cycles (eta, R_n,
the averaged curves) and the appendix's crease-stiffness test."""
