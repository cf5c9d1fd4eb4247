"""Simulation-based controller tuning (thesis chapter 4): conjugate gradient with a parallel
finite-difference or adjoint gradient, scipy quasi-Newton for comparison."""
