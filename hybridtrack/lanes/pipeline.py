"""Fast optimal lane processing (paper Algorithm 1, SPEC section 5).

    label image (CULane: 0 background, 1..4 = left-left, left, right, right-right line)
      -> IPM to the 300 x 300 top view (homography from the camera model, nearest neighbour,
         applied through a precomputed pixel map)
      -> erosion (3 x 3, 1 pass by default)
      -> per-lane pixel coordinates (``cv2.findNonZero``, no Python loop over pixels)
      -> linear, quadratic and cubic least squares for all four lanes in one vectorised step
         (normal equations from ``np.bincount`` power sums, one batched solve per degree)
      -> per lane the degree with the smallest residual variance on held-out pixels
         (every ``holdout``-th row is left out of the fit; training residuals always favour cubic);
         the simpler fit wins ties (within 2 %), and a degree needs enough visible length
      -> 31 points per lane over its visible range; the vision path = midpoint of the left and
         right lane functions, or one of them offset by half a lane width, or none
      -> lane reliability = a path exists and |its lateral offset at the vehicle| < lane width / 5

Lanes are fitted as lateral position y as a function of longitudinal position x, in metres of
the vehicle frame (x forward from the rear axle, y left). The fit works on the normalised
t = (x - x_mid) / x_half in [-1, 1] so the normal equations stay well conditioned.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from hybridtrack.errors import HybridtrackError
from hybridtrack.jit import jit
from hybridtrack.lanes.topview import TopView
from hybridtrack.sensors.camera import IMAGE_HEIGHT, IMAGE_WIDTH, CameraModel

LANE_LABELS = (1, 2, 3, 4)  # left-left, left, right, right-right
LANE_NAMES = {1: "left-left", 2: "left", 3: "right", 4: "right-right"}
DEGREES = (1, 2, 3)
N_POINTS = 31


class LaneImageError(HybridtrackError):
    """A label image the pipeline cannot read: wrong shape, dtype, labels or values."""


@dataclass(frozen=True)
class LaneProcessorConfig:
    erosion_kernel: int = 3  # [px] square kernel
    erosion_passes: int = 1
    holdout: int = 4  # every 4th top-view row is held out for the degree choice
    min_pixels: int = 40  # fewer lane pixels in the top view: lane absent
    min_span: float = 4.0  # [m] shorter longitudinal extent: lane absent
    degree_spans: tuple[float, float, float] = (4.0, 8.0, 12.0)  # [m] visible extent a degree 1/2/3 fit needs
    simpler_margin: float = 0.02  # a higher degree must lower the held-out variance by 2 % (and by more
    # than 5 % of the pixel quantisation variance) to be chosen
    lane_width: float = 3.5  # [m] for the one-lane offset until both lanes measure it
    width_smoothing: float = 0.2  # weight of a new two-lane width measurement
    reliability_fraction: float = 0.2  # |offset at the vehicle| < fraction * lane width (paper eq. 7: W_r / 5)


@dataclass(slots=True)
class LaneFit:
    """Diagnostics of one lane (SPEC section 5)."""

    label: int
    present: bool
    degree: int | None = None
    coefficients: tuple[float, ...] = ()  # y = c0 + c1 x + c2 x^2 + c3 x^3 [m], vehicle frame
    variance: float | None = None  # [m^2] held-out residual variance of the chosen degree
    variances: tuple[float, ...] = ()  # [m^2] for degrees 1, 2, 3
    pixels: int = 0
    span: tuple[float, float] | None = None  # [m] visible x range
    reason: str = ""  # why the lane is absent

    def y_at(self, x):
        c = self.coefficients
        return ((c[3] * x + c[2]) * x + c[1]) * x + c[0]

    @property
    def points(self) -> np.ndarray | None:
        """(31, 2) [m] samples of the fit over the visible range."""
        if not self.present:
            return None
        xs = np.linspace(self.span[0], self.span[1], N_POINTS)
        return np.column_stack([xs, self.y_at(xs)])

    def as_dict(self) -> dict:
        return {"label": self.label, "name": LANE_NAMES[self.label], "present": self.present,
                "degree": self.degree, "coefficients": list(self.coefficients), "variance": self.variance,
                "pixels": self.pixels, "span_m": list(self.span) if self.span else None, "reason": self.reason}


@dataclass(frozen=True)
class LaneResult:
    path: np.ndarray | None  # (31, 2) [m] vision path in the vehicle frame, None without one
    lane_reliability: int  # 0 or 1 (SPEC section 7)
    offset_at_vehicle: float | None  # [m] lateral offset of the path at x = 0
    lanes: tuple[LaneFit, ...]
    lane_width: float  # [m] used for the one-lane offset
    source: str  # "both", "left", "right" or "none"
    stamp: float | None = None  # [s] the camera frame's exposure time
    timings: dict = field(default_factory=dict)  # [ms] per stage, when asked for

    def as_dict(self) -> dict:
        return {"path": None if self.path is None else self.path.round(4).tolist(),
                "lane_reliability": self.lane_reliability, "offset_at_vehicle_m": self.offset_at_vehicle,
                "path_source": self.source, "lane_width_m": self.lane_width,
                "lanes": [lane.as_dict() for lane in self.lanes]}


def validate_labels(img: np.ndarray, shape: tuple[int, int] | None = (IMAGE_HEIGHT, IMAGE_WIDTH)) -> np.ndarray:
    """A uint8 label image of ``shape`` (H, W: the camera's; CULane's 590 x 1640 by default; None: any)
    with values 0..4, or a LaneImageError."""
    if not isinstance(img, np.ndarray):
        raise LaneImageError(f"label image must be a numpy array, got {type(img).__name__}")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim != 2:
        raise LaneImageError(f"label image must be 2-D (H x W, one channel), got shape {img.shape}")
    if shape is not None and img.shape != tuple(shape):
        raise LaneImageError(f"label image must be {shape[1]} x {shape[0]} (W x H, the camera's), got "
                             f"{img.shape[1]} x {img.shape[0]}")
    if img.dtype.kind == "f":
        if not np.isfinite(img).all():
            raise LaneImageError("label image contains NaN or infinite values")
        if not np.all(img == np.round(img)):
            raise LaneImageError("float label image must hold whole numbers 0..4")
    elif img.dtype.kind not in "ui" and img.dtype != np.bool_:
        raise LaneImageError(f"label image must have an integer dtype, got {img.dtype}")
    lo, hi = img.min(), img.max()
    if lo < 0 or hi > 4:
        raise LaneImageError(f"labels must be 0 (background) to 4 (right-right lane), found {lo}..{hi}")
    return img.astype(np.uint8, copy=False)


class LaneProcessor:
    """The lane pipeline for one camera; ``process`` takes a label image of the camera's size,
    returns a LaneResult. The top view's homography comes from the camera (its intrinsics, mount
    and pitch) unless one is given.

    The only state is the lane-width estimate (``reset`` restores the configured width).

    Examples
    --------
    >>> import numpy as np
    >>> proc = LaneProcessor()
    >>> res = proc.process(np.zeros((590, 1640), dtype=np.uint8), stamp=0.0)  # no lane pixel at all
    >>> res.path is None, res.lane_reliability
    (True, 0)
    >>> proc.process(np.zeros((10, 10), dtype=np.uint8))
    Traceback (most recent call last):
    ...
    hybridtrack.lanes.pipeline.LaneImageError: label image must be 1640 x 590 (W x H, the camera's), got 10 x 10
    """

    def __init__(self, camera: CameraModel | None = None, topview: TopView | None = None,
                 config: LaneProcessorConfig | None = None, homography: np.ndarray | None = None):
        self.camera = camera or CameraModel()
        self.topview = topview or TopView()
        self.config = config or LaneProcessorConfig()
        self.homography = self.topview.from_camera(self.camera) if homography is None else np.asarray(homography)
        k = self.config.erosion_kernel
        self._kernel = np.ones((k, k), np.uint8)
        tv = self.topview
        self._x_mid = tv.x0 + 0.5 * tv.v0 * tv.sx
        self._x_half = 0.5 * tv.v0 * tv.sx
        self._row_x = tv.x0 + (tv.v0 - np.arange(tv.size)) * tv.sx  # [m] x of every top-view row
        self._row_x_list = self._row_x.tolist()
        self._col_y = (tv.u0 - np.arange(tv.size)) * tv.sy  # [m] y of every top-view column
        self._rows = self._visible_rows(homography is None)
        self._map = self._nearest_map()
        self._pad_cache: dict[tuple, tuple] = {}
        self._tie = 1.0 + self.config.simpler_margin
        # differences below 5 % of the pixel quantisation variance (sy^2 / 12) are noise
        self._var_floor = 0.05 * tv.sy**2 / 12.0
        self._buffers = np.zeros((2, tv.size, tv.size), dtype=np.uint8)  # top view, eroded top view
        self._unit = np.linspace(0.0, 1.0, N_POINTS)
        self._hankel4 = np.add.outer(np.arange(4), np.arange(4))
        self._eye4 = np.eye(4)
        t_rows = (self._row_x - self._x_mid) / self._x_half
        self._row_pow = t_rows[:, None] ** np.arange(7)  # (rows, 7): t^0 .. t^6 of every row
        held = (np.arange(tv.size) % self.config.holdout == 0).astype(float)
        self._row_pow_split = np.hstack([self._row_pow * (1.0 - held)[:, None], self._row_pow * held[:, None]])
        self._fit_row = held[: self._rows] == 0.0
        # (3, 1, 4, 4): ones on the (d+1) x (d+1) block of each degree
        self._pad_block = np.array([[np.pad(np.ones((d + 1, d + 1)), (0, 3 - d))] for d in DEGREES])
        # y = sum_j c_j t^j with t = a + b x  ->  y = sum_k (T c)_k x^k, T[k, j] = C(j, k) a^(j-k) b^k
        a, b = -self._x_mid / self._x_half, 1.0 / self._x_half
        self._t_to_x = np.array([[math.comb(j, k) * a ** (j - k) * b**k if j >= k else 0.0 for j in range(4)]
                                 for k in range(4)])
        self.reset()

    def reset(self) -> None:
        self.lane_width = self.config.lane_width

    # --- stages ---
    def _padding(self, valid: tuple[bool, ...]):
        """Masks that pad each degree's system to 4 x 4 (cached per pattern of present lanes)."""
        hit = self._pad_cache.get(valid)
        if hit is None:
            use = self._pad_block * np.array(valid, dtype=float)[None, :, None, None]  # (3, 5, 4, 4)
            hit = (use, (1.0 - use) * self._eye4, use[..., 0])
            self._pad_cache[valid] = hit
        return hit

    @property
    def visible_rows(self) -> int:
        """How many top-view rows, from the far edge, can hold ground the camera sees (the rest,
        nearer than the image's bottom edge, stay empty and are not warped or fitted)."""
        return self._rows

    def _visible_rows(self, from_camera: bool) -> int:
        """Top-view rows that can hold ground the camera sees: the rows nearer than the image's
        bottom edge stay empty, so the warp skips them."""
        n = self.topview.size
        if not from_camera:
            return n
        near = self.camera.image_to_ground(np.array([[0.0, self.camera.height - 1.0],
                                                     [self.camera.width - 1.0, self.camera.height - 1.0]]))
        x_near = float(np.nanmin(near[:, 0])) if np.isfinite(near).all() else self.topview.x0
        v_near = self.topview.v0 - (x_near - self.topview.x0) / self.topview.sx
        return int(min(n, max(1, math.ceil(v_near) + 2)))

    def _nearest_map(self) -> np.ndarray:
        """For every visible top-view pixel, the image pixel it samples (the homography applied
        once, here, instead of at every frame): an int16 map for ``cv2.remap``."""
        n = self.topview.size
        u, v = np.meshgrid(np.arange(n, dtype=float), np.arange(self._rows, dtype=float))
        src = np.linalg.inv(self.homography) @ np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
        with np.errstate(divide="ignore", invalid="ignore"):
            x, y = src[0] / src[2], src[1] / src[2]
        outside = ~(np.isfinite(x) & np.isfinite(y))
        x = np.where(outside, -1.0, np.clip(x, -1.0, 32000.0))
        y = np.where(outside, -1.0, np.clip(y, -1.0, 32000.0))
        return np.dstack([np.rint(x).astype(np.int16).reshape(self._rows, n),
                          np.rint(y).astype(np.int16).reshape(self._rows, n)])

    def warp(self, labels: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The 300 x 300 top view (nearest neighbour: labels stay labels), by ``cv2.remap`` with the
        precomputed map of the homography (equivalent to ``cv2.warpPerspective`` with INTER_NEAREST
        up to the rounding of exact half pixels, and faster)."""
        n = self.topview.size
        top = np.zeros((n, n), dtype=np.uint8) if out is None else out
        cv2.remap(labels, self._map, None, cv2.INTER_NEAREST, dst=top[: self._rows],
                  borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        return top

    def erode(self, top: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The erosion filter: thinner lines, fewer pixels to fit (paper Fig. 7)."""
        if self.config.erosion_passes <= 0:
            return top
        out = np.zeros_like(top) if out is None else out
        # the rows below the visible ones stay empty (see _visible_rows)
        cv2.erode(top[: self._rows], self._kernel, dst=out[: self._rows], iterations=self.config.erosion_passes,
                  borderType=cv2.BORDER_REPLICATE)
        return out

    def extract(self, top: np.ndarray):
        """(u, v, label) of every lane pixel of the top view, without a Python loop over pixels."""
        pts = cv2.findNonZero(top[: self._rows])
        if pts is None:
            empty = np.zeros(0, dtype=np.intp)
            return empty, empty, empty
        pts = pts.reshape(-1, 2)
        u, v = pts[:, 0], pts[:, 1]
        return u, v, top[v, u]

    def fit(self, u: np.ndarray, v: np.ndarray, lab: np.ndarray) -> tuple[LaneFit, ...]:
        """The 4 x 3 least-squares fits and the held-out choice, vectorised over lanes.

        x depends on the row only and y on the column only, so per (lane, row) the pixel count
        and the sums of y and y^2 are all the fits need: one compiled pass (``_row_sums``). Every
        ``holdout``-th row is held out. A matrix product with the powers [t^0 .. t^6] of the
        rows gives each lane's sufficient statistics (Gram matrix of [1, t, t^2, t^3], moments
        with y, y'y) for the fit rows and the held-out rows. The fits solve the normal equations
        of all lanes and degrees in one batched solve (each system padded to 4 x 4); the
        held-out residual variance follows from the held-out statistics without touching the
        pixels again: RSS = y'y - 2 c'V'y + c'V'Vc.
        """
        cfg = self.config
        nl, rows = 5, self._rows  # the rows below the visible ones are empty
        # per (lane, row): pixel count, sum of y, sum of y^2; per lane: pixels, fit rows, farthest and nearest row
        per_row, stats = _row_sums(u, v, lab, self._col_y, rows, self._fit_row)
        # one product with the row powers, fit rows | held-out rows: (3, 5, 2, 7) = sums of t^k, t^k y, t^k y^2
        m = (per_row.reshape(3 * nl, rows) @ self._row_pow_split[:rows]).reshape(3, nl, 2, 7)
        gram = m[0][..., self._hankel4]  # (5, 2, 4, 4): sums of t^(i+j)
        gram_fit, gram_val = gram[:, 0], gram[:, 1]
        vy_fit, vy_val = m[1, :, 0, :4], m[1, :, 1, :4]
        yy_val = m[2, :, 1, 0]
        # per lane, few numbers: plain Python from here is faster than more numpy calls
        counts, fit_rows, first_row, last_row = stats.tolist()  # fit_rows: distinct rows each fit rests on
        row_x = self._row_x_list
        hi_all, lo_all = [row_x[r] for r in first_row], [row_x[r] for r in last_row]
        span = [h - lo for h, lo in zip(hi_all, lo_all, strict=True)]  # meaningless for an empty lane
        valid = tuple(k > 0 and counts[k] >= cfg.min_pixels and span[k] >= cfg.min_span for k in range(nl))
        # each degree's (d+1) system padded to 4 x 4 with identity; an absent lane solves identity
        use, eye_rest, use_rhs = self._padding(valid)
        a = use * gram_fit + eye_rest  # (3, 5, 4, 4)
        rhs = use_rhs * vy_fit  # (3, 5, 4)
        try:
            coefs = np.linalg.solve(a, rhs[..., None])[..., 0]  # (3, 5, 4), zeros beyond each degree
        except np.linalg.LinAlgError:  # a lane on fewer fit rows than a degree has coefficients
            coefs = (np.linalg.pinv(a) @ rhs[..., None])[..., 0]  # that degree is refused below
        n_val = np.maximum(gram_val[:, 0, 0], 1.0)
        c_gram = (coefs[..., None, :] @ gram_val)[..., 0, :]  # (3, 5, 4): c' G per degree and lane
        rss = yy_val + (coefs * (c_gram - 2.0 * vy_val)).sum(-1)
        mean_r = (vy_val[:, 0] - c_gram[..., 0]) / n_val  # G[0, j] = sum t^j, so c' G[:, 0] = sum of the fit
        variances = (rss / n_val - mean_r**2).T.tolist()  # (5, 3) held-out residual variance
        metric = coefs @ self._t_to_x.T  # (3, 5, 4): coefficients in x, lowest power first
        lanes = []
        for lab_id in LANE_LABELS:
            c = int(round(counts[lab_id]))
            if not valid[lab_id]:
                reason = (f"{c} pixels (< {cfg.min_pixels})" if c < cfg.min_pixels
                          else f"visible over {span[lab_id]:.1f} m (< {cfg.min_span:.1f} m)")
                lanes.append(LaneFit(label=lab_id, present=False, pixels=c, reason=reason))
                continue
            # a short piece of line cannot carry a curvature (or its change): degree by visible extent
            # and a degree needs more distinct rows than it has coefficients
            var = [max(v, 0.0) if span[lab_id] >= need and fit_rows[lab_id] > d else math.inf
                   for v, need, d in zip(variances[lab_id], cfg.degree_spans, DEGREES, strict=True)]
            if var[0] == math.inf:
                reason = f"on {fit_rows[lab_id]} fit row(s): too few for a line"
                lanes.append(LaneFit(label=lab_id, present=False, pixels=c, reason=reason))
                continue
            # the smallest held-out variance; a higher degree must beat a lower one by a margin
            bar = min(var) * self._tie + self._var_floor
            k = next(i for i, v in enumerate(var) if v <= bar)
            lanes.append(LaneFit(label=lab_id, present=True, degree=DEGREES[k],
                                 coefficients=tuple(metric[k, lab_id].tolist()), variance=var[k],
                                 variances=tuple(var), pixels=c, span=(lo_all[lab_id], hi_all[lab_id])))
        return tuple(lanes)

    def path(self, lanes: tuple[LaneFit, ...]) -> tuple[np.ndarray | None, str, list | None]:
        """The vision path (31 points from the vehicle to the farthest lane point seen), its
        source, and its polynomial near the vehicle (y = sum c_i x^i).

        With both lanes it is their midpoint, and beyond the end of the shorter one the longer
        lane offset by half the width measured there; with one lane, that lane offset by half a
        lane width (the width learned from two-lane frames). 31 points are few: plain Python
        evaluates them faster than numpy would.
        """
        left, right = lanes[1], lanes[2]
        w = self.lane_width
        x0 = self.topview.x0
        if left.present and right.present:
            c = [0.5 * (a + b) for a, b in zip(left.coefficients, right.coefficients, strict=True)]
            x_both = min(left.span[1], right.span[1])  # both lanes seen up to here
            x_mid = 0.5 * (max(left.span[0], right.span[0]) + x_both)
            width = left.y_at(x_mid) - right.y_at(x_mid)
            if 2.0 < width < 6.0:  # a plausible lane: learn its width for the one-lane case
                self.lane_width += self.config.width_smoothing * (width - self.lane_width)
            far = left if left.span[1] >= right.span[1] else right
            # beyond the shorter lane: the farther one, offset by half the width measured where both end
            half = 0.5 * (left.y_at(x_both) - right.y_at(x_both)) * (1.0 if far is left else -1.0)
            beyond = [far.coefficients[0] - half, *far.coefficients[1:]]
            x_end, source = far.span[1], "both"
        elif left.present:
            c = [left.coefficients[0] - w / 2, *left.coefficients[1:]]
            x_end, x_both, beyond, source = left.span[1], left.span[1], c, "left"
        elif right.present:
            c = [right.coefficients[0] + w / 2, *right.coefficients[1:]]
            x_end, x_both, beyond, source = right.span[1], right.span[1], c, "right"
        else:
            return None, "none", None
        step = (x_end - x0) / (N_POINTS - 1)
        c0, c1, c2, c3 = c
        b0, b1, b2, b3 = beyond
        xs = [x0 + i * step for i in range(N_POINTS)]
        ys = [((c3 * x + c2) * x + c1) * x + c0 if x <= x_both else ((b3 * x + b2) * x + b1) * x + b0 for x in xs]
        return np.array((xs, ys)).T, source, c

    def process(self, labels: np.ndarray, stamp: float | None = None, timed: bool = False,
                validate: bool = True) -> LaneResult:
        """The whole step on one label image. ``validate=False`` skips the input checks (for frames
        this package rendered itself); ``timed`` records each stage's time in ``timings`` [ms]."""
        clock = time.perf_counter
        t0 = clock()
        img = validate_labels(labels, (self.camera.height, self.camera.width)) if validate else labels
        t1 = clock()
        top = self.warp(img, self._buffers[0])
        t2 = clock()
        top = self.erode(top, self._buffers[1])
        t3 = clock()
        u, v, lab = self.extract(top)
        t4 = clock()
        lanes = self.fit(u, v, lab)
        t5 = clock()
        path, source, poly = self.path(lanes)
        offset = None if poly is None else float(poly[0])
        reliable = int(offset is not None and abs(offset) < self.config.reliability_fraction * self.lane_width)
        t6 = clock()
        timings = {}
        if timed:
            timings = {"validate": (t1 - t0) * 1e3, "ipm": (t2 - t1) * 1e3, "erosion": (t3 - t2) * 1e3,
                       "extract": (t4 - t3) * 1e3, "fit_select": (t5 - t4) * 1e3, "path": (t6 - t5) * 1e3,
                       "step": (t6 - t1) * 1e3}
        return LaneResult(path=path, lane_reliability=reliable, offset_at_vehicle=offset, lanes=lanes,
                          lane_width=self.lane_width, source=source, stamp=stamp, timings=timings)


@jit
def _row_sums(u, v, lab, col_y, rows, fit_row):
    """``fit``'s pixel statistics in one pass: per (lane, row) the pixel count, the sum of y and
    of y^2 (3 x (5 rows)); per lane (4 x 5) its pixel count, its fit rows (rows held in the fit
    that hold a pixel), its farthest and its nearest row (0 and rows - 1 for a lane without a
    pixel). The sums run in pixel order, as ``np.bincount``'s do."""
    nl = 5
    per_row = np.zeros((3, nl * rows))
    for i in range(u.shape[0]):
        if lab[i] >= nl or v[i] >= rows:
            raise ValueError("a lane label above 4 or a pixel below the visible rows of the top view")
        k = np.int64(lab[i]) * rows + v[i]
        y = col_y[u[i]]
        per_row[0, k] += 1.0
        per_row[1, k] += y
        per_row[2, k] += y * y
    stats = np.zeros((4, nl), dtype=np.int64)
    for lane in range(nl):
        first, last, n, fits = -1, rows - 1, 0, 0
        for r in range(rows):
            c = per_row[0, lane * rows + r]
            if c > 0.0:
                if first < 0:
                    first = r
                last = r
                n += np.int64(c)
                if fit_row[r]:
                    fits += 1
        stats[0, lane], stats[1, lane] = n, fits
        stats[2, lane], stats[3, lane] = max(first, 0), last
    return per_row, stats


def paper_lane_reliability_px(lpts_u: float, road_width_px: float) -> bool:
    """Paper equation 7 in its own pixel units: |150 - lpts| < W_r / 5."""
    return abs(150.0 - lpts_u) < road_width_px / 5.0


__all__ = ["LaneFit", "LaneImageError", "LaneProcessor", "LaneProcessorConfig", "LaneResult",
           "paper_lane_reliability_px", "validate_labels"]
