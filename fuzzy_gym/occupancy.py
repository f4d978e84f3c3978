"""Occupancy grids as ROS map_server keeps them: a YAML file beside a PGM or PNG image.

A map YAML (as ``map_saver`` of ROS 2 Nav2 and of ROS 1 write it, and slam_toolbox, gmapping
and Cartographer through it)::

    image: office.pgm            # relative to the YAML file (or absolute)
    resolution: 0.05             # metres per cell, > 0
    origin: [-12.5, -8.0, 0.0]   # pose of the lower-left pixel: x, y (m), yaw (rad, must be 0)
    negate: 0                    # 0/1 or false/true: white is occupied
    occupied_thresh: 0.65        # 0..1
    free_thresh: 0.196           # 0..1, below occupied_thresh
    mode: trinary                # optional: trinary (default), scale or raw

Pixels become cell values by map_server's rule (Nav2's ``map_io.cpp``), cell by cell:

* ``shade`` = the mean of the red, green and blue channels over their maximum (a grey image:
  its value over its maxval, so a 16-bit or a maxval-1000 PGM reads exactly); in ``trinary``
  mode an image with an alpha channel averages its alpha (255 = opaque) in as a fourth channel;
* ``occ = shade`` if ``negate`` else ``1 - shade``;
* ``trinary``: ``occ > occupied_thresh`` -> 100 (occupied), ``occ < free_thresh`` -> 0
  (free), else -1 (unknown);
* ``scale``: a pixel not fully opaque -> -1; else as trinary, with the values between the
  thresholds ``rint(100 (occ - free_thresh) / (occupied_thresh - free_thresh))``;
* ``raw``: ``round(255 shade)`` when it is 0..100, else -1 (no thresholds, no negate).

A cell is then occupied at 100 (the lethal value of Nav2's costmap), unknown at -1 (counted
as occupied by default: ``unknown="free"`` counts it free), free at 0..99. Image row 0 is the
top of the map; :class:`OccupancyMap` holds row 0 at the bottom (``values[i, j]`` is the
cell whose lower-left corner is ``origin + (j, i) * resolution``), as the OccupancyGrid
message does. A non-zero yaw is refused (``origin[2]``): the arena is an axis-aligned box.

:func:`trace_obstacles` turns the occupied cells into the scenario's simple polygons.
Every refusal is a :class:`~fuzzy_gym.scenario.ScenarioError` ``FILE: FIELD: reason``.
"""

from __future__ import annotations

import io
import math
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fuzzy_gym.checks import is_integer, is_real
from fuzzy_gym.files import (
    MAX_IMAGE_BYTES,
    InputError,
    load_yaml,
    printable,
    read_bytes,
    read_text,
    shown,
)
from fuzzy_gym.scenario import ScenarioError

__all__ = [
    "OccupancyMap",
    "load_map",
    "cell_values",
    "read_image",
    "grid_image",
    "MAP_KEYS",
    "MODES",
    "UNKNOWN",
    "MAX_MAP_CELLS",
    "MAX_MAP_YAML_BYTES",
    "OCCUPIED",
    "FREE",
    "UNKNOWN_VALUE",
]

MAP_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode")
_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
MODES = ("trinary", "scale", "raw")
UNKNOWN = ("occupied", "free")  # what an unknown cell counts as
OCCUPIED, FREE, UNKNOWN_VALUE = 100, 0, -1  # the OccupancyGrid values
#: cells an image may hold: 10 million (25,000 m^2 at 5 cm; a 5,000 m^2 floor is 2 million)
MAX_MAP_CELLS = 10_000_000
MAX_MAP_YAML_BYTES = 64 * 2**10  # a map YAML is a few hundred bytes


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """An occupancy grid read from a map YAML. Lengths in metres.

    ``values`` ``int8 (rows, cols)``: the OccupancyGrid values (100 occupied, 0..99 free, -1
    unknown), row 0 at the BOTTOM of the map (the image's last row). ``occupied`` ``bool
    (rows, cols)``: the cells that are obstacles (value 100, and the unknown ones unless
    ``unknown_as == "free"``); ``unknown`` ``bool (rows, cols)``: the cells of value -1.
    ``origin`` ``(x, y, yaw)``: the lower-left corner of cell ``(0, 0)``; ``extent``
    ``(xmin, ymin, xmax, ymax)``: the map's box, the scenario's arena. ``path``: the map
    YAML, ``image``: its image.
    """

    values: np.ndarray
    occupied: np.ndarray
    unknown: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    path: str | None = None
    unknown_as: str = "occupied"
    mode: str = "trinary"
    image: str | None = None  # the image file, as resolved from the YAML

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        rows, cols = self.values.shape
        x0, y0 = self.origin[0], self.origin[1]
        return (x0, y0, x0 + cols * self.resolution, y0 + rows * self.resolution)

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """The ``(row, col)`` of the cell holding point ``(x, y)`` (row 0 at the bottom), or
        ``None`` outside the map."""
        rows, cols = self.values.shape
        fx = (x - self.origin[0]) / self.resolution
        fy = (y - self.origin[1]) / self.resolution
        if not (0.0 <= fx < cols and 0.0 <= fy < rows):  # outside, or not finite
            return None
        return (min(math.floor(fy), rows - 1), min(math.floor(fx), cols - 1))

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """The x of each column's centre ``(cols,)`` and the y of each row's ``(rows,)``."""
        rows, cols = self.values.shape
        return (self.origin[0] + (np.arange(cols) + 0.5) * self.resolution,
                self.origin[1] + (np.arange(rows) + 0.5) * self.resolution)


