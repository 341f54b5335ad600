"""Georeferencing: the plan's frame (metres) to geodetic coordinates and back, through pyproj.

Two ways to place a plan on the Earth:

- :class:`LocalTangent` (``--origin LAT,LON,ALT``): the mesh frame is a local tangent plane at the origin,
  x east, y north, z up (ENU), in metres; the origin is at (LAT, LON) degrees on WGS84 and ALT metres of
  height. PROJ's ``topocentric`` conversion through Earth-centred coordinates does the exact transform (no
  flat-Earth approximation: 10 km out, the tangent plane is 7.8 m above the ellipsoid, and that is kept).
- :class:`Projected` (``--crs EPSG:CODE``): the mesh's x, y are easting and northing of a projected CRS
  (a UTM zone, a national grid), z the height; positions go through that CRS's inverse projection.

Heights: the conversion treats ALT as a height above the WGS84 ellipsoid; over a mission's extent the
geoid is flat to centimetres, so ALT may be given in any vertical datum and every absolute height comes out
in that datum. A mission in relative altitudes (``--altitude-mode relative``, the default) only uses
differences; ``amsl`` writes ALT + the height above the origin, so give ALT above mean sea level for
MAVLink's AMSL frame and as an ellipsoidal (GNSS) height for DJI's WGS84 height mode. Angles in degrees at
this interface (what mission formats store).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

import numpy as np

from emmd_cli.errors import InputError

EXPORT_EXTRA = "pip install 'emmd[export]'"


def need(module: str):
    """Import an optional export library, or InputError naming the extra that installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(f"this needs the optional package '{module.split('.')[0]}': {EXPORT_EXTRA}") from None


TANGENT_REACH = 1_000_000.0      # metres from its origin a local tangent plane is used over (1000 km)
HEIGHTS = (-12_000.0, 100_000.0)  # metres: from the deepest trench to the edge of space


def _on_earth(lat, lon, h):
    """Geodetic coordinates (degrees, metres) checked to be finite and in range; InputError otherwise (a
    mission file holding them would misfly)."""
    lat, lon, h = (np.asarray(v, dtype=float) for v in (lat, lon, h))
    if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(lon)) and np.all(np.isfinite(h))
            and np.all(np.abs(lat) <= 90) and np.all(np.abs(lon) <= 180)):
        raise InputError("the plan does not map to latitudes and longitudes on the Earth in this frame: are "
                         "--origin or --crs and --units right?")
    if np.any(h < HEIGHTS[0]) or np.any(h > HEIGHTS[1]):
        raise InputError(f"the plan reaches a height of {float(h[np.argmax(np.abs(h))]):.6g} m, outside "
                         f"{HEIGHTS[0]:g} to {HEIGHTS[1]:g} m: are --origin or --crs and --units right?")
    return lat, lon, h


@dataclass(frozen=True)
class LocalTangent:
    """ENU metres about a geodetic origin (degrees, metres)."""

    lat: float
    lon: float
    alt: float

    def _transformer(self):
        pyproj = need("pyproj")
        return pyproj.Transformer.from_pipeline(
            "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad +step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lon_0={self.lon!r} +lat_0={self.lat!r} +h_0={self.alt!r}")

    def to_geodetic(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Latitudes, longitudes (degrees) and heights (metres) of ENU points P (n, 3)."""
        P = np.asarray(P, dtype=float)
        if not np.all(np.abs(P) <= TANGENT_REACH):  # NaN too
            raise InputError(f"the plan reaches beyond {TANGENT_REACH / 1000:g} km of --origin, farther than a "
                             "local tangent plane holds: are --origin and --units right?")
        lon, lat, h = self._transformer().transform(P[:, 0], P[:, 1], P[:, 2], direction="INVERSE")
        return _on_earth(lat, lon, h)

    def from_geodetic(self, lat, lon, alt) -> np.ndarray:
        """ENU points (n, 3) of latitudes, longitudes (degrees) and heights (metres)."""
        e, n, u = self._transformer().transform(np.asarray(lon, float), np.asarray(lat, float), np.asarray(alt, float))
        return np.stack([np.asarray(e), np.asarray(n), np.asarray(u)], axis=-1)

    def as_dict(self) -> dict:
        return {"origin": [self.lat, self.lon, self.alt]}


@dataclass(frozen=True)
class Projected:
    """Easting, northing and height in a projected CRS (``EPSG:CODE``)."""

    crs: str

    def _transformer(self):
        pyproj = need("pyproj")
        try:
            src = pyproj.CRS.from_user_input(self.crs)
        except pyproj.exceptions.CRSError as err:
            raise InputError(f"--crs {self.crs}: not a coordinate reference system pyproj knows ({err})") from None
        if not src.is_projected:
            raise InputError(f"--crs {self.crs} is not a projected CRS (metres east and north): give a UTM zone "
                             "or a national grid, or --origin for a local frame")
        return pyproj.Transformer.from_crs(src, "EPSG:4326", always_xy=True)

    def to_geodetic(self, P: np.ndarray):
        P = np.asarray(P, dtype=float)
        with np.errstate(all="ignore"):
            lon, lat = self._transformer().transform(P[:, 0], P[:, 1])
        return _on_earth(lat, lon, P[:, 2].copy())

    def from_geodetic(self, lat, lon, alt) -> np.ndarray:
        x, y = self._transformer().transform(np.asarray(lon, float), np.asarray(lat, float), direction="INVERSE")
        return np.stack([np.asarray(x), np.asarray(y), np.asarray(alt, float)], axis=-1)

    def as_dict(self) -> dict:
        return {"crs": self.crs}


def parse_origin(text: str) -> LocalTangent:
    """``LAT,LON,ALT`` (degrees, degrees, metres) -> :class:`LocalTangent`; InputError when malformed."""
    try:
        lat, lon, alt = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--origin takes LAT,LON,ALT (degrees, degrees, metres), got {text!r}") from None
    if not (np.isfinite([lat, lon, alt]).all() and -90 <= lat <= 90 and -180 <= lon <= 180 and abs(alt) <= 1e5):
        raise InputError(f"--origin {text}: latitude must be in [-90, 90], longitude in [-180, 180] degrees and "
                         "the altitude within 100 km")
    return LocalTangent(lat, lon, alt)


def compass_heading(yaw: np.ndarray) -> np.ndarray:
    """Compass headings in degrees, [0, 360): 0 north, clockwise, of ENU yaws (radians, counter-clockwise
    from east)."""
    return np.mod(90.0 - np.degrees(yaw), 360.0)


def enu_yaw(heading: np.ndarray) -> np.ndarray:
    """ENU yaws (radians, counter-clockwise from east, in [-pi, pi)) of compass headings in degrees."""
    return np.mod(np.radians(90.0 - np.asarray(heading, float)) + np.pi, 2 * np.pi) - np.pi
