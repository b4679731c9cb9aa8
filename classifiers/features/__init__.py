"""Feature extractors: FFT magnitudes (Bai 2019), time/frequency-domain features (Sarcevic 2023)."""

from classifiers.features.fdf import FDF_NAMES, fdf_batch
from classifiers.features.fft import fft_features
from classifiers.features.tdf import (
    BIASED_SENSOR_TDF,
    TDF_NAMES,
    StreamingTDF,
    estimate_thresholds,
    tdf_batch,
)

__all__ = [
    "BIASED_SENSOR_TDF", "FDF_NAMES", "TDF_NAMES", "StreamingTDF", "estimate_thresholds",
    "fdf_batch", "fft_features", "tdf_batch",
]
