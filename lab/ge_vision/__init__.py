"""GE from optical flow on simulated flights (thesis 5.3, 6.3): the data set generated in the
SITL, training, evaluation and the in-process table pass; the detector itself is
:mod:`gcs.ge_vision`."""
