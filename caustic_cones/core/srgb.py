"""The sRGB transfer function (IEC 61966-2-1), the one implementation the rig and the fit share.

    encode(v) = 12.92 v                      for v <= 0.0031308
              = 1.055 v^(1/2.4) - 0.055      otherwise          (v linear, clipped to [0, 1])
    decode(c) = c / 12.92                    for c <= 0.04045
              = ((c + 0.055) / 1.055)^2.4    otherwise          (c encoded, in [0, 1])

Both are dimensionless: linear values and codes divided by 255.
"""
import numpy as np


def encode(linear):
    """Encoded sRGB values in [0, 1] of linear values (any shape; clipped to [0, 1] first)."""
    v = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)


def decode(encoded):
    """Linear values of encoded sRGB values in [0, 1] (any shape)."""
    c = np.asarray(encoded, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, np.power((c + 0.055) / 1.055, 2.4))


def decode_slope(encoded):
    """d decode / d encoded at encoded values in [0, 1]."""
    c = np.asarray(encoded, dtype=np.float64)
    return np.where(c <= 0.04045, 1 / 12.92, 2.4 / 1.055 * np.power((c + 0.055) / 1.055, 1.4))