def grid_image(occ: OccupancyMap, free=(250, 250, 248), occupied=(40, 40, 40),
               unknown=(185, 185, 190)) -> np.ndarray:
    """The grid as an RGB image ``uint8 (rows, cols, 3)``, row 0 at the TOP (as drawn): free,
    occupied and unknown cells in the colours given (an unknown cell in ``unknown`` whether
    it counts as occupied or not)."""
    img = np.empty((*occ.values.shape, 3), dtype=np.uint8)
    img[:] = free
    img[occ.values == OCCUPIED] = occupied
    img[occ.unknown] = unknown
    return img[::-1]


# --- the YAML ----------------------------------------------------------------------------------


def load_map(path: str | os.PathLike, *, unknown: str = "occupied") -> OccupancyMap:
    """The occupancy grid of the map YAML ``path`` and its image (module docstring);
    ``unknown``: what an unknown cell counts as, ``"occupied"`` or ``"free"``. Raises
    :class:`~fuzzy_gym.scenario.ScenarioError` ``PATH: FIELD: reason``."""
    source = str(path)
    if unknown not in UNKNOWN:
        raise ScenarioError("unknown", f"expected 'occupied' or 'free', got {shown(unknown)}")
    try:
        data = load_yaml(read_text(path, MAX_MAP_YAML_BYTES))
    except InputError as exc:
        raise ScenarioError(exc.field, exc.reason, source) from None
    try:
        fields = map_fields(data)
        image = Path(fields["image"])
        if not image.is_absolute():
            image = Path(path).parent / image
        gray, alpha = read_image(image)
        values = cell_values(gray, alpha, fields["mode"], fields["negate"],
                             fields["occupied_thresh"], fields["free_thresh"])
        _check_extent(fields["origin"], fields["resolution"], values.shape)
    except ScenarioError as exc:
        raise exc.with_source(source) from None
    values = np.ascontiguousarray(values[::-1])  # row 0 at the bottom
    is_unknown = values == UNKNOWN_VALUE
    occupied = values == OCCUPIED
    if unknown == "occupied":
        occupied |= is_unknown
    for a in (values, occupied, is_unknown):
        a.setflags(write=False)
    return OccupancyMap(values=values, occupied=occupied, unknown=is_unknown,
                        resolution=fields["resolution"], origin=fields["origin"],
                        path=source, unknown_as=unknown, mode=fields["mode"], image=str(image))


def _check_extent(origin, resolution: float, shape) -> None:
    """The map's box must be finite and its cells distinct in float64: a ``ScenarioError`` on
    ``origin`` for a corner so far out that a cell's width is lost in its coordinates."""
    for k, (x0, n) in enumerate(((origin[0], shape[1]), (origin[1], shape[0]))):
        end = x0 + n * resolution
        if not math.isfinite(end) or abs((end - x0) - n * resolution) > 1e-6 * resolution:
            raise ScenarioError(f"origin[{k}]", f"{x0:g} is too far out for {n} cells of "
                                                f"{resolution:g} m (the cells would not be "
                                                "distinct in float64)")


def _number(data, key: str) -> float:
    value = data[key]
    if not is_real(value) or not math.isfinite(float(value)):
        raise ScenarioError(key, f"expected a finite number, got {shown(value)}")
    return float(value)


