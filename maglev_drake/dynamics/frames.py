"""The one place where the paper's axes meet Drake's.

Paper (and every user-facing output of this package): x forward along the track, y to the right,
z DOWN (gravity +z), pitch gamma positive about +y, i.e. nose UP. Drake world: x forward, z UP,
y = z x x to the left. A rigid rotation by pi about x maps one to the other:

    x_d = x,  y_d = -y,  z_d = -z,  pitch_d = -gamma   (Drake's pitch about its own +y)

Forces and moments transform the same way (F_z,d = -F_z, M_y,d = -M_y).
"""

from __future__ import annotations

import numpy as np

_FLIP = np.array([1.0, -1.0, -1.0])


def paper_to_drake(vec):
    """Map an (x, y, z) vector (position, force or angular quantity about x, y, z) either way."""
    return np.asarray(vec) * _FLIP



def z_paper(z_drake):
    """Vertical coordinate (or its derivatives), Drake z-up to paper z-down; its own inverse."""
    return -z_drake


def pitch_paper(pitch_drake):
    """Pitch (or its derivatives), Drake's about +y_d to the paper's about +y; its own inverse."""
    return -pitch_drake


def scm_heights(z, pitch, scm_x, cg_z=0.0):
    """Paper-frame height of each SCM centre for body-origin height ``z`` and pitch ``gamma``.

    A body point (X, 0, Z) sits at z + Z cos(gamma) - X sin(gamma); SCM centres have Z = 0.
    Works on floats, batch arrays (leading axes) and AutoDiff object arrays.
    """
    x = np.asarray(scm_x)
    return np.asarray(z)[..., None] - x * np.asarray(np.sin(np.asarray(pitch)))[..., None]
