"""Occupancy grids drawn for the tests: images written as map_server keeps them, and hard maps
(walls a few degrees askew, rooms with doors, speckles, unknown space, concave rock)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon, box

FREE_PX, OCC_PX, UNKNOWN_PX = 254, 0, 205  # what map_saver writes (trinary, negate 0)
MAP_YAML = ("resolution: {res}\norigin: [{x0}, {y0}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
            "free_thresh: 0.196\n")


def write_pgm(path: Path, img: np.ndarray, plain: bool = False, maxval: int = 255) -> Path:
    """``img`` (row 0 at the top) as a P5 (binary) or P2 (plain) PGM."""
    rows, cols = img.shape
    if plain:
        body = "\n".join(" ".join(str(int(v)) for v in row) for row in img)
        path.write_bytes(f"P2\n# drawn by the tests\n{cols} {rows}\n{maxval}\n{body}\n".encode())
    else:
        dtype = ">u2" if maxval > 255 else np.uint8
        path.write_bytes(f"P5\n{cols} {rows}\n{maxval}\n".encode()
                         + np.asarray(img, dtype=dtype).tobytes())
    return path


def write_map(folder: Path, img: np.ndarray, *, name: str = "map", fmt: str = "pgm",
              res: float = 0.05, origin=(0.0, 0.0), extra: str = "") -> Path:
    """A map YAML and its image (``fmt``: ``pgm`` P5, ``p2``, ``png``) in ``folder``."""
    from PIL import Image

    image = folder / f"{name}.{'png' if fmt == 'png' else 'pgm'}"
    if fmt == "png":
        Image.fromarray(np.asarray(img, dtype=np.uint8)).save(image)
    else:
        write_pgm(image, img, plain=fmt == "p2")
    yaml = folder / f"{name}.yaml"
    yaml.write_text(f"image: {image.name}\n" + MAP_YAML.format(res=res, x0=origin[0], y0=origin[1])
                    + extra)
    return yaml


def raster(shape, res: float, geom) -> np.ndarray:
    """The cells (row 0 at the BOTTOM) whose centre lies inside ``geom``."""
    rows, cols = shape
    x = (np.arange(cols) + 0.5) * res
    y = (np.arange(rows) + 0.5) * res
    X, Y = np.meshgrid(x, y)
    return shapely.contains_xy(geom, X, Y)


def image_of(occupied: np.ndarray, unknown: np.ndarray | None = None) -> np.ndarray:
    """The map_saver image (row 0 at the top) of grids with row 0 at the bottom."""
    img = np.full(occupied.shape, FREE_PX, dtype=np.uint8)
    if unknown is not None:
        img[unknown] = UNKNOWN_PX
    img[occupied] = OCC_PX
    return img[::-1]


def building(rows: int = 200, cols: int = 320, res: float = 0.05, seed: int = 0,
             speckle: float = 0.002):
    """A floor of 16 x 10 m: outer walls, inner walls 4 degrees askew with doors (rooms:
    holes of the wall region), a concave rock (a U turned 20 degrees and a blob of discs),
    speckles, and unknown space beyond a broken wall in one corner. Returns ``(occupied,
    unknown)``, row 0 at the bottom."""
    w, h = cols * res, rows * res
    walls = box(0, 0, w, h).difference(box(0.15, 0.15, w - 0.15, h - 0.15))
    inner = []
    for x in (5.0, 10.5):  # two walls a few degrees askew, each with a door of 1 m
        wall = affinity.rotate(box(x, 0.1, x + 0.15, h - 0.1), 4, origin=(x, h / 2))
        inner.append(wall.difference(box(x - 1, 4.0, x + 1, 5.0)))
    corridor = affinity.rotate(box(0.1, 6.5, 5.0, 6.65), -3, origin=(2.5, 6.5))
    inner.append(corridor.difference(box(2.0, 6.0, 3.0, 7.5)))
    u = box(12.0, 2.0, 14.0, 4.0).difference(box(12.4, 2.4, 13.6, 4.5))
    rock = shapely.union_all([affinity.rotate(u, 20), Point(7.5, 7.5).buffer(0.7),
                              Point(8.2, 7.9).buffer(0.5), Point(7.0, 8.3).buffer(0.4)])
    occupied = raster((rows, cols), res, shapely.union_all([walls, *inner, rock]))
    unknown = raster((rows, cols), res, box(13.0, 7.0, w, h)) & ~occupied
    occupied &= ~raster((rows, cols), res, box(14.0, h - 0.2, 15.0, h))  # a broken outer wall
    rng = np.random.default_rng(seed)
    occupied |= (rng.random((rows, cols)) < speckle) & ~unknown
    return occupied, unknown


__all__ = ["write_pgm", "write_map", "raster", "image_of", "building", "Polygon"]
