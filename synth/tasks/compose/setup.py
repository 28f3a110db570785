"""What every step of a ``compose`` design shares: the DSP's plant, the PI law, the baseline.

:func:`setup` is the task's setup hook (:meth:`synth.tasks.contract.Task.setup`); its
:class:`Setup` is what :mod:`.design`, :mod:`.certify`, :mod:`.evaluate`, :mod:`.export`
and :mod:`.plot` read.

References
----------
.. [3] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning".
"""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import ProblemError
from ...harness import PluginLoop
from ...lti import DiscreteTF
from ...plant import measurements_of
from ...problem.controller import baseline_controller
from ...result import Check
from ..contract import baseline_loop
from .digital import dsp_plant
from .spec import ComposeSpec

__all__ = ["Setup", "setup"]


@dataclass(frozen=True)
class Setup:
    """What every step shares: the spec, the DSP's plant, the PI law and the baseline loop.

    Attributes
    ----------
    spec : ComposeSpec
    plant : DiscreteTF
        The plant the DSP sees (:func:`.digital.dsp_plant`: the spec's plant, or Eielsen et
        al. [3]_'s continuous stage sampled by a zero-order hold).
    controller : DiscreteTF
        ``C(z) = kp + ki Ts/(z - 1)``.
    baseline : PluginLoop
        The PI loop every scheme plugs into (:func:`synth.tasks.contract.baseline_loop`).
    baseline_check : Check
        ``baseline_stability``.
    measurement : synth.measured.MeasuredResponse or None
        The stage's measurement when the DSP sees the measured plant itself (a discrete
        stage) and there is exactly one (``None`` for a family).
    members : tuple of synth.measured.MeasuredResponse
        Every measurement (:func:`synth.plant.measurements_of`: one, or a family's members);
        ``learning.data = "measurement"`` fits the FIR-inverse learning filter to all of
        them at once; every scheme's small-gain checks are repeated on each
        (``..._measured``, the worst member's for a family,
        :func:`synth.certify.grid.merge_members`).
    """

    spec: ComposeSpec
    plant: DiscreteTF
    controller: DiscreteTF
    baseline: PluginLoop
    baseline_check: Check
    measurement: object = None
    members: tuple = ()

    @property
    def fs_hz(self) -> float:
        return self.spec.fs_hz


def setup(spec: ComposeSpec) -> Setup:
    """The DSP's plant, the PI law and the baseline loop of ``spec``.

    Parameters
    ----------
    spec : ComposeSpec

    Raises
    ------
    synth.ProblemError
        The PI baseline loop is unstable; a learning filter fitted to the measurement of a
        stage without one.

    Examples
    --------
    >>> from synth.problem import load_problem
    >>> p = load_problem({"task": "compose", "name": "x",
    ...     "plant": {"kind": "discrete", "fs_hz": 50e3, "num": [0.5], "den": [1, -0.5]},
    ...     "controller": {"kp": 0.1, "ki": 6000.0}, "scan": {"scan_hz": [1100.0]},
    ...     "scheme": [{"name": "RC", "internal_model": {"kind": "rc"},
    ...                 "delay": {"kind": "round"}, "lowpass": {"kind": "none"},
    ...                 "learning": {"kind": "zpetc"}}]})
    >>> st = setup(p.spec)
    >>> st.fs_hz, st.baseline_check.name, st.baseline_check.passed, st.members
    (50000.0, 'baseline_stability', True, ())
    """
    plant = dsp_plant(spec.plant, spec.digital)
    ctrl, what = baseline_controller(spec.controller, spec.kp, spec.ki, spec.fs_hz)
    loop, check = baseline_loop(plant, ctrl, what=what)
    # a continuous stage's measurement is of G(s), not of the sampled W_r G W_a the DSP sees
    members = measurements_of(spec.plant) if spec.digital is None else ()
    measurement = members[0] if len(members) == 1 else None
    for sch in spec.schemes:
        if sch.learning.get("data") != "measurement":
            continue
        if not members:
            raise ProblemError("expected a measured stage ([plant.measured] or kind = \"frd\" "
                               "on a discrete plant) for a learning filter fitted to the "
                               "measurement", key=f"{sch.key}.learning.data")
    return Setup(spec, plant, ctrl, loop, check, measurement, members)
