"""Calibration targets and finding them in an image (OpenCV): a chessboard (inner corners) or
a ChArUco board (cv2.aruco.CharucoDetector, OpenCV >= 4.7 API)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from plugins.base import FloatArray


class BoardSpecError(ValueError):
    """A board spec that cannot be used (the message shows the accepted forms)."""


FORMS = "chessboard:COLSxROWS:SQUARE_M or charuco:SQUARESXxSQUARESY:SQUARE_M:MARKER_M[:DICT]"


@dataclass(frozen=True, slots=True)
class View:
    """One image's detected target: object points (N, 3) [m, board frame] and their pixels."""

    object_m: np.ndarray
    image_px: np.ndarray


@dataclass(frozen=True, slots=True)
class Chessboard:
    """cols x rows inner corners, square side square_m."""

    cols: int
    rows: int
    square_m: float

    def object_points(self) -> FloatArray:
        grid = np.mgrid[0 : self.cols, 0 : self.rows].T.reshape(-1, 2) * self.square_m
        return np.column_stack([grid, np.zeros(len(grid))]).astype(np.float32)

    def detect(self, gray: np.ndarray) -> View | None:
        found, corners = cv2.findChessboardCorners(
            gray,
            (self.cols, self.rows),
            cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE,
        )
        if not found:
            return None
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
        corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria)
        return View(self.object_points(), corners.reshape(-1, 2).astype(np.float32))

    def image(self, square_px: int, margin_px: int) -> np.ndarray:
        """A printable (or renderable) picture of the board with a white margin."""
        sq = np.indices((self.rows + 1, self.cols + 1)).sum(axis=0) % 2
        board = np.kron(1 - sq, np.ones((square_px, square_px))) * 255
        return cv2.copyMakeBorder(
            board.astype(np.uint8), *[margin_px] * 4, cv2.BORDER_CONSTANT, value=255
        )


@dataclass(frozen=True, slots=True)
class Charuco:
    """squares_x x squares_y squares of square_m with markers of marker_m from ``dictionary``."""

    squares_x: int
    squares_y: int
    square_m: float
    marker_m: float
    dictionary: str = "DICT_4X4_50"

    def board(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary
        )

    def detect(self, gray: np.ndarray) -> View | None:
        board = self.board()
        corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(gray)
        if ids is None or len(ids) < 6:
            return None
        obj, img = board.matchImagePoints(corners, ids)
        return View(obj.reshape(-1, 3).astype(np.float32), img.reshape(-1, 2).astype(np.float32))

    def image(self, square_px: int, margin_px: int) -> np.ndarray:
        size = (
            self.squares_x * square_px + 2 * margin_px,
            self.squares_y * square_px + 2 * margin_px,
        )
        return self.board().generateImage(size, marginSize=margin_px)


Board = Chessboard | Charuco


def parse_board(spec: str) -> Board:
    """A board from ``chessboard:9x6:0.025`` or ``charuco:7x5:0.04:0.03[:DICT_4X4_50]``."""
    parts = spec.strip().split(":")
    try:
        kind, dims = parts[0].lower(), parts[1].lower().split("x")
        a, b = int(dims[0]), int(dims[1])
        if kind == "chessboard" and len(parts) == 3:
            board: Board = Chessboard(a, b, float(parts[2]))
        elif kind == "charuco" and len(parts) in (4, 5):
            board = Charuco(a, b, float(parts[2]), float(parts[3]), *parts[4:5])
            if not hasattr(cv2.aruco, board.dictionary):
                raise BoardSpecError(f"unknown ArUco dictionary {board.dictionary!r}")
        else:
            raise BoardSpecError(f"bad board spec {spec!r}; use {FORMS}")
    except (IndexError, ValueError) as err:
        if isinstance(err, BoardSpecError):
            raise
        raise BoardSpecError(f"bad board spec {spec!r}; use {FORMS}") from None
    if min(a, b) < 2 or board.square_m <= 0:
        raise BoardSpecError(f"bad board spec {spec!r}: at least 2x2 and a positive square")
    return board
