"""A family of measurements of one stage known only by its data (no model).

``[plant] kind = "frd"`` (or ``"records"``) with ``files = [...]`` is several measurements
of the same stage (loads, temperatures, operating points) and nothing else:
:class:`MeasuredFamily` holds them and implements the plant interface
(:mod:`synth.plant`) with ``model = None``.  A task designs one filter for every member
(:func:`measurements_of`: one constraint and one certificate evaluation per
member, exactly as for a family under a model); what needs polynomials (a ZPETC inverse,
poles, a time simulation) gets a rational fit of *one* member,
:func:`nominal_member` (the one nearest the family's mean response), from
:func:`synth.plant.design_model`.

:func:`family_mismatch` is the one consistency check of a family's members (shared with
a family under a model, :func:`synth.problem.sections.parse_family`).  :func:`measurement_of` and
:func:`measurements_of` read the measurements of any plant (re-exported by
:mod:`synth.plant` as part of the plant interface).
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError

__all__ = ["MeasuredFamily", "family_mismatch", "measurement_of", "measurements_of",
           "nominal_member", "refuse_family"]

_RTOL = 1e-12


def _rate(fs_hz) -> str:
    return "continuous time" if fs_hz is None else f"fs = {fs_hz:g} Hz"


def family_mismatch(members) -> tuple[int, str] | None:
    """``(k, message)`` for the first member unlike member 0 (shape or sampling), else ``None``.

    Parameters
    ----------
    members : sequence of MeasuredResponse
        The family's measurements.

    Examples
    --------
    >>> from synth.measured import MeasuredResponse
    >>> a = MeasuredResponse([0.0, 100.0], [1.0, 0.9], fs_hz=1000.0, source="a.csv")
    >>> b = MeasuredResponse([0.0, 100.0], [[[1.0, 0.0]], [[0.9, 0.1]]], fs_hz=1000.0,
    ...                      source="b.csv")
    >>> family_mismatch([a, a]) is None, family_mismatch([a, b])
    (True, (1, 'b.csv: expected the 1 x 1 response of a.csv (member 1), got 1 x 2'))
    """
    first = members[0]
    for k, m in enumerate(members[1:], start=1):
        if m.shape != first.shape:
            return k, (f"{m.source}: expected the {first.shape[0]} x {first.shape[1]} "
                       f"response of {first.source} (member 1), got {m.shape[0]} x "
                       f"{m.shape[1]}")
        fa, fb = first.fs_hz, m.fs_hz
        if (fa is None) != (fb is None) or (fa is not None and not np.isclose(fa, fb)):
            return k, (f"{m.source}: measured in {_rate(fb)} but {first.source} (member 1) "
                       f"in {_rate(fa)}; measure every member at the same rate")
    return None


def nominal_member(members) -> tuple[int, str, list | None]:
    """``(k, why, distances)``: the member a design's model is fitted to.

    On a common grid (every member's frequencies equal) the member nearest the family's
    mean response ``Hbar`` (the average of the members' ``H`` point by point), in the
    relative distance ``||H_k - Hbar|| / ||Hbar||`` (2-norm over the grid and the
    channels; ``distances`` lists it per member); on differing grids the first member
    (``distances = None``).

    Parameters
    ----------
    members : sequence of MeasuredResponse
        The family's measurements.

    Examples
    --------
    >>> from synth.measured import MeasuredResponse
    >>> f = [0.0, 100.0]
    >>> ms = [MeasuredResponse(f, [g, g], fs_hz=1000.0, source=f"{g}.csv")
    ...       for g in (1.1, 1.0, 0.85)]
    >>> k, why, d = nominal_member(ms)
    >>> k, [round(x, 4) for x in d]
    (1, [0.1186, 0.0169, 0.1356])
    >>> nominal_member([ms[0], MeasuredResponse([0.0, 50.0], [1.0, 1.0], fs_hz=1000.0)])[:2]
    (0, "the members' grids differ: the first member")
    """
    f0 = members[0].frequency_hz
    common = all(m.frequency_hz.shape == f0.shape
                 and np.allclose(m.frequency_hz, f0, rtol=_RTOL, atol=0.0) for m in members)
    if not common or len(members) == 1:
        why = ("a single member" if len(members) == 1
               else "the members' grids differ: the first member")
        return 0, why, None
    H = np.stack([np.asarray(m.H).reshape(f0.size, -1) for m in members])
    mean = H.mean(axis=0)
    scale = max(float(np.linalg.norm(mean)), 1e-300)
    d = [float(np.linalg.norm(h - mean)) / scale for h in H]
    k = int(np.argmin(d))
    return k, (f"nearest the family's mean response on the common grid of {f0.size} "
               f"points (relative distance {d[k]:.3g}; the others "
               f"{', '.join(f'{x:.3g}' for j, x in enumerate(d) if j != k)})"), d


def refuse_family(members, key: str) -> ProblemError:
    """The error for asking a family for its one ``measurement`` (a task that certifies
    a single measurement would silently certify only the first member).

    Parameters
    ----------
    members : sequence of MeasuredResponse
        The family's measurements.
    key : str
        The problem-file key the error names.
    """
    names = ", ".join(m.source for m in members)
    return ProblemError(f"a family of {len(members)} measurements ({names}) is designed and "
                        "certified member by member only by the tasks that iterate "
                        "plant.measurements (mrc_lowpass, vfd, compose, continuous_rc, "
                        "fir_inverse); give one file = \"...\" for this task", key=key)


def measurement_of(plant):
    """The plant's measured response, or ``None`` (also for objects without ``measurement``).

    Parameters
    ----------
    plant : object
        A plant (model, measurement, family, or anything else).

    Examples
    --------
    >>> from synth.lti import DiscreteTF
    >>> from synth.measured import MeasuredResponse
    >>> m = MeasuredResponse([0.0, 100.0], [1.0, 0.9], fs_hz=1000.0)
    >>> measurement_of(m) is m, measurement_of(DiscreteTF([1.0], [1.0], 1000.0))
    (True, None)
    """
    return getattr(plant, "measurement", None)


def measurements_of(plant) -> tuple:
    """Every measurement of the plant: ``()``, ``(measurement,)`` or a family's members.

    A *family* (``files = [...]``: one stage measured at several loads, temperatures or
    operating points) is a :class:`synth.plant.ModelWithMeasurement` with more than one
    member, or a :class:`MeasuredFamily` (no model); a task that designs for a family iterates this
    tuple (one constraint and one certificate evaluation per member).

    Parameters
    ----------
    plant : object
        A plant (model, measurement, family, or anything else).

    Examples
    --------
    >>> from synth.lti import DiscreteTF
    >>> from synth.measured import MeasuredResponse
    >>> g = DiscreteTF([0.5], [1.0, -0.5], 1000.0)
    >>> m1 = MeasuredResponse([0.0, 100.0], [1.0, 0.9], fs_hz=1000.0, source="a.csv")
    >>> m2 = MeasuredResponse([0.0, 100.0], [1.1, 0.8], fs_hz=1000.0, source="b.csv")
    >>> measurements_of(g), measurements_of(m1) == (m1,)
    ((), True)
    >>> [m.source for m in measurements_of(MeasuredFamily([m1, m2]))]
    ['a.csv', 'b.csv']
    """
    members = getattr(plant, "measurements", None)
    if members is not None:
        return tuple(members)
    m = measurement_of(plant)
    return () if m is None else (m,)


class MeasuredFamily:
    """Several measurements of one stage and no model: the plant interface on a family.

    ``model`` is ``None``; ``measurements`` holds the members in file order;
    ``measurement`` is refused for more than one member (:func:`refuse_family`), as for
    a family under a model (:class:`synth.plant.ModelWithMeasurement`); ``fs_hz`` and
    ``shape`` are the members' (equal, :func:`family_mismatch`); ``frequency_response``
    is the :attr:`nominal` member's, on its own measured grid only (as
    :class:`~synth.measured.response.MeasuredResponse`).

    Parameters
    ----------
    members : sequence of MeasuredResponse
        At least one, all of one shape and sampling rate.
    key : str
        The problem-file key of the files, for messages.
    fit_options : dict, optional
        Keyword arguments of :func:`synth.measured.fit.fit_model` for the fit of the
        :attr:`nominal` member (``[plant.fit]``, as
        :class:`~synth.measured.response.MeasuredResponse`); default ``{}``.

    Raises
    ------
    ValueError
        No member, a member that is not a measurement, or members unlike each other.

    Examples
    --------
    >>> from synth.measured import MeasuredResponse
    >>> f = [0.0, 100.0]
    >>> ms = [MeasuredResponse(f, [g, g], fs_hz=1000.0, source=f"{g}.csv")
    ...       for g in (1.1, 1.0, 0.85)]
    >>> p = MeasuredFamily(ms)
    >>> p.model is None, p.fs_hz, len(p.measurements), p.nominal, p.shape
    (True, 1000.0, 3, 1, (1, 1))
    >>> p.frequency_response(ms[1].omega).tolist()
    [(1+0j), (1+0j)]
    >>> p.measurement
    Traceback (most recent call last):
    ...
    synth.errors.ProblemError: plant.files: a family of 3 measurements (1.1.csv, 1.0.csv, \
0.85.csv) is designed and certified member by member only by the tasks that iterate \
plant.measurements (mrc_lowpass, vfd, compose, continuous_rc, fir_inverse); give one \
file = "..." for this task
    """

    __slots__ = ("_members", "_key", "_nominal", "fit_options")

    def __init__(self, members, *, key: str = "plant.files", fit_options=None):
        members = tuple(members)
        if not members:
            raise ValueError("members: expected at least one MeasuredResponse")
        for k, m in enumerate(members):
            if getattr(m, "model", "x") is not None or not hasattr(m, "omega"):
                raise ValueError(f"member {k + 1}: expected a MeasuredResponse, got "
                                 f"{type(m).__name__}")
        bad = family_mismatch(members)
        if bad is not None:
            raise ValueError(f"member {bad[0] + 1}: {bad[1]}")
        self._members = members
        self._key = key
        self._nominal = nominal_member(members)
        self.fit_options = dict(fit_options or {})

    @property
    def model(self) -> None:
        """``None``: known only by its data (:func:`synth.plant.design_model` fits one)."""
        return None

    @property
    def key(self) -> str:
        """The problem-file key of the members (``plant.files``), for messages."""
        return self._key

    @property
    def measurement(self):
        """The one measurement (refused for a family: :attr:`measurements`)."""
        if len(self._members) > 1:
            raise refuse_family(self._members, self._key)
        return self._members[0]

    @property
    def measurements(self) -> tuple:
        """Every member, in file order."""
        return self._members

    @property
    def nominal(self) -> int:
        """Index of the member a model is fitted to (:func:`nominal_member`)."""
        return self._nominal[0]

    @property
    def nominal_reason(self) -> tuple[str, list | None]:
        """``(why, distances)`` of :func:`nominal_member`."""
        return self._nominal[1], self._nominal[2]

    @property
    def fs_hz(self) -> float | None:
        return self._members[0].fs_hz

    @property
    def shape(self) -> tuple[int, int]:
        return self._members[0].shape

    def frequency_response(self, omega) -> np.ndarray:
        """The :attr:`nominal` member's ``H`` on its measured grid (refused on any other).

        Parameters
        ----------
        omega : array_like
            The nominal member's measured grid (rad/sample, or rad/s in continuous time).
        """
        return self._members[self.nominal].frequency_response(omega)

    def __len__(self) -> int:
        return len(self._members)

    def __repr__(self) -> str:
        return f"MeasuredFamily({list(self._members)!r})"
