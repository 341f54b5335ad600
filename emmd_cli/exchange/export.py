"""``emmd export``: a plan written as a mission file, its format from the output's suffix or ``--format``.

| format | suffix | writer |
|---|---|---|
| ``plan`` | ``.plan`` | QGroundControl JSON (:mod:`.qgc`) |
| ``waypoints`` | ``.waypoints`` | MAVLink plain text ``QGC WPL 110`` (:mod:`.qgc`) |
| ``kmz`` | ``.kmz`` | DJI WPML (:mod:`.dji`) |
| ``kml`` | ``.kml`` | Google Earth (:mod:`.dji`) |
| ``geojson`` | ``.geojson`` | RFC 7946 (:mod:`.geojson`) |
| ``litchi`` | ``.csv`` with ``--format litchi`` | Litchi's mission CSV (:mod:`.litchi`) |
| ``ros2`` | a directory, ``--format ros2`` | a ROS 2 bag, MCAP storage (:mod:`.ros2`) |

Every format but ``ros2`` is geodetic and needs ``--origin`` or ``--crs``. With ``split`` each sortie the
plan was split into (``emmd plan --max-flight-time``) is written as its own mission, ``OUT.sortie<k>.<suffix>``;
a fleet's plan writes one mission per vehicle, ``OUT.agent<k>.<suffix>``.
Files are written atomically.
"""

from __future__ import annotations

from pathlib import Path

from emmd_cli.errors import InputError
from emmd_cli.exchange import qgc
from emmd_cli.exchange.dji import kml_text, kmz_bytes
from emmd_cli.exchange.geojson import geojson_text
from emmd_cli.exchange.litchi import litchi_csv
from emmd_cli.exchange.mission import read_plan_npz, sorties_of
from emmd_cli.exchange.ros2 import write_bag
from emmd_cli.io import atomic_write, input_file

FORMATS = {".plan": "plan", ".waypoints": "waypoints", ".kmz": "kmz", ".kml": "kml", ".geojson": "geojson"}
NAMED = ("plan", "waypoints", "kmz", "kml", "geojson", "litchi", "ros2")
SUFFIX_OF = {"plan": ".plan", "waypoints": ".waypoints", "kmz": ".kmz", "kml": ".kml", "geojson": ".geojson",
             "litchi": ".csv", "ros2": ""}


def format_of(out: str, fmt: str | None) -> str:
    """The format asked for, or the one the output's suffix names; InputError when neither tells."""
    if fmt is not None:
        if fmt not in NAMED:
            raise InputError(f"--format must be one of {', '.join(NAMED)}, got {fmt!r}")
        if fmt != "ros2" and Path(out).suffix.lower() != SUFFIX_OF[fmt]:
            raise InputError(f"--format {fmt} writes a {SUFFIX_OF[fmt]} file, not {out}")
        return fmt
    suffix = Path(out).suffix.lower()
    if suffix == ".csv":
        raise InputError(f"{out}: a .csv mission is Litchi's: give --format litchi")
    if suffix not in FORMATS:
        raise InputError(f"{out}: cannot tell the format from the suffix '{suffix}' (known: "
                         f"{', '.join(FORMATS)}; --format litchi for .csv, --format ros2 for a bag directory)")
    return FORMATS[suffix]


def render(mission, fmt: str, georef, altitude_mode: str) -> bytes:
    """The bytes of one mission file in a geodetic format."""
    if fmt in ("plan", "waypoints"):
        text = (qgc.plan_text if fmt == "plan" else qgc.waypoints_text)(mission, georef, altitude_mode)
        return text.encode()
    if fmt == "geojson":
        return geojson_text(mission, georef, altitude_mode).encode()
    if fmt == "kmz":
        return kmz_bytes(mission, georef, altitude_mode)
    if fmt == "kml":
        return kml_text(mission, georef, altitude_mode).encode()
    return litchi_csv(mission, georef, altitude_mode).encode()


def per_agent(out: str, a: int, fmt: str) -> str:
    """The file of agent a of a fleet: ``OUT.agent<a>.<suffix>`` (a bag directory ``OUT.agent<a>``)."""
    p = Path(out)
    return f"{p}.agent{a}" if fmt == "ros2" else f"{p.with_suffix('')}.agent{a}{p.suffix}"


def export(plan: str, out: str, fmt: str | None = None, georef=None, units: str = "m",
           altitude_mode: str = "relative", split: bool = False) -> list[str]:
    """Write ``plan`` (an NPZ or CSV from ``emmd plan``) as a mission; returns the files written."""
    fmt = format_of(out, fmt)
    input_file(plan, "plan file")
    if fmt != "ros2" and georef is None:
        raise InputError(f"--format {fmt} writes latitudes and longitudes: give --origin LAT,LON,ALT (the plan's "
                         "frame as a local tangent plane, x east, y north, z up) or --crs EPSG:CODE")
    if altitude_mode not in ("relative", "amsl"):
        raise InputError(f"--altitude-mode must be relative or amsl, got {altitude_mode!r}")
    missions = read_plan_npz(plan, units)
    if len(missions) > 1 and split:
        raise InputError("--split is for one vehicle's sorties: a fleet's plan is not split")
    parts = [(out, missions[0])] if len(missions) == 1 else [(per_agent(out, a, fmt), m) for a, m in enumerate(missions)]
    if parts[0][1].kind == "panda" and fmt != "ros2":
        raise InputError("a Panda's plan is joint angles in the robot's base frame, not a flight: export it with "
                         "--format ros2 (a JointTrajectory)")
    if split:
        p = Path(out)
        stem, suffix = (str(p.with_suffix("")), p.suffix) if fmt != "ros2" else (str(p), "")
        parts = [(f"{stem}.sortie{k}{suffix}", m) for k, m in enumerate(sorties_of(plan, units))]
    if fmt == "ros2":
        for path, m in parts:
            write_bag(m, path)
        return [path for path, _ in parts]
    files = [(path, render(m, fmt, georef, altitude_mode)) for path, m in parts]  # every file rendered first
    for path, data in files:
        atomic_write(path, lambda fh, data=data: fh.write(data))
    return [path for path, _ in files]
