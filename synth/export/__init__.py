"""Exports of a stored design for firmware: coefficient tables and the RC loop as C.

Modules
-------
:mod:`synth.export.tables`
    A design's coefficient tables as JSON, CSV or a C header (``synth export``).
:mod:`synth.export.rc_chain`
    :class:`~synth.export.rc_chain.RCChain`, a task's plug-in RC loop as stage chains, and
    :func:`~synth.export.rc_chain.pack`, their flat tables.
:mod:`synth.export.loop`
    The loop as C (``synth export --format c-loop``): tables, descriptors and step functions.
:mod:`synth.export.c_engine`
    The text of the C engine that runs those tables.
"""
