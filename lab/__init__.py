"""Tools that put the ground station (``gcs``) and the simulator (``sitl``) together on purpose:
the in-process twin (:mod:`lab.sim`), data-set generation and the in-process table pass
(:mod:`lab.ge_vision`), offline SLAM evaluation on rendered flights (:mod:`lab.slam`), the
diagnoser's simulated benchmarks (:mod:`lab.diagnose`), campaigns and tuning
(:mod:`lab.campaign`, :mod:`lab.tune`), chaos and reliability flights against the SITL
(:mod:`lab.reliability`), and the ``gcs`` command line that assembles every sub-command
(:mod:`lab.cli`). Nothing below imports ``lab``."""
