"""Package data of gcs.ge_vision: the shipped trained network (a package so that the wheel
includes its *.npz through the package-data globs)."""
