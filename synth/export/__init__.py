"""Exports of a stored design for firmware: coefficient tables and the RC loop as C.

The flow of ``synth export --format c-loop`` (docs/export-numerics.md): a task's chains
(:mod:`~synth.export.rc_chain`) -> each stage realised for the target's arithmetic
(:mod:`~synth.export.realise`) and packed (:mod:`~synth.export.program`) -> its coefficients
in the numeric format (:mod:`~synth.export.numeric`) -> the rounded-coefficient certificate
and the deviation against the harness (:mod:`~synth.export.fidelity`, run by the compiled C
(:mod:`~synth.export.host`) or its emulation (:mod:`~synth.export.emulate`)) -> the files
(:mod:`~synth.export.loop`, :mod:`~synth.export.c_engine`, :mod:`~synth.export.cmsis`) and
reference vectors (:mod:`~synth.export.verify`); :mod:`~synth.export.firmware` runs it.

Modules
-------
:mod:`synth.export.tables`
    A design's coefficient tables as JSON, CSV or a C header (``synth export``).
:mod:`synth.export.rc_chain`
    :class:`~synth.export.rc_chain.RCChain`, a task's plug-in RC loop as stage chains, with
    the checks of its Farrow matrices and gain schedules.
:mod:`synth.export.firmware`
    :func:`~synth.export.firmware.export_loop`: the loop as C in a numeric format, checked.
"""
