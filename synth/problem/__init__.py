"""Problem files: read, typed, validated, and what a run may cost checked before it starts.

Modules
-------
:mod:`synth.problem.load`
    :func:`load_problem` (TOML or a dict -> :class:`Problem`), :func:`read_toml` and
    :func:`digest_of`, the content digest over the table and every data file it names.
:mod:`synth.problem.reader`
    :class:`~synth.problem.reader.Reader`: typed keys whose errors name the file and the key.
:mod:`synth.problem.sections`
    The parsers of the sections tasks share (plant, PI controller, measured data).
:mod:`synth.problem.controller`
    The ``[controller]`` table in any LTI form (PI, tf, zpk, sos, ss, cascades; continuous
    ones discretised), and the plant recovered from a measured closed loop.
:mod:`synth.problem.guards`
    Memory estimates of a problem's arrays, checked before a run.
"""

from .load import Problem, digest_of, load_problem, read_toml

__all__ = ["Problem", "digest_of", "load_problem", "read_toml"]
