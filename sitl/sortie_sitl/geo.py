"""WGS84 local tangent plane (east/north/up about an origin) via ECEF.

Written out here (a few lines) so the mock needs no geodesy package; the
flight only needs metre accuracy over tens of kilometres.
"""

from __future__ import annotations

import math

A = 6378137.0
F = 1.0 / 298.257223563
E2 = F * (2.0 - F)


def to_ecef(lat: float, lon: float, h: float) -> tuple[float, float, float]:
    la, lo = math.radians(lat), math.radians(lon)
    n = A / math.sqrt(1.0 - E2 * math.sin(la) ** 2)
    return ((n + h) * math.cos(la) * math.cos(lo),
            (n + h) * math.cos(la) * math.sin(lo),
            (n * (1.0 - E2) + h) * math.sin(la))


def from_ecef(x: float, y: float, z: float) -> tuple[float, float, float]:
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - E2))
    h = 0.0
    for _ in range(6):
        n = A / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
        h = p / math.cos(lat) - n
        lat = math.atan2(z, p * (1.0 - E2 * n / (n + h)))
    return math.degrees(lat), math.degrees(lon), h


class LocalFrame:
    def __init__(self, lat: float, lon: float, h: float = 0.0) -> None:
        self.origin = (lat, lon, h)
        self._o = to_ecef(lat, lon, h)
        la, lo = math.radians(lat), math.radians(lon)
        sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
        # Rows: east, north, up in ECEF.
        self._r = ((-so, co, 0.0), (-sl * co, -sl * so, cl), (cl * co, cl * so, sl))

    def to_enu(self, lat: float, lon: float, h: float | None = None) -> tuple[float, float, float]:
        h = self.origin[2] if h is None else h
        x, y, z = to_ecef(lat, lon, h)
        d = (x - self._o[0], y - self._o[1], z - self._o[2])
        return tuple(sum(r[i] * d[i] for i in range(3)) for r in self._r)  # type: ignore[return-value]

    def to_geodetic(self, e: float, n: float, u: float = 0.0) -> tuple[float, float, float]:
        r = self._r
        d = [r[0][i] * e + r[1][i] * n + r[2][i] * u for i in range(3)]
        return from_ecef(self._o[0] + d[0], self._o[1] + d[1], self._o[2] + d[2])
