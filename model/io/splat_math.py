"""Activation conventions shared by all splat formats (one definition, so readers and writers agree)."""

from __future__ import annotations

import numpy as np

SH_C0 = 0.28209479177387814  # degree-0 spherical-harmonic constant
OPACITY_EPS = 1e-6  # keeps logit finite for opacity 0 or 1


def dc_to_rgb(f_dc: np.ndarray) -> np.ndarray:
    """Degree-0 SH coefficient → displayable colour in [0, 1] (float32)."""
    return dc_to_rgb_inplace(np.array(f_dc, np.float32))


def dc_to_rgb_inplace(values: np.ndarray) -> np.ndarray:
    """``dc_to_rgb`` written over the float32 array ``values`` (a streamed chunk), returned."""
    np.multiply(values, SH_C0, out=values)
    np.add(values, 0.5, out=values)
    return np.clip(values, 0.0, 1.0, out=values)


def rgb_to_dc(rgb: np.ndarray) -> np.ndarray:
    return ((np.asarray(rgb, np.float32) - 0.5) / SH_C0).astype(np.float32)


def sigmoid(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return sigmoid_inplace(np.array(x, np.float32))


def sigmoid_inplace(values: np.ndarray) -> np.ndarray:
    """``sigmoid`` written over the float32 array ``values``, returned (overflow to 0 is expected:
    the caller holds ``np.errstate`` open)."""
    np.negative(values, out=values)
    np.exp(values, out=values)
    np.add(values, 1.0, out=values)
    return np.divide(1.0, values, out=values)


def logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(np.asarray(p, np.float64), OPACITY_EPS, 1.0 - OPACITY_EPS)
    return np.log(p / (1.0 - p)).astype(np.float32)


def normalize_quat(q: np.ndarray) -> tuple[np.ndarray, int]:
    """Unit quaternions (w-first kept as given); zero-length rows become identity.

    Returns the quaternions and how many rows were replaced by identity.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.array(q, np.float32)
        return out, normalize_quat_inplace(out)


def normalize_quat_inplace(quat: np.ndarray) -> int:
    """``normalize_quat`` written over the float32 array ``quat`` [N, 4]; returns the rows replaced
    by identity (the caller holds ``np.errstate`` open for zero-length and non-finite rows)."""
    squares = np.square(quat, dtype=np.float64)  # float64: no overflow
    # the four squares added left to right, as np.sum over a row of four does, without its slow short-axis loop
    norm = np.sqrt(((squares[:, 0] + squares[:, 1]) + squares[:, 2]) + squares[:, 3])[:, None]
    np.divide(quat, norm, out=quat, casting="same_kind")
    replace = ~(norm[:, 0] > 1e-12) & np.isfinite(norm[:, 0])
    n_bad = int(np.count_nonzero(replace))
    if n_bad:
        quat[replace] = np.array([1, 0, 0, 0], np.float32)
    return n_bad