def map_fields(data: Any) -> dict[str, Any]:
    """The checked fields of a map YAML's contents: ``image`` (str), ``resolution``,
    ``origin`` ``(x, y, 0.0)``, ``negate`` (bool), ``occupied_thresh``, ``free_thresh``,
    ``mode``; a ``ScenarioError`` naming the first bad field otherwise."""
    if not isinstance(data, dict):
        raise ScenarioError("<root>", f"expected a mapping of map_server keys "
                                      f"({', '.join(MAP_KEYS)}), got {type(data).__name__}")
    for key in data:
        if key not in MAP_KEYS:
            name = printable(key, 40) if isinstance(key, str) else shown(key)
            raise ScenarioError(name, f"unknown key (allowed: {', '.join(MAP_KEYS)})")
    for key in _REQUIRED:
        if key not in data:
            raise ScenarioError(key, "required key is missing")
    image = data["image"]
    if not isinstance(image, str) or not image.strip():
        raise ScenarioError("image", f"expected a file name, got {shown(image)}")
    resolution = _number(data, "resolution")
    if resolution <= 0:
        raise ScenarioError("resolution", f"must be positive, got {resolution:g}")
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise ScenarioError("origin", f"expected [x, y, yaw], got {shown(origin)}")
    xyw = []
    for i, v in enumerate(origin):
        if not is_real(v) or not math.isfinite(float(v)):
            raise ScenarioError(f"origin[{i}]", f"expected a finite number, got {shown(v)}")
        xyw.append(float(v))
    if xyw[2] != 0.0:
        raise ScenarioError("origin[2]", f"a yaw of {xyw[2]:g} rad is not supported: the arena is "
                                         "axis-aligned (rotate the image and set yaw 0)")
    negate = data["negate"]
    if negate not in (0, 1) or not (isinstance(negate, bool) or is_integer(negate)):
        raise ScenarioError("negate", f"expected 0, 1, false or true, got {shown(negate)}")
    occ_th, free_th = _number(data, "occupied_thresh"), _number(data, "free_thresh")
    for key, v in (("occupied_thresh", occ_th), ("free_thresh", free_th)):
        if not 0.0 <= v <= 1.0:
            raise ScenarioError(key, f"must be between 0 and 1, got {v:g}")
    if free_th >= occ_th:
        raise ScenarioError("free_thresh", f"must be below occupied_thresh ({occ_th:g}), "
                                           f"got {free_th:g}")
    mode = data.get("mode", "trinary")
    if mode not in MODES:
        raise ScenarioError("mode", f"expected trinary, scale or raw, got {shown(mode)}")
    return {"image": image, "resolution": resolution, "origin": (xyw[0], xyw[1], 0.0),
            "negate": bool(negate), "occupied_thresh": occ_th, "free_thresh": free_th,
            "mode": mode}


# --- pixels -> cell values ---------------------------------------------------------------------


