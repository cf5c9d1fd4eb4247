"""Control on the GCS, in one place: the vision-rate outer-loop step and its record
(:mod:`gcs.control.outer_loop`), the x-y / yaw hold (:mod:`gcs.control.planar_hold`), the safety
guard no controller plugin can bypass (:mod:`gcs.control.safety`) and the table-pass laws with
their vision gates (:mod:`gcs.control.table_pass_laws`). The altitude laws themselves are
controller plugins (``plugins/controllers``)."""
