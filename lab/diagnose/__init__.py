"""Diagnoser benchmarks on simulated flights: pseudo-real logs with hidden effects flown by the
6-DOF SITL vehicle, the blind gap-bench and the thesis example."""
