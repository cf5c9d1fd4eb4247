"""The one place a vision step's record goes: the flight-log CSV, the report's rows, and in a
live flight the .tlog notes and rerun (``gcs fly`` and ``gcs replay`` both record with it)."""

from __future__ import annotations

import numpy as np

from gcs.app.flight_data import FlightLog
from gcs.control.outer_loop import VisionStepRecord
from gcs.record.flight_log import FlightLogWriter
from gcs.record.tlog_notes import TlogNotes
from gcs.slam.slam import MetricMonoSlam
from gcs.viz.rerun_view import FlightView


class StepRecorder:
    """Writes each :class:`VisionStepRecord` to ``csv`` and ``log.rows``, and to ``notes``
    (the .tlog) and ``view`` (rerun, with ``slam``'s map) when given."""

    def __init__(
        self,
        csv: FlightLogWriter,
        log: FlightLog,
        notes: TlogNotes | None = None,
        view: FlightView | None = None,
        slam: MetricMonoSlam | None = None,
    ) -> None:
        self.csv = csv
        self.log = log
        self.notes = notes
        self.view = view
        self.slam = slam

    def record(self, rec: VisionStepRecord) -> None:
        row = rec.flight_log_row()
        self.csv.write(row)
        if self.notes is not None:
            self.notes.write(rec.t_s, row)
        self.log.rows.append(rec.report_row())
        if self.view is None:
            return
        truth = None if rec.truth_pos_m is None else np.array(rec.truth_pos_m)
        self.view.poses(rec.t_s, np.array(rec.slam_pos_m), np.array(rec.slam_q_wxyz), truth)
        if self.slam is not None:
            self.view.slam_map(rec.t_s, self.slam.map)
        self.view.signals(rec.t_s, rec.signals())
