"""Cut the REAL NCEP GFS sample ``gfs-0p25-biscay-2025112906.grb2`` from the shared data.

The source is ``grib/gfs-0p25-biscay-384h-2025112906.grb2`` of the project's shared real data
(``$SAILOPT_SHARED_DATA``, else ``../shared/data`` beside the repository): GFS 0.25 deg, run
2025-11-29 06z, 0..384 h (hourly to 120 h, then 3-hourly: 209 steps), 39 x 26 points,
49.0N..42.75N, 10.0W..0.5W, with 2t, prmsl, gust, tcc and tp besides the wind.

The cut keeps the 10 m wind only and nothing else changes, the way ``grib_copy -w
discipline=0,parameterCategory=2,parameterNumber=2/3,typeOfFirstFixedSurface=103,level=10``
keeps it: every GRIB2 message of discipline 0, parameterCategory 2, parameterNumber 2 (u) or
3 (v), first fixed surface 103 (heightAboveGround) at 10 m, copied byte for byte in source
order. Nothing is decoded or re-encoded; the area is kept whole, since it already covers the
Bay of Biscay, and so are all 209 steps. The same source gives the same bytes.

Run ``python weather_samples/cut_gfs_sample.py [SOURCE] [--out PATH]``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from sailopt.fileio import atomic_path

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parent
SOURCE_NAME = "gfs-0p25-biscay-384h-2025112906.grb2"
DEFAULT_OUT = HERE / "gfs-0p25-biscay-2025112906.grb2"

WIND_KEYS = {"discipline": 0, "parameterCategory": 2, "typeOfFirstFixedSurface": 103}
WIND_PARAMS = {2: "10u", 3: "10v"}  # parameterNumber -> shortName
WIND_LEVEL_M = 10


def shared_data() -> Path:
    """The shared real-data folder: ``$SAILOPT_SHARED_DATA``, else ``../shared/data`` beside the repo."""
    return Path(os.environ.get("SAILOPT_SHARED_DATA", REPO_ROOT.parent / "shared" / "data"))


def default_source() -> Path:
    """The source GRIB in the shared data."""
    return shared_data() / "grib" / SOURCE_NAME


def _is_wind_10m(h) -> bool:
    import eccodes as ec

    if ec.codes_get_long(h, "editionNumber") != 2:
        return False
    if any(ec.codes_get_long(h, key) != value for key, value in WIND_KEYS.items()):
        return False
    if ec.codes_get_long(h, "parameterNumber") not in WIND_PARAMS:
        return False
    return ec.codes_get_long(h, "level") == WIND_LEVEL_M


def wind_messages(source: Path | str) -> list[tuple[int, int, int, str]]:
    """``(offset, length, step_h, shortName)`` of each 10 m wind message of ``source``, in file order."""
    import eccodes as ec

    found = []
    with open(source, "rb") as f:
        while (h := ec.codes_grib_new_from_file(f, headers_only=True)) is not None:
            try:
                if _is_wind_10m(h):
                    found.append((
                        ec.codes_get_long(h, "offset"),
                        ec.codes_get_long(h, "totalLength"),
                        ec.codes_get_long(h, "step"),
                        WIND_PARAMS[ec.codes_get_long(h, "parameterNumber")],
                    ))
            finally:
                ec.codes_release(h)
    return found


def cut(source: Path | str | None = None, out: Path | str = DEFAULT_OUT) -> tuple[Path, list[int]]:
    """Write the 10 m wind messages of ``source`` to ``out`` atomically; return the path and the steps (h)."""
    source = Path(source) if source is not None else default_source()
    if not source.is_file():
        raise FileNotFoundError(f"{source}: source GRIB not found (set SAILOPT_SHARED_DATA or give SOURCE)")
    messages = wind_messages(source)
    if not messages:
        raise ValueError(f"{source}: no 10 m wind (discipline 0, category 2, parameter 2/3, 10 m) message")
    steps = sorted({step for _, _, step, _ in messages})
    for step in steps:
        names = sorted(name for _, _, s, name in messages if s == step)
        if names != ["10u", "10v"]:
            raise ValueError(f"{source}: step {step} h has {names}, expected one 10u and one 10v")
    data = source.read_bytes()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp, open(tmp, "wb") as f:
        for offset, length, _, _ in messages:
            message = data[offset:offset + length]
            if message[:4] != b"GRIB" or message[-4:] != b"7777":
                raise ValueError(f"{source}: message at byte {offset} is not a whole GRIB message")
            f.write(message)
        f.flush()
        os.fsync(f.fileno())
    return out, steps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source", nargs="?", type=Path, default=None,
                    help=f"source GRIB2 (default: $SAILOPT_SHARED_DATA/grib/{SOURCE_NAME}, "
                         f"SAILOPT_SHARED_DATA defaulting to ../shared/data beside the repository)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output GRIB2 (default: {DEFAULT_OUT.name} here)")
    args = ap.parse_args(argv)
    try:
        path, steps = cut(args.source, args.out)
    except (OSError, ValueError) as exc:
        print(f"cut_gfs_sample: error: {exc}", file=sys.stderr)
        return 2
    print(f"{path}: {path.stat().st_size} bytes, {2 * len(steps)} messages (10u, 10v), "
          f"{len(steps)} steps {steps[0]}..{steps[-1]} h")
    return 0


if __name__ == "__main__":
    sys.exit(main())
