"""Earth's magnetic field at a place and date from the World Magnetic Model (pygeomag: WMM2010 to WMM2025):
declination to turn a magnetic heading into a true one, and the field's strength and dip that the heading
filter compares the magnetometer with to notice local disturbances. Lookups are cached per ~1 km cell and
day, since the field changes by far less than the compass can resolve over either."""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass

from pygeomag import GeoMag, decimal_year_from_date
from pygeomag.geomag import GeoMagUncertaintyResult

# Each model's first year; each is valid for five years. WMM2015v2 replaced WMM2015 in 2019.
EPOCHS = {2010: "wmm/WMM_2010.COF", 2015: "wmm/WMM_2015v2.COF", 2020: "wmm/WMM_2020.COF", 2025: "wmm/WMM_2025.COF"}
MODEL_YEARS = 5.0
CACHE_LIMIT = 4096
CELL_DEG = 0.01  # ~1.1 km of latitude
# Past the model's life span the field is extrapolated; the declination drifts by ~0.1-0.2 deg a year.
EXTRAPOLATED_SIGMA_DEG_PER_YEAR = 0.2
NT_PER_UT = 1000.0


class DeclinationError(ValueError):
    """A place the model cannot answer for (latitude/longitude out of range)."""


@dataclass(frozen=True)
class EarthField:
    declination_deg: float  # east of true north positive: true heading = magnetic heading + declination
    inclination_deg: float  # dip below the horizontal
    total_ut: float
    horizontal_ut: float
    declination_sigma_deg: float  # the model's own 1-sigma error at this place
    extrapolated: bool = False  # the date lies outside the model's life span

    @property
    def compass_unreliable(self) -> bool:
        """Near the magnetic poles (horizontal field under 6 uT) the model warns that compasses fail."""
        return self.horizontal_ut < 6.0


class MagneticModel:
    def __init__(self) -> None:
        self._models: dict[int, GeoMag] = {}
        self._cache: dict[tuple[int, int, dt.date], EarthField] = {}

    def at(self, latitude_deg: float, longitude_deg: float, when: dt.date | dt.datetime) -> EarthField:
        """The field at ground level at a place and date (UTC date of a datetime), from the cache when the ~1 km
        cell and day were looked up before."""
        if not (-90.0 <= latitude_deg <= 90.0 and -180.0 <= longitude_deg <= 180.0):
            raise DeclinationError(f"no magnetic model for latitude {latitude_deg}, longitude {longitude_deg}")
        if isinstance(when, dt.datetime):
            when = (when.astimezone(dt.UTC) if when.tzinfo else when).date()
        key = (round(latitude_deg / CELL_DEG), round(longitude_deg / CELL_DEG), when)
        field = self._cache.get(key)
        if field is None:
            field = self._compute(key[0] * CELL_DEG, key[1] * CELL_DEG, when)
            if len(self._cache) >= CACHE_LIMIT:
                self._cache.clear()
            self._cache[key] = field
        return field

    def _compute(self, latitude_deg: float, longitude_deg: float, when: dt.date) -> EarthField:
        year = decimal_year_from_date(when)
        epoch = max((e for e in EPOCHS if e <= year), default=min(EPOCHS))
        clamped = min(max(year, float(epoch)), epoch + MODEL_YEARS - 1e-6)
        model = self._models.get(epoch)
        if model is None:
            model = self._models[epoch] = GeoMag(coefficients_file=EPOCHS[epoch])
        result = model.calculate(glat=latitude_deg, glon=longitude_deg, alt=0.0, time=clamped)
        try:
            sigma = GeoMagUncertaintyResult(result).d
        except ValueError:  # WMM2010 has no published error model; use WMM2015's
            sigma = math.hypot(0.23, 5430.0 / max(result.h, 1.0))
        extrapolated = clamped != year
        if extrapolated:
            # Outside every model's span: the field at the nearest end of a span, with a wider error.
            sigma = math.hypot(sigma, EXTRAPOLATED_SIGMA_DEG_PER_YEAR * abs(year - clamped))
        return EarthField(
            declination_deg=result.d,
            inclination_deg=result.i,
            total_ut=result.f / NT_PER_UT,
            horizontal_ut=result.h / NT_PER_UT,
            declination_sigma_deg=sigma,
            extrapolated=extrapolated,
        )