def cell_values(gray: np.ndarray, alpha: np.ndarray | None, mode: str, negate: bool,
                occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """map_server's cell values ``int8`` of an image (module docstring): ``gray`` the mean of
    the colour channels over their maximum (0..1), ``alpha`` the opacity 0..1 (``None``: an
    image without an alpha channel), in the image's row order."""
    if mode == "raw":
        v = np.round(gray * 255.0)
        return np.where(v <= OCCUPIED, v, UNKNOWN_VALUE).astype(np.int8)
    shade = gray if (alpha is None or mode != "trinary") else (3.0 * gray + alpha) / 4.0
    occ = shade if negate else 1.0 - shade
    out = np.full(gray.shape, UNKNOWN_VALUE, dtype=np.int8)
    if mode == "scale":
        ratio = (occ - free_thresh) / (occupied_thresh - free_thresh)
        out[:] = np.rint(np.clip(ratio, 0.0, 1.0) * 100.0).astype(np.int8)
    out[occ > occupied_thresh] = OCCUPIED
    out[occ < free_thresh] = FREE
    if mode == "scale" and alpha is not None:
        out[alpha < 1.0] = UNKNOWN_VALUE
    return out


_PGM_HEADER = re.compile(rb"(P[25])((?:\s+|#[^\n]*\n)+)")
_TOKEN = re.compile(rb"(?:\s|#[^\n\r]*[\n\r])*(\d+)")


def read_image(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray | None]:
    """``(gray, alpha)`` of an image file: ``gray`` ``float64 (rows, cols)`` the mean of the red,
    green and blue channels over their maximum, ``alpha`` the opacity 0..1 or ``None`` without
    an alpha channel; image row 0 first. PGM (P2 and P5, any maxval) by a bounded reader of its
    own, PNG and the other formats Pillow opens through Pillow. At most :data:`MAX_MAP_CELLS`
    pixels and ``MAX_IMAGE_BYTES`` bytes; a ``ScenarioError`` on field ``image`` otherwise."""
    try:
        data = read_bytes(path, MAX_IMAGE_BYTES)
    except InputError as exc:
        raise ScenarioError("image", f"{printable(str(path), 200)}: {exc.reason}") from None
    if data[:2] in (b"P2", b"P5"):
        return _read_pgm(data, str(path)), None
    return _read_pillow(data, str(path))


def _image_error(path: str, reason: str) -> ScenarioError:
    return ScenarioError("image", f"{printable(path, 200)}: {reason}")


def _check_size(path: str, cols: int, rows: int) -> None:
    if cols < 1 or rows < 1:
        raise _image_error(path, f"has no pixels ({cols} x {rows})")
    if cols * rows > MAX_MAP_CELLS:
        raise _image_error(path, f"{cols} x {rows} = {cols * rows:,} cells, more than the limit "
                                 f"of {MAX_MAP_CELLS:,} (MAX_MAP_CELLS)")


def _read_pgm(data: bytes, path: str) -> np.ndarray:
    """A PGM's grey values over its maxval: the header's three numbers (comments allowed),
    then ``width * height`` values, binary (P5: one byte each, two big-endian above maxval
    255) or decimal text (P2)."""
    pos, numbers = 2, []
    for _ in range(3):
        m = _TOKEN.match(data, pos)
        if m is None or len(m.group(1)) > 9:
            raise _image_error(path, "not a valid PGM header (width, height and maxval expected)")
        numbers.append(int(m.group(1)))
        pos = m.end()
    cols, rows, maxval = numbers
    _check_size(path, cols, rows)
    if not 1 <= maxval <= 65535:
        raise _image_error(path, f"PGM maxval must be 1..65535, got {maxval}")
    n = cols * rows
    if data[:2] == b"P5":
        if pos >= len(data) or not data[pos:pos + 1].isspace():
            raise _image_error(path, "not a valid PGM header (no whitespace after maxval)")
        width = 2 if maxval > 255 else 1
        body = data[pos + 1:]
        if len(body) < n * width:
            raise _image_error(path, f"truncated: {cols} x {rows} pixels need {n * width:,} bytes "
                                     f"of pixel data, the file holds {len(body):,}")
        if body[n * width:].strip():
            raise _image_error(path, f"{len(body) - n * width:,} bytes after the pixel data "
                                     "(one image per file)")
        values = np.frombuffer(body, dtype=">u2" if width == 2 else np.uint8, count=n)
    else:
        body = re.sub(rb"#[^\n\r]*", b"", data[pos:])
        tokens = body.split()
        if len(tokens) != n:
            raise _image_error(path, f"{cols} x {rows} pixels declared, {len(tokens):,} values "
                                     "given")
        try:
            values = np.array(tokens).astype(np.int64)
        except ValueError:
            raise _image_error(path, "a pixel value is not a number") from None
        if values.min() < 0:
            raise _image_error(path, "a pixel value is negative")
    if values.max() > maxval:
        raise _image_error(path, f"a pixel value ({int(values.max())}) is above maxval {maxval}")
    return values.reshape(rows, cols).astype(np.float64) / maxval


def _read_pillow(data: bytes, path: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Gray and alpha of an image Pillow opens (PNG: grey, grey + alpha, 16-bit grey, RGB,
    RGBA, palette with or without transparency, bilevel)."""
    # Pillow (a dependency of matplotlib): loaded only for an image
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the size is checked below, before any pixel
            im = Image.open(io.BytesIO(data))
        _check_size(path, *im.size)
        im.load()
    except ScenarioError:
        raise
    except UnidentifiedImageError:  # its message holds the address of the in-memory file
        raise _image_error(path, "cannot be read as an image (not a PGM, PNG or other format "
                                 "Pillow identifies)") from None
    except Exception as exc:  # Pillow's errors: UnidentifiedImageError, OSError, SyntaxError...
        reason = printable(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, 120)
        raise _image_error(path, f"cannot be read as an image ({reason})") from None
    if "transparency" in im.info or im.mode in ("P", "PA", "1", "CMYK", "YCbCr", "LAB", "HSV"):
        im = im.convert("RGBA" if ("transparency" in im.info or "A" in im.mode) else "RGB")
    if im.mode in ("I;16", "I;16B", "I;16L", "I"):
        a = np.asarray(im).astype(np.float64)
        if a.min() < 0 or a.max() > 65535:
            raise _image_error(path, f"pixel values outside 0..65535 (mode {im.mode})")
        return a / 65535.0, None
    if im.mode not in ("L", "LA", "RGB", "RGBA"):
        raise _image_error(path, f"pixel mode {im.mode} is not supported (grey, grey + alpha, "
                                 "RGB, RGBA, palette or 16-bit grey)")
    a = np.asarray(im).astype(np.float64)
    if im.mode == "L":
        return a / 255.0, None
    if im.mode == "LA":
        return a[..., 0] / 255.0, a[..., 1] / 255.0
    gray = a[..., :3].sum(axis=2) / 3.0 / 255.0
    return gray, (a[..., 3] / 255.0 if im.mode == "RGBA" else None)
