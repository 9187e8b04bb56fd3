"""Sensing: force-sensor ZMP estimation and discrete filters, independent of any simulator."""

from wbc.sensing.filters import FilteredDerivative, LowPass, lowpass_alpha
from wbc.sensing.zmp import HOAP3_SENSOR_XY, ZmpEstimator, ZmpMeasurement, zmp_from_forces

__all__ = [
    "HOAP3_SENSOR_XY",
    "FilteredDerivative",
    "LowPass",
    "ZmpEstimator",
    "ZmpMeasurement",
    "lowpass_alpha",
    "zmp_from_forces",
]
