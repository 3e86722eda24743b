"""MATLAB export of a run or sweep Dataset (``scipy.io.savemat``, MAT 5 format).

Every variable and coordinate of the Dataset becomes a MATLAB variable of the same name and the
same units as in the NetCDF file (1-D arrays as column vectors, n-D arrays in the Dataset's
dimension order, strings as cell arrays), so ``load('run.mat')`` gives ``time``, ``z``,
``pitch``, ... directly. Three structs describe them: ``units`` (name -> unit string),
``description`` (name -> long name) and ``dims`` (name -> comma-separated dimension names);
``attrs`` holds the Dataset's attributes (model, v_mps, status, ...).
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import numpy as np
import scipy.io
import xarray as xr

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")
RESERVED = ("units", "description", "dims", "attrs")


def _value(a):
    a = np.asarray(a)
    if a.dtype.kind in "US" or a.dtype == object:
        return a.astype(str).astype(object)  # cell array of char
    return a


def mat_dict(ds: xr.Dataset) -> dict:
    """The dict :func:`save_mat` writes (variables, ``units``, ``description``, ``dims``,
    ``attrs``)."""
    out, units, desc, dims = {}, {}, {}, {}
    for name, var in {**ds.coords, **ds.data_vars}.items():
        name = str(name)
        if not _NAME.match(name) or name in RESERVED:
            raise ValueError(f"{name!r} is not usable as a MATLAB variable name")
        out[name] = _value(var.values)
        units[name] = str(var.attrs.get("units", ""))
        desc[name] = str(var.attrs.get("long_name", ""))
        dims[name] = ",".join(str(d) for d in var.dims)
    attrs = {k: (v if not isinstance(v, (bool, np.bool_)) else int(v))
             for k, v in ds.attrs.items() if _NAME.match(str(k))}
    return {**out, "units": units, "description": desc, "dims": dims, "attrs": attrs}


def save_mat(ds: xr.Dataset, path) -> None:
    """Write ``ds`` as a MAT file atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = mat_dict(ds)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".mat.part")
    os.close(fd)
    try:
        scipy.io.savemat(tmp, data, oned_as="column", do_compression=True)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
