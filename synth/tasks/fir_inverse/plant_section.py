"""The ``[plant]`` section of task ``fir_inverse``: the modal stand-in or the stage as measured.

* ``kind = "modal"`` -- the documented stand-in (:class:`.mimo_stage.ModalPlant`, the
  stage of Omidbeike et al. [1]_ publishes no model), optionally with a
  ``[plant.measured]`` table (one measurement of the stage, or a family ``files = [...]``);
* ``kind = "frd"`` / ``"records"`` -- the stage as measured, no stand-in (a lab's case):
  the measurement (or a family of them) through :func:`synth.problem.sections.parse_measurement`.

Beside a measurement's keys the table holds the task's own: channel names
(``outputs``, ``inputs``), ``output_range`` and ``output_units``.

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

from ...problem.reader import Reader
from ...problem.sections import parse_family, parse_measurement
from .mimo_stage import ModalPlant

__all__ = ["parse_plant_table"]


#: The plant table's keys of the task's own (names and ranges), beside a measurement's.
_NAME_KEYS = ("outputs", "inputs", "output_range", "output_units")


def _names_and_ranges(r: Reader, n_out: int | None, m: int | None):
    """``outputs``/``inputs`` names, ``output_range`` and ``output_units``; counts ``None``
    take the length of the lists (a measured plant: checked against the data after)."""
    names = {}
    for key, count, default in (("outputs", n_out, "y"), ("inputs", m, "u")):
        v = r.value(key, None, kind="list[str]",
                    doc=f"one name per {key[:-1]} (default {default}0, {default}1, ...)")
        if v is None:
            names[key] = None if count is None else tuple(f"{default}{i}" for i in range(count))
            continue
        if (not isinstance(v, list) or not all(isinstance(s, str) for s in v)
                or (count is not None and len(v) != count)):
            raise r.error(key, f"expected a list of {count or 'channel'} names, got {v!r}")
        names[key] = tuple(v)
    rng = r.value("output_range", None, kind="list[float]",
                  doc="one range per output (> 0)")
    units = r.value("output_units", None, kind="list[str]", doc="one unit name per output")
    return names, rng, units


def _check_ranges(r: Reader, n_out: int, rng, units):
    if rng is not None:
        try:
            arr = np.asarray(rng, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape != (n_out,) or not np.all(np.isfinite(arr) & (arr > 0)):
            raise r.error("output_range", f"expected {n_out} positive numbers, got {rng!r}")
        rng = tuple(arr.tolist())
    if units is not None and (not isinstance(units, list) or len(units) != n_out
                              or not all(isinstance(s, str) for s in units)):
        raise r.error("output_units", f"expected a list of {n_out} unit names, got {units!r}")
    return (rng if rng is not None else (1.0,) * n_out,
            tuple(units) if units is not None else ("",) * n_out)


def _parse_measured_plant(r: Reader, kind: str):
    """``[plant] kind = "frd"`` / ``"records"``: the stage as measured, no stand-in; with
    ``files = [...]`` a family of measurements of it (one joint fit, every member certified,
    as a family under a stand-in)."""
    names, rng, units = _names_and_ranges(r, None, None)
    if r.has("files"):
        # the members agree in shape and rate (family_mismatch); names and ranges are ours
        members = parse_family(r, own=_NAME_KEYS)
        r.finish()
        where = "files[0]"
    else:
        members = (parse_measurement(r),)  # reads the measurement keys, finishes the table
        where = "file"
    m = members[0]
    if m.fs_hz is None:
        raise r.error("continuous", "expected a discrete-time measurement with fs_hz: the "
                                    "FIR inverse is a discrete-time filter (seed 004 eq. 8)")
    n_out, n_in = m.shape
    if n_out != n_in:
        raise r.error(where, f"expected a square plant (outputs == inputs) for a MIMO "
                             f"inverse (seed 004 eq. 7), got {n_out} outputs and {n_in} "
                             f"inputs in {m.source}")
    for key, count, default in (("outputs", n_out, "y"), ("inputs", n_in, "u")):
        if names[key] is None:
            names[key] = tuple(f"{default}{i}" for i in range(count))
        elif len(names[key]) != count:
            raise r.error(key, f"expected {count} names (the measured response is "
                               f"{n_out}x{n_in}), got {len(names[key])}")
    out_range, out_units = _check_ranges(r, n_out, rng, units)
    return None, members, (names["outputs"], names["inputs"]), out_range, out_units


def parse_plant_table(r: Reader):
    """``(stand-in or None, measurements (a tuple: none, one or a family), (outputs, inputs),
    range, units)``.

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The ``[plant]`` table.
    """
    kind = r.str("kind", choices=("modal", "frd", "records"))
    if kind != "modal":
        return _parse_measured_plant(r, kind)
    fs = r.float("fs_hz", positive=True)
    delay = r.int("delay", 0, min=0)
    amp = r.float("amplifier_hz", None, positive=True)
    if amp is not None and not amp < fs / 2:
        raise r.error("amplifier_hz", f"expected a corner below fs/2 = {fs / 2:g} Hz, "
                                      f"got {amp:g}")
    mode_hz = r.floats("mode_hz", positive=True)
    if np.any(mode_hz >= fs / 2):
        raise r.error("mode_hz", f"expected modes below fs/2 = {fs / 2:g} Hz, "
                                 f"got {mode_hz.tolist()}")
    damping = r.floats("damping", length=mode_hz.size, positive=True)
    if np.any(damping >= 1):
        raise r.error("damping", f"expected lightly damped modes (0 < zeta < 1), "
                                 f"got {damping.tolist()}")
    out_shapes = np.array(r.matrix("output_shapes"))
    in_shapes = np.array(r.matrix("input_shapes"))
    for key, shapes, what in (("output_shapes", out_shapes, "outputs x modes"),
                              ("input_shapes", in_shapes, "modes x inputs")):
        if shapes.size == 0:
            raise r.error(key, f"expected a non-empty {what} matrix, got an empty list")
    if out_shapes.shape[1] != mode_hz.size:
        raise r.error("output_shapes", f"expected {mode_hz.size} columns (one per mode), "
                                       f"got {out_shapes.shape[1]}")
    if in_shapes.shape[0] != mode_hz.size:
        raise r.error("input_shapes", f"expected {mode_hz.size} rows (one per mode), "
                                      f"got {in_shapes.shape[0]}")
    n_out, m = out_shapes.shape[0], in_shapes.shape[1]
    if n_out != m:
        raise r.error("output_shapes", f"expected a square plant (outputs == inputs) for a "
                                       f"MIMO inverse (seed 004 eq. 7), got {n_out} outputs "
                                       f"and {m} inputs")
    names = {}
    for key, count, default in (("outputs", n_out, "y"), ("inputs", m, "u")):
        v = r.value(key, None, kind="list[str]",
                    doc=f"one name per {key[:-1]} (default {default}0, {default}1, ...)")
        if v is None:
            names[key] = tuple(f"{default}{i}" for i in range(count))
            continue
        if not isinstance(v, list) or not all(isinstance(s, str) for s in v) or len(v) != count:
            raise r.error(key, f"expected a list of {count} names, got {v!r}")
        names[key] = tuple(v)
    rng = r.floats("output_range", None, length=n_out, positive=True)
    units = r.value("output_units", None, kind="list[str]", doc="one unit name per output")
    if units is not None and (not isinstance(units, list) or len(units) != n_out
                              or not all(isinstance(s, str) for s in units)):
        raise r.error("output_units", f"expected a list of {n_out} unit names, got {units!r}")
    rm = r.optional_section("measured")
    members = ()
    if rm is not None:
        members = (parse_family(rm, fs_hz=fs, shape=(n_out, m)) if rm.has("files")
                   else (parse_measurement(rm, fs_hz=fs, shape=(n_out, m)),))
        for measurement in members:
            if measurement.fs_hz is None:
                raise rm.error("continuous", "expected a measurement at the stand-in's rate "
                                             f"fs_hz = {fs:g} (a discrete-time plant)")
            if not np.isclose(measurement.fs_hz, fs):
                raise rm.error("fs_hz", f"expected the stand-in's rate {fs:g} Hz, got "
                                        f"{measurement.fs_hz:g} ({measurement.source})")
    r.finish()
    plant = ModalPlant(fs, mode_hz, damping, out_shapes, in_shapes, amplifier_hz=amp,
                       delay=delay, outputs=names["outputs"], inputs=names["inputs"])
    return (plant, members, (names["outputs"], names["inputs"]),
            tuple(rng.tolist()) if rng is not None else (1.0,) * n_out,
            tuple(units) if units is not None else ("",) * n_out)
