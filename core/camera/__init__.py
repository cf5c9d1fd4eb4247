"""The camera as both ends see it: the pinhole model on a pitched mount (:mod:`core.camera.model`)
and the image stream's erasure code (:mod:`core.camera.fec`)."""
