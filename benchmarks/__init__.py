"""Benchmarks of ``synth``: solver against closed form, batch redesign,
simulation throughput and peak memory.

Run with ``make bench`` (``python -m benchmarks``).  Every case runs in its own child
process, whose peak resident memory is read from ``os.wait4``; every ratio compares two
numbers measured in the same run.  The machine is shared: absolute times are noisy,
ratios of times measured back to back in one process much less so.

Modules
-------
``timing``      best-of-N timers
``solver``      per task: closed form, CVXPY + Clarabel cold and warm (DPP), solve-only time
``batch``       ``synth batch`` on generated problem sweeps (perturbed plants, scan sweeps)
``simulation``  samples per second of :func:`synth.harness.simulate`, LTI and hysteresis paths
``cases``       the registry of cases (name -> function)
``runner``      one child process per case, peak RSS by ``os.wait4``
``targets``     the speed and memory targets, met / missed by how much
``report``      the table
"""
